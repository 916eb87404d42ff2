/**
 * The crowd API client, typed with the generated schema (src/api/schema.d.ts; regenerate
 * with `npm run gen:api`, never by hand), on the shared HTTP core (./http.ts).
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
import { ApiError, HttpClient, type HttpOptions } from "./http";
import type { components, operations } from "./schema";

export { ApiError, describeDetail, fieldErrors, type FieldError } from "./http";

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

export type ApiClientOptions = HttpOptions;

const SAFE_METHODS = new Set(["GET", "HEAD", "OPTIONS"]);
export const CSRF_HEADER = "X-CSRF-Token";

export class ApiClient {
  /** the CSRF token of the session cookie; set by {@link enter} */
  csrfToken: string | null = null;
  private readonly http: HttpClient;

  constructor(options: ApiClientOptions = {}) {
    this.http = new HttpClient(options);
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
    const response = await this.http.request("GET", `/assignments/${assignmentId}/scene.ply?lod=${lod}`, {
      accept: "application/octet-stream",
      timeoutMs: this.http.timeoutMs * 4,
    });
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

  private json<T>(method: string, path: string, body?: unknown): Promise<T> {
    const headers: Record<string, string> = {};
    if (this.csrfToken && !SAFE_METHODS.has(method)) headers[CSRF_HEADER] = this.csrfToken;
    return this.http.json<T>(method, path, body, { headers });
  }
}
