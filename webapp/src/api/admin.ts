/**
 * The dashboard's API client: every admin route, typed with the generated schema
 * (src/api/schema.d.ts), on the shared HTTP core. Reads are retried like the worker's
 * calls; writes are sent once (a retry could do them twice). A 401, or a 403 that says
 * the caller is no admin, ends the session (the dashboard shows the login again). The
 * token is short-lived: the client refreshes it before it expires, and sign-out asks the
 * server to revoke it.
 */
import type { AdminSession } from "../admin/session";
import { ApiError, HttpClient, detailOf, type HttpOptions } from "./http";
import type { components, operations } from "./schema";

type S = components["schemas"];
type Body<Op extends keyof operations> = operations[Op] extends { requestBody?: { content: { "application/json": infer B } } } ? B : never;

export type AdminPublic = S["AdminPublic"];
export type AdminCreated = S["AdminCreated"];
export type AuditEntry = S["AuditEntryPublic"];
export type AuditPublic = S["AuditPublic"];
export type FoldPublic = S["FoldPublic"];
export type FoldMove = S["FoldMove"];
export type ObjectPublic = S["ObjectPublic"];
export type ObjectDetail = S["ObjectDetail"];
export type PartPublic = S["PartPublic"];
export type ManualDetail = S["ManualDetail"];
export type ManualSaved = S["ManualSaved"];
export type SceneDetail = S["SceneDetail"];
export type SceneLabels = S["SceneLabels"];
export type SceneUpload = S["SceneUploadPublic"];
export type TaskQuality = S["TaskQuality"];
export type TaskQualityDetail = S["TaskQualityDetail"];
export type DemonstrationQuality = S["DemonstrationQuality"];
export type WorkerQuality = S["WorkerQuality"];
export type DemonstrationRecord = S["DemonstrationRecord"];
export type Reviewed = S["ReviewedPublic"];
export type PartCreate = S["PartCreate"];
export type PartUpdate = S["PartUpdate"];
export type JointIn = S["JointIn"];
export type ManualWrite = S["ManualWrite"];
export type PlaneChange = S["PlaneChange"];
export type ReviewIn = S["ReviewIn"];
export type AdminCreate = Body<"invite_admin_api_v1_admin_admins_post">;
export type AdminUpdate = Body<"update_admin_api_v1_admin_admins__admin_id__patch">;
export type Role = AdminPublic["role"];
export type StudyPublic = S["StudyPublic"];
export type StudyDetail = S["StudyDetail"];
export type StudyCreate = S["StudyCreate"];
export type StudyUpdate = S["StudyUpdate"];
export type StudyLink = S["StudyLinkPublic"];
export type StudyLinkCreate = S["StudyLinkCreate"];
export type StudyProgress = S["StudyProgress"];
export type StudyTask = S["StudyTaskPublic"];
export type ExpertTask = S["ExpertTaskPayload"];
export type ExpertStart = ExpertTask["start"];
export type ExpertCreate = S["ExpertDemonstrationCreate"];
export type ExpertPublic = S["ExpertPublic"];
export type JobPublic = S["JobPublic"];
export type JobStatus = JobPublic["status"];
export type SkippedRow = S["SkippedRow"];
export type ModelVersion = S["ModelVersionPublic"];
export type ModelVersionDetail = S["ModelVersionDetail"];
export type ApiKeyPublic = S["ApiKeyPublic"];
export type ApiKeyCreated = S["ApiKeyCreated"];
/** Where up roughly is in an uploaded scan: one depth frame (camera), about z up, or a guess. */
export type UpHint = NonNullable<S["Body_upload_scene_api_v1_admin_scenes_post"]["up"]>;

export interface ExportQuery {
  fold?: number | null;
  study?: number | null;
  include_rejected?: boolean;
}

/** Upload progress: bytes sent of the total. */
export type UploadProgress = (sent: number, total: number) => void;

/** The part of XMLHttpRequest an upload uses (tests pass a fake). */
export interface Uploader {
  open(method: string, url: string): void;
  setRequestHeader(name: string, value: string): void;
  send(body: FormData): void;
  readonly status: number;
  readonly responseText: string;
  upload: { onprogress: ((e: { loaded: number; total: number; lengthComputable: boolean }) => void) | null };
  onload: (() => void) | null;
  onerror: (() => void) | null;
}

/** Timers of the token refresh (tests pass fakes). */
export interface Timers {
  set(run: () => void, delayMs: number): unknown;
  clear(id: unknown): void;
}

export interface AdminClientOptions extends HttpOptions {
  session: AdminSession;
  uploader?: () => Uploader;
  timers?: Timers;
}

