/**
 * The crowd API client, typed with the generated schema (src/api/schema.d.ts; regenerate
 * with `npm run gen:api`, never by hand), on the shared HTTP core (./http.ts).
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

export type ApiClientOptions = HttpOptions;

export class ApiClient {
  /** the worker token; set by {@link enter} */
  token: string | null = null;
  private readonly http: HttpClient;

  constructor(options: ApiClientOptions = {}) {
    this.http = new HttpClient(options);
  }

  /** ``POST /sessions``: opens or resumes a session; stores the worker token. */
  async enter(body: EntryCreate): Promise<EntryPublic> {
    const entry = await this.json<EntryPublic>("POST", "/sessions", body);
    if (entry.token) this.token = entry.token;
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
      headers: this.auth(),
      timeoutMs: this.http.timeoutMs * 4,
    });
    return response.arrayBuffer();
  }

  /** ``POST /assignments/{id}/demonstration``; retries send the same body and key. */
  submit(assignmentId: number, body: DemonstrationCreate): Promise<DemonstrationPublic> {
    return this.json("POST", `/assignments/${assignmentId}/demonstration`, body);
  }

  complete(sessionId: number): Promise<CompletionPublic> {
    return this.json("POST", `/sessions/${sessionId}/complete`);
  }

  private json<T>(method: string, path: string, body?: unknown): Promise<T> {
    return this.http.json<T>(method, path, body, { headers: this.auth() });
  }

  private auth(): Record<string, string> {
    return this.token ? { Authorization: `Bearer ${this.token}` } : {};
  }
}
