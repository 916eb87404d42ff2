/**
 * What the jobs and models pages say about a job or a model version: whether it still
 * runs, what may be done to it, its progress in words, a metric with its spread. Pure
 * (the shapes are the API's, generated from its schema).
 */
import type { JobPublic, JobStatus, ModelVersion } from "../api/admin";

/** How often a page asks again while a job is queued or running (ms). */
export const POLL_MS = 3000;

export function isActive(status: JobStatus): boolean {
  return status === "queued" || status === "running";
}

/** A failed or cancelled job may be retried (the server makes a new job of it). */
export function mayRetry(status: JobStatus): boolean {
  return status === "failed" || status === "cancelled";
}

export function mayCancel(job: Pick<JobPublic, "status" | "cancel_requested">): boolean {
  return isActive(job.status) && !job.cancel_requested;
}

export function statusKind(status: JobStatus): "ok" | "warn" | "bad" | "info" | "muted" {
  if (status === "succeeded") return "ok";
  if (status === "failed") return "bad";
  if (status === "cancelled") return "muted";
  if (status === "running") return "info";
  return "warn";
}

export interface ProgressText {
  /** 0..1, or null when the job says nothing of how far it is */
  fraction: number | null;
  /** phase, fold, epoch, step and message, as far as the job reports them */
  label: string;
}

/** A job's progress: the bar's fraction and the words beside it. */
export function progressOf(job: Pick<JobPublic, "status" | "progress">): ProgressText {
  const p = job.progress;
  const parts: string[] = [];
  if (p.phase) parts.push(p.phase);
  if (p.fold !== null && p.fold !== undefined) parts.push(`fold ${p.fold}`);
  if (p.epoch !== null && p.epoch !== undefined) parts.push(p.epochs ? `epoch ${p.epoch}/${p.epochs}` : `epoch ${p.epoch}`);
  if (p.step !== null && p.step !== undefined) parts.push(p.steps ? `step ${p.step}/${p.steps}` : `step ${p.step}`);
  if (p.message) parts.push(p.message);
  let fraction = typeof p.percent === "number" && Number.isFinite(p.percent) ? Math.min(1, Math.max(0, p.percent / 100)) : null;
  if (job.status === "succeeded") fraction = 1;
  const pct = fraction === null ? "" : `${Math.round(fraction * 100)} %`;
  const label = [pct, parts.join(" · ")].filter(Boolean).join(" — ");
  return { fraction, label: label || (job.status === "queued" ? "waiting for a worker" : "") };
}

/** "claimed by w1, lease until 10:02:11" (expired leases said so), or "". */
export function holderOf(job: Pick<JobPublic, "status" | "claimed_by" | "lease_until">, now: Date = new Date()): string {
  if (!job.claimed_by) return "";
  if (job.status !== "running" || !job.lease_until) return `last held by ${job.claimed_by}`;
  const until = new Date(job.lease_until);
  if (Number.isNaN(until.getTime())) return job.claimed_by;
  const time = until.toLocaleTimeString();
  return until.getTime() < now.getTime() ? `${job.claimed_by}, lease expired at ${time}` : `${job.claimed_by}, lease until ${time}`;
}

export interface Spread {
  mean: number;
  std: number | null;
}

/** A metric of ``ModelVersion.metrics`` (``{"mean": m, "std": s}`` over folds), if any. */
export function spreadOf(metrics: ModelVersion["metrics"], name: string): Spread | null {
  const value: unknown = metrics[name];
  if (typeof value !== "object" || value === null) return null;
  const { mean, std } = value as { mean?: unknown; std?: unknown };
  if (typeof mean !== "number" || !Number.isFinite(mean)) return null;
  return { mean, std: typeof std === "number" && Number.isFinite(std) ? std : null };
}

/** "64.2 ± 7.6" (``digits`` decimals), "—" when absent. */
export function spreadText(spread: Spread | null, digits = 1, unit = ""): string {
  if (spread === null) return "—";
  const sd = spread.std === null ? "" : ` ± ${spread.std.toFixed(digits)}`;
  return `${spread.mean.toFixed(digits)}${sd}${unit}`;
}

/** How many folds the metrics were measured on, if they say. */
export function foldsOf(metrics: ModelVersion["metrics"]): number | null {
  const folds: unknown = metrics["folds"];
  return Array.isArray(folds) ? folds.length : typeof folds === "number" ? folds : null;
}

/** Bounds of the owner's reason for a promotion or a rollback (the server's ModelChange). */
export const REASON_MAX = 500;

/** The reason to send: trimmed, null when empty; an error text when too long. */
export function reasonOf(text: string): { reason: string | null; error: string | null } {
  const reason = text.trim();
  if (reason.length > REASON_MAX) return { reason: null, error: `at most ${REASON_MAX} characters (${reason.length} now)` };
  return { reason: reason || null, error: null };
}