/** The token is refreshed when this share of its lifetime has passed. */
const REFRESH_AT = 0.6;
/** After a refresh that found no server, the next try comes this much later. */
const REFRESH_RETRY_MS = 30_000;
const browserTimers: Timers = {
  set: (run, delayMs) => setTimeout(run, delayMs),
  clear: (id) => clearTimeout(id as ReturnType<typeof setTimeout>),
};

function query(params: Record<string, string | number | boolean | null | undefined>): string {
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(params)) if (v !== null && v !== undefined) q.set(k, String(v));
  const s = q.toString();
  return s ? `?${s}` : "";
}

export class AdminClient {
  readonly session: AdminSession;
  private readonly http: HttpClient;
  private readonly uploader: () => Uploader;
  private readonly timers: Timers;
  private refreshTimer: unknown = null;

  constructor(options: AdminClientOptions) {
    this.session = options.session;
    this.http = new HttpClient(options);
    this.uploader = options.uploader ?? (() => new XMLHttpRequest() as unknown as Uploader);
    this.timers = options.timers ?? browserTimers;
    this.session.onEnd(() => this.stopRefresh());
  }

  // -- account ------------------------------------------------------------------------------
  async login(username: string, password: string): Promise<AdminPublic> {
    const token = await this.http.json<S["Token"]>("POST", "/admin/login", { username, password }, { retry: false });
    this.startToken(token);
    return this.me();
  }

  /** Sign out: the server revokes every token of the account, then the session ends here
   * (also when the server cannot be reached: the token then lapses by itself). */
  async logout(): Promise<void> {
    if (this.session.signedIn) {
      try {
        await this.http.request("POST", "/admin/logout", { headers: this.session.headers(), retry: false });
      } catch {
        // signed out here all the same
      }
    }
    this.session.end();
  }

  /** A fresh token for the same sign-in (``POST /admin/refresh``), before this one expires. */
  async refresh(): Promise<void> {
    const token = await this.write<S["Token"]>("POST", "/admin/refresh");
    this.startToken(token);
  }

  private startToken(token: S["Token"]): void {
    this.session.begin(token.access_token);
    this.scheduleRefresh(token.expires_in * REFRESH_AT * 1000);
  }

  private scheduleRefresh(delayMs: number): void {
    this.stopRefresh();
    this.refreshTimer = this.timers.set(() => {
      this.refreshTimer = null;
      this.refresh().catch((error: unknown) => {
        // signed out (401/403 ended the session), or the server is away: try again soon
        if (this.session.signedIn && !(error instanceof ApiError && (error.status === 401 || error.status === 403))) {
          this.scheduleRefresh(REFRESH_RETRY_MS);
        }
      });
    }, Math.max(delayMs, 1000));
  }

  private stopRefresh(): void {
    if (this.refreshTimer !== null) this.timers.clear(this.refreshTimer);
    this.refreshTimer = null;
  }

  me(): Promise<AdminPublic> {
    return this.get("/admin/me");
  }

  // -- scenes -------------------------------------------------------------------------------
  /** ``POST /admin/scenes`` as multipart form data, reporting upload progress. */
  uploadScene(file: Blob, name: string, objectName: string, up: UpHint, progress?: UploadProgress): Promise<SceneUpload> {
    return new Promise((resolve, reject) => {
      const xhr = this.uploader();
      xhr.open("POST", `${this.http.baseUrl}/admin/scenes`);
      for (const [k, v] of Object.entries(this.session.headers())) xhr.setRequestHeader(k, v);
      xhr.setRequestHeader("Accept", "application/json");
      xhr.upload.onprogress = (e) => {
        if (e.lengthComputable) progress?.(e.loaded, e.total);
      };
      xhr.onload = () => {
        if (xhr.status >= 200 && xhr.status < 300) {
          try {
            resolve(JSON.parse(xhr.responseText) as SceneUpload);
          } catch (error) {
            reject(new ApiError(xhr.status, null, `the server's answer is not JSON: ${String(error)}`));
          }
          return;
        }
        const error = new ApiError(xhr.status, detailOf(xhr.responseText));
        this.checkAuth(error);
        reject(error);
      };
      xhr.onerror = () => reject(new ApiError(0, null, "no answer from the server (the upload was interrupted)"));
      const form = new FormData();
      form.append("object", objectName);
      form.append("up", up);
      form.append("file", file, name);
      xhr.send(form);
    });
  }

  scene(id: number): Promise<SceneDetail> {
    return this.get(`/admin/scenes/${id}`);
  }

  async scenePly(id: number, lod: number): Promise<ArrayBuffer> {
    const response = await this.guard(() =>
      this.http.request("GET", `/admin/scenes/${id}/scene.ply?lod=${lod}`, {
        accept: "application/octet-stream",
        headers: this.session.headers(),
        timeoutMs: this.http.timeoutMs * 4,
      }),
    );
    return response.arrayBuffer();
  }

