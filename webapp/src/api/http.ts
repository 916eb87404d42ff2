/**
 * The HTTP core both API clients share (the worker's ApiClient, the dashboard's AdminClient):
 * JSON and binary requests with a per-attempt timeout, retries of network errors, 408, 429
 * and 5xx with exponential backoff (honouring Retry-After) for calls that are safe to repeat,
 * and {@link ApiError}s whose message names the field of a 422.
 */
import type { components } from "./schema";

type ValidationError = components["schemas"]["ValidationError"];

/** One wrong value of a 422: ``path`` such as ["waypoints", 3, "rotation"] (without "body"). */
export interface FieldError {
  path: (string | number)[];
  message: string;
}

const LOCATIONS = new Set(["body", "query", "path", "header", "cookie"]);

function isValidationErrors(detail: unknown): detail is ValidationError[] {
  return Array.isArray(detail) && detail.every((e) => typeof e === "object" && e !== null && Array.isArray((e as ValidationError).loc));
}

/** The field errors of a FastAPI 422 ``detail``. */
export function fieldErrors(detail: unknown): FieldError[] {
  if (!isValidationErrors(detail)) return [];
  return detail.map((e) => {
    const path = [...e.loc];
    if (typeof path[0] === "string" && LOCATIONS.has(path[0])) path.shift();
    return { path, message: String(e.msg ?? "invalid") };
  });
}

/** A readable message from an error body's ``detail``: "waypoints.3.rotation: ..." for a 422. */
export function describeDetail(status: number, detail: unknown): string {
  const fields = fieldErrors(detail);
  if (fields.length > 0) {
    return fields.map((f) => (f.path.length ? `${f.path.join(".")}: ${f.message}` : f.message)).join("; ");
  }
  if (typeof detail === "string" && detail) return detail;
  return status === 0 ? "network error" : `the server answered HTTP ${status}`;
}

export class ApiError extends Error {
  override name = "ApiError";
  /** HTTP status; 0 when no answer came (network error, timeout). */
  readonly status: number;
  /** the body's ``detail`` (or the underlying error when status is 0) */
  readonly detail: unknown;
  readonly fields: FieldError[];

  constructor(status: number, detail: unknown, message?: string) {
    super(message ?? describeDetail(status, detail));
    this.status = status;
    this.detail = detail;
    this.fields = fieldErrors(detail);
  }

  /** Whether trying again may succeed: no answer, 408, 429 or 5xx. */
  get retryable(): boolean {
    return this.status === 0 || this.status === 408 || this.status === 429 || this.status >= 500;
  }

  /** The waypoint a field error names (``waypoints.N...``), if any. */
  get waypointIndex(): number | null {
    for (const f of this.fields) {
      if (f.path[0] === "waypoints" && typeof f.path[1] === "number") return f.path[1];
    }
    return null;
  }
}

export interface HttpOptions {
  /** default "/api/v1" */
  baseUrl?: string;
  fetch?: typeof fetch;
  /** retries after the first attempt (of calls that may be repeated); default 4 */
  retries?: number;
  /** first backoff; doubles each retry; default 500 ms */
  backoffMs?: number;
  /** called before each retry with its number (1, 2, ...) and what failed */
  onRetry?: (attempt: number, error: unknown) => void;
  /** default setTimeout; tests pass an instant one */
  sleep?: (ms: number) => Promise<void>;
  /** per attempt; default 30 s */
  timeoutMs?: number;
}

export interface RequestOptions {
  body?: BodyInit;
  contentType?: string;
  accept?: string;
  headers?: Record<string, string>;
  timeoutMs?: number;
  /** Send again after a retryable failure (the call must be safe to repeat). Default true. */
  retry?: boolean;
}

const MAX_RETRY_AFTER_MS = 60_000;

export class HttpClient {
  readonly baseUrl: string;
  readonly timeoutMs: number;
  private readonly fetchFn: typeof fetch;
  private readonly retries: number;
  private readonly backoffMs: number;
  private readonly onRetry: ((attempt: number, error: unknown) => void) | undefined;
  private readonly sleep: (ms: number) => Promise<void>;

  constructor(options: HttpOptions = {}) {
    this.baseUrl = (options.baseUrl ?? "/api/v1").replace(/\/+$/, "");
    const f = options.fetch ?? globalThis.fetch;
    this.fetchFn = (input, init) => f(input, init); // unbound window.fetch throws "Illegal invocation"
    this.retries = Math.max(0, Math.floor(options.retries ?? 4));
    this.backoffMs = Math.max(0, options.backoffMs ?? 500);
    this.onRetry = options.onRetry;
    this.sleep = options.sleep ?? ((ms) => new Promise((resolve) => setTimeout(resolve, ms)));
    this.timeoutMs = options.timeoutMs ?? 30_000;
  }

  /** A JSON call: ``body`` is sent as JSON; the answer parsed (204: undefined). */
  async json<T>(method: string, path: string, body?: unknown, options: RequestOptions = {}): Promise<T> {
    const response = await this.request(method, path, {
      ...options,
      body: body === undefined ? undefined : JSON.stringify(body),
      contentType: body === undefined ? undefined : "application/json",
      accept: "application/json",
    });
    if (response.status === 204) return undefined as T;
    try {
      return (await response.json()) as T;
    } catch (error) {
      throw new ApiError(response.status, null, `the server's answer is not JSON: ${String(error)}`);
    }
  }

  async request(method: string, path: string, options: RequestOptions = {}): Promise<Response> {
    const headers: Record<string, string> = { Accept: options.accept ?? "application/json", ...options.headers };
    if (options.contentType) headers["Content-Type"] = options.contentType;
    const retries = options.retry === false ? 0 : this.retries;
    const timeoutMs = options.timeoutMs ?? this.timeoutMs;
    for (let attempt = 0; ; attempt++) {
      let error: ApiError;
      let retryAfterMs = 0;
      const controller = typeof AbortController === "function" ? new AbortController() : null;
      const timer = controller ? setTimeout(() => controller.abort(), timeoutMs) : null;
      try {
        const response = await this.fetchFn(this.baseUrl + path, {
          method,
          headers,
          body: options.body,
          credentials: "same-origin", // the worker's session cookie
          signal: controller?.signal ?? null,
        });
        if (response.ok) return response;
        error = new ApiError(response.status, await errorDetail(response));
        retryAfterMs = retryAfter(response);
      } catch (thrown) {
        error = new ApiError(0, thrown, `no answer from the server (${thrown instanceof Error ? thrown.message : String(thrown)})`);
      } finally {
        if (timer !== null) clearTimeout(timer);
      }
      if (!error.retryable || attempt >= retries) throw error;
      this.onRetry?.(attempt + 1, error);
      await this.sleep(Math.max(this.backoffMs * 2 ** attempt, retryAfterMs));
    }
  }
}

/** The ``detail`` of an error answer (JSON or text). */
export async function errorDetail(response: Response): Promise<unknown> {
  try {
    return detailOf(await response.text());
  } catch {
    return null;
  }
}

/** The ``detail`` of an error body's text. */
export function detailOf(text: string): unknown {
  try {
    const parsed = JSON.parse(text) as { detail?: unknown };
    return typeof parsed === "object" && parsed !== null && "detail" in parsed ? parsed.detail : parsed;
  } catch {
    return text || null;
  }
}

function retryAfter(response: Response): number {
  const value = Number(response.headers.get("Retry-After"));
  return Number.isFinite(value) && value > 0 ? Math.min(value * 1000, MAX_RETRY_AFTER_MS) : 0;
}
