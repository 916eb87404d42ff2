/**
 * The crowd API client, typed with the generated schema (src/api/schema.d.ts; regenerate
 * with `npm run gen:api`, never by hand).
 *
 * The worker's credential is the session cookie the server sets on entry (HttpOnly: no
 * script of the page can read it); requests send it (``credentials: "same-origin"``),
 * and those that change state carry the CSRF token the entry answered with
 * (``X-CSRF-Token``). Nothing secret is kept in the page's storage.
 *
 * Every crowd call is idempotent on the server (entering resumes the session, a
 * demonstration carries its idempotency key, completing twice gives the same code), so
 * every call retries network errors, 408, 429 and 5xx with exponential backoff, sending
 * the very same bytes. Other 4xx fail at once with an {@link ApiError}.
 */
import type { components, operations } from "./schema";

type Schemas = components["schemas"];
export type EntryCreate = operations["enter_api_v1_sessions_post"]["requestBody"]["content"]["application/json"];
export type EntryPublic = Schemas["EntryPublic"];
export type SessionPublic = Schemas["SessionPublic"];
export type AssignmentPayload = Schemas["AssignmentPayload"];
export type DemonstrationCreate = Schemas["DemonstrationCreate"];
export type DemonstrationPublic = Schemas["DemonstrationPublic"];
export type CompletionPublic = Schemas["CompletionPublic"];
export type LeasePublic = Schemas["LeasePublic"];
export type TaskReportCreate = Schemas["TaskReportCreate"];
export type TaskReportPublic = Schemas["TaskReportPublic"];
export type ReportReason = TaskReportCreate["reason"];
type ValidationError = Schemas["ValidationError"];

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

export interface ApiClientOptions {
  /** default "/api/v1" */
  baseUrl?: string;
  fetch?: typeof fetch;
  /** retries after the first attempt; default 4 */
  retries?: number;
  /** first backoff; doubles each retry; default 500 ms */
  backoffMs?: number;
  /** called before each retry with its number (1, 2, ...) and what failed */
  onRetry?: (attempt: number, error: unknown) => void;
  /** default setTimeout; tests pass an instant one */
  sleep?: (ms: number) => Promise<void>;
  /** per attempt; default 30 s (the scene: 4×) */
  timeoutMs?: number;
}

const MAX_RETRY_AFTER_MS = 60_000;
const SAFE_METHODS = new Set(["GET", "HEAD", "OPTIONS"]);
export const CSRF_HEADER = "X-CSRF-Token";

export class ApiClient {
  /** the CSRF token of the session cookie; set by {@link enter} */
  csrfToken: string | null = null;
  private readonly baseUrl: string;
  private readonly fetchFn: typeof fetch;
  private readonly retries: number;
  private readonly backoffMs: number;
  private readonly onRetry: ((attempt: number, error: unknown) => void) | undefined;
  private readonly sleep: (ms: number) => Promise<void>;
  private readonly timeoutMs: number;

  constructor(options: ApiClientOptions = {}) {
    this.baseUrl = (options.baseUrl ?? "/api/v1").replace(/\/+$/, "");
    const f = options.fetch ?? globalThis.fetch;
    this.fetchFn = (input, init) => f(input, init); // unbound window.fetch throws "Illegal invocation"
    this.retries = Math.max(0, Math.floor(options.retries ?? 4));
    this.backoffMs = Math.max(0, options.backoffMs ?? 500);
    this.onRetry = options.onRetry;
    this.sleep = options.sleep ?? ((ms) => new Promise((resolve) => setTimeout(resolve, ms)));
    this.timeoutMs = options.timeoutMs ?? 30_000;
  }

  /** ``POST /sessions``: opens or resumes a session (the cookie is the browser's to keep);
   * stores the CSRF token for the requests that follow. */
  async enter(body: EntryCreate): Promise<EntryPublic> {
    const entry = await this.json<EntryPublic>("POST", "/sessions", body);
    if (entry.csrf_token) this.csrfToken = entry.csrf_token;
    return entry;
  }