  labels(id: number, lod: number): Promise<SceneLabels> {
    return this.get(`/admin/scenes/${id}/labels?lod=${lod}`);
  }

  changePlane(id: number, change: PlaneChange): Promise<SceneDetail> {
    return this.write("PUT", `/admin/scenes/${id}/plane`, change);
  }

  segment(id: number): Promise<SceneDetail> {
    return this.write("POST", `/admin/scenes/${id}/segmentation`);
  }

  // -- objects, parts, manuals, folds ------------------------------------------------------------
  objects(fold?: number): Promise<S["ObjectsPublic"]> {
    return this.get(`/admin/objects${query({ fold, limit: 500 })}`);
  }

  object(id: number): Promise<ObjectDetail> {
    return this.get(`/admin/objects/${id}`);
  }

  partClasses(): Promise<S["PartClassesPublic"]> {
    return this.get("/admin/part-classes");
  }

  createPart(objectId: number, body: PartCreate): Promise<PartPublic> {
    return this.write("POST", `/admin/objects/${objectId}/parts`, body);
  }

  updatePart(partId: number, body: PartUpdate): Promise<PartPublic> {
    return this.write("PATCH", `/admin/parts/${partId}`, body);
  }

  deletePart(partId: number): Promise<void> {
    return this.write("DELETE", `/admin/parts/${partId}`);
  }

  createManual(objectId: number, body: ManualWrite): Promise<ManualDetail> {
    return this.write("POST", `/admin/objects/${objectId}/manuals`, body);
  }

  saveManual(manualId: number, body: ManualWrite): Promise<ManualSaved> {
    return this.write("PUT", `/admin/manuals/${manualId}`, body);
  }

  deleteManual(manualId: number): Promise<S["Message"]> {
    return this.write("DELETE", `/admin/manuals/${manualId}`);
  }

  folds(): Promise<S["FoldsPublic"]> {
    return this.get("/admin/folds");
  }

  setFold(objectId: number, fold: number | null): Promise<ObjectDetail> {
    return this.write("PUT", `/admin/objects/${objectId}/fold`, { fold });
  }

  balanceFolds(onlyUnassigned: boolean): Promise<S["FoldMovesPublic"]> {
    return this.write("POST", "/admin/folds/balance", { only_unassigned: onlyUnassigned });
  }

  // -- quality --------------------------------------------------------------------------------
  tasks(): Promise<S["TasksQualityPublic"]> {
    return this.get("/admin/quality/tasks");
  }

  task(stepId: number): Promise<TaskQualityDetail> {
    return this.get(`/admin/quality/tasks/${stepId}`);
  }

  workers(): Promise<S["WorkersQualityPublic"]> {
    return this.get("/admin/quality/workers");
  }

  reviewDemonstration(id: number, body: ReviewIn): Promise<Reviewed> {
    return this.write("POST", `/admin/demonstrations/${id}/review`, body);
  }

  reviewWorker(id: number, body: ReviewIn): Promise<Reviewed> {
    return this.write("POST", `/admin/workers/${id}/review`, body);
  }

  flagWorker(id: number, flagged: boolean, reason: string | null): Promise<S["Message"]> {
    return this.write("PUT", `/admin/workers/${id}/flag`, { flagged, reason });
  }

  // -- data out ----------------------------------------------------------------------------------
  exportJson(q: ExportQuery & { source?: "crowd" | "expert"; skip?: number; limit?: number }): Promise<S["DemonstrationsPublic"]> {
    return this.get(`/admin/export/demonstrations${query({ ...q })}`);
  }

  async exportZip(q: ExportQuery): Promise<Blob> {
    const response = await this.guard(() =>
      this.http.request("GET", `/admin/export/robobarista.zip${query({ ...q })}`, {
        accept: "application/zip",
        headers: this.session.headers(),
        timeoutMs: this.http.timeoutMs * 10,
      }),
    );
    return response.blob();
  }

  // -- studies ------------------------------------------------------------------------------------
  studies(): Promise<S["StudiesPublic"]> {
    return this.get("/admin/studies");
  }

  study(id: number): Promise<StudyDetail> {
    return this.get(`/admin/studies/${id}`);
  }

  studyProgress(id: number): Promise<StudyProgress> {
    return this.get(`/admin/studies/${id}/progress`);
  }

  createStudy(body: StudyCreate): Promise<StudyDetail> {
    return this.write("POST", "/admin/studies", body);
  }

  updateStudy(id: number, body: StudyUpdate): Promise<StudyDetail> {
    return this.write("PATCH", `/admin/studies/${id}`, body);
  }