  session(id: number): Promise<SessionPublic> {
    return this.json("GET", `/sessions/${id}`);
  }

  assignment(id: number): Promise<AssignmentPayload> {
    return this.json("GET", `/assignments/${id}`);
  }

  /** The gzip-compressed binary PLY (the browser decompresses it: Content-Encoding: gzip). */
  async scene(assignmentId: number, lod: number): Promise<ArrayBuffer> {
    if (!Number.isInteger(lod) || lod < 0) throw new ApiError(422, [{ loc: ["query", "lod"], msg: `level of detail must be a whole number >= 0, got ${lod}`, type: "value_error" }]);
    const response = await this.request("GET", `/assignments/${assignmentId}/scene.ply?lod=${lod}`, undefined, "application/octet-stream", this.timeoutMs * 4);
    return response.arrayBuffer();
  }

  /** ``POST /assignments/{id}/demonstration``; retries send the same body and key. */
  submit(assignmentId: number, body: DemonstrationCreate): Promise<DemonstrationPublic> {
    return this.json("POST", `/assignments/${assignmentId}/demonstration`, body);
  }

  /** ``POST /assignments/{id}/heartbeat``: the worker is editing; keep the task reserved. */
  heartbeat(assignmentId: number): Promise<LeasePublic> {
    return this.json("POST", `/assignments/${assignmentId}/heartbeat`);
  }

  /** ``POST /assignments/{id}/skip``: the worker moves on (a retry answers the same report). */
  skip(assignmentId: number, body: TaskReportCreate): Promise<TaskReportPublic> {
    return this.json("POST", `/assignments/${assignmentId}/skip`, body);
  }

  /** ``POST /assignments/{id}/problems``: a problem report; the task stays open. */
  reportProblem(assignmentId: number, body: TaskReportCreate): Promise<TaskReportPublic> {
    return this.json("POST", `/assignments/${assignmentId}/problems`, body);
  }

  complete(sessionId: number): Promise<CompletionPublic> {
    return this.json("POST", `/sessions/${sessionId}/complete`);
  }

  private async json<T>(method: string, path: string, body?: unknown): Promise<T> {
    const response = await this.request(method, path, body === undefined ? undefined : JSON.stringify(body), "application/json", this.timeoutMs);
    try {
      return (await response.json()) as T;
    } catch (error) {
      throw new ApiError(response.status, null, `the server's answer is not JSON: ${String(error)}`);
    }
  }

  private async request(method: string, path: string, body: string | undefined, accept: string, timeoutMs: number): Promise<Response> {
    const headers: Record<string, string> = { Accept: accept };
    if (body !== undefined) headers["Content-Type"] = "application/json";
    if (this.csrfToken && !SAFE_METHODS.has(method)) headers[CSRF_HEADER] = this.csrfToken;
    for (let attempt = 0; ; attempt++) {
      let error: ApiError;
      let retryAfterMs = 0;
      const controller = typeof AbortController === "function" ? new AbortController() : null;
      const timer = controller ? setTimeout(() => controller.abort(), timeoutMs) : null;
      try {
        const response = await this.fetchFn(this.baseUrl + path, {
          method,
          headers,
          body,
          credentials: "same-origin",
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
      if (!error.retryable || attempt >= this.retries) throw error;
      this.onRetry?.(attempt + 1, error);
      await this.sleep(Math.max(this.backoffMs * 2 ** attempt, retryAfterMs));
    }
  }
}

async function errorDetail(response: Response): Promise<unknown> {
  try {
    const text = await response.text();
    try {
      const parsed = JSON.parse(text) as { detail?: unknown };
      return typeof parsed === "object" && parsed !== null && "detail" in parsed ? parsed.detail : parsed;
    } catch {
      return text || null;
    }
  } catch {
    return null;
  }
}

function retryAfter(response: Response): number {
  const value = Number(response.headers.get("Retry-After"));
  return Number.isFinite(value) && value > 0 ? Math.min(value * 1000, MAX_RETRY_AFTER_MS) : 0;
}