  setStudyStatus(id: number, status: StudyPublic["status"]): Promise<StudyDetail> {
    return this.write("PUT", `/admin/studies/${id}/status`, { status });
  }

  createLink(id: number, body: StudyLinkCreate): Promise<StudyLink> {
    return this.write("POST", `/admin/studies/${id}/links`, body);
  }

  revokeLink(id: number, linkId: number): Promise<StudyLink> {
    return this.write("DELETE", `/admin/studies/${id}/links/${linkId}`);
  }

  // -- expert demonstrations --------------------------------------------------------------------------
  expertTask(stepId: number, start: ExpertStart): Promise<ExpertTask> {
    return this.get(`/admin/expert/tasks/${stepId}${query({ start })}`);
  }

  recordExpert(stepId: number, body: ExpertCreate): Promise<ExpertPublic> {
    return this.write("POST", `/admin/expert/tasks/${stepId}/demonstrations`, body);
  }

  // -- accounts and the audit log ------------------------------------------------------------------
  admins(): Promise<S["AdminsPublic"]> {
    return this.get("/admin/admins");
  }

  inviteAdmin(body: AdminCreate): Promise<AdminCreated> {
    return this.write("POST", "/admin/admins", body);
  }

  updateAdmin(id: number, body: AdminUpdate): Promise<AdminPublic> {
    return this.write("PATCH", `/admin/admins/${id}`, body);
  }

  audit(q: { action?: string; skip?: number; limit?: number }): Promise<AuditPublic> {
    return this.get(`/admin/audit${query(q)}`);
  }

  // -- the learning loop: jobs, models, robots' API keys -------------------------------------------
  jobs(q: { status?: JobStatus; kind?: string; limit?: number } = {}): Promise<S["JobsPublic"]> {
    return this.get(`/admin/jobs${query({ limit: 100, ...q })}`);
  }

  job(id: number): Promise<JobPublic> {
    return this.get(`/admin/jobs/${id}`);
  }

  /** Retrain now, with the settings' recipe. */
  retrainNow(): Promise<JobPublic> {
    return this.write("POST", "/admin/jobs", { kind: "retrain" });
  }

  cancelJob(id: number): Promise<JobPublic> {
    return this.write("POST", `/admin/jobs/${id}/cancel`);
  }

  /** A failed or cancelled job again: the answer is the new job. */
  retryJob(id: number): Promise<JobPublic> {
    return this.write("POST", `/admin/jobs/${id}/retry`);
  }

  models(): Promise<S["ModelVersionsPublic"]> {
    return this.get("/admin/models?limit=200");
  }

  model(id: number): Promise<ModelVersionDetail> {
    return this.get(`/admin/models/${id}`);
  }

  promote(id: number, reason: string | null): Promise<ModelVersion> {
    return this.write("POST", `/admin/models/${id}/promote`, { reason } satisfies S["ModelChange"]);
  }

  rollback(reason: string | null): Promise<ModelVersion> {
    return this.write("POST", "/admin/models/rollback", { reason } satisfies S["ModelChange"]);
  }

  /** A plot of a version's evaluation (``ModelVersionDetail.plots``: a URL under the API). */
  async plot(url: string): Promise<Blob> {
    const path = url.startsWith(this.http.baseUrl) ? url.slice(this.http.baseUrl.length) : url;
    const response = await this.guard(() => this.http.request("GET", path, { accept: "image/png", headers: this.session.headers() }));
    return response.blob();
  }

  apiKeys(): Promise<S["ApiKeysPublic"]> {
    return this.get("/admin/api-keys");
  }

  createApiKey(name: string): Promise<ApiKeyCreated> {
    return this.write("POST", "/admin/api-keys", { name } satisfies S["ApiKeyCreate"]);
  }

  revokeApiKey(id: number): Promise<ApiKeyPublic> {
    return this.write("POST", `/admin/api-keys/${id}/revoke`);
  }

  // -- internals ------------------------------------------------------------------------------------
  private get<T>(path: string): Promise<T> {
    return this.guard(() => this.http.json<T>("GET", path, undefined, { headers: this.session.headers() }));
  }

  private write<T>(method: string, path: string, body?: unknown): Promise<T> {
    return this.guard(() => this.http.json<T>(method, path, body, { headers: this.session.headers(), retry: false }));
  }

  private async guard<T>(call: () => Promise<T>): Promise<T> {
    try {
      return await call();
    } catch (error) {
      if (error instanceof ApiError) this.checkAuth(error);
      throw error;
    }
  }

  /** The server no longer knows the caller: the session is over. */
  private checkAuth(error: ApiError): void {
    if (error.status === 401 || (error.status === 403 && error.message.includes("admins only"))) this.session.end();
  }
}
