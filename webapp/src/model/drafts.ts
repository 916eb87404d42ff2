/**
 * Nothing is ever lost: work in progress and pending submissions in localStorage.
 *
 * - {@link DraftStore}: the editor's {@link Draft} per assignment, saved on every change.
 * - {@link Outbox}: a submission is stored *before* it is posted and cleared only once the
 *   server has acknowledged it, so a reload (or a crash, or a dead network) retries with
 *   the same idempotency key and the server answers with the demonstration it stored.
 */
import type { components } from "../api/schema";
import { ApiError } from "../api/client";
import { TrajectoryError, checkWaypoints, type Waypoint } from "./trajectory";
import type { Draft } from "./editbar";

type DemonstrationCreate = components["schemas"]["DemonstrationCreate"];
type DemonstrationPublic = components["schemas"]["DemonstrationPublic"];

/** What DraftStore and Outbox need of ``window.localStorage``. */
export type StorageLike = Pick<Storage, "getItem" | "setItem" | "removeItem" | "key" | "length">;

export const IDEMPOTENCY_KEY_PATTERN = /^[A-Za-z0-9_-]{8,100}$/;

/** 24 URL-safe random characters (144 bits); works outside secure contexts too. */
export function newIdempotencyKey(): string {
  const bytes = new Uint8Array(18);
  const c = globalThis.crypto;
  if (c?.getRandomValues) c.getRandomValues(bytes);
  else for (let i = 0; i < bytes.length; i++) bytes[i] = Math.floor(Math.random() * 256);
  const alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";
  let out = "";
  for (let i = 0; i < bytes.length; i += 3) {
    const n = (bytes[i]! << 16) | (bytes[i + 1]! << 8) | bytes[i + 2]!;
    out += alphabet[(n >> 18) & 63]! + alphabet[(n >> 12) & 63]! + alphabet[(n >> 6) & 63]! + alphabet[n & 63]!;
  }
  return out;
}

function readJson(storage: StorageLike, key: string): unknown {
  const text = storage.getItem(key);
  if (text === null) return null;
  try {
    return JSON.parse(text) as unknown;
  } catch {
    return null;
  }
}

function isWaypoints(value: unknown, allowEmpty = false): value is Waypoint[] {
  if (!Array.isArray(value)) return false;
  if (allowEmpty && value.length === 0) return true;
  try {
    checkWaypoints(value as Waypoint[]);
    return true;
  } catch (error) {
    if (error instanceof TrajectoryError) return false;
    throw error;
  }
}

/** The shape of a {@link Draft} (its waypoints checked); EditBarModel.fromDraft checks the rest. */
export function isDraft(value: unknown): value is Draft {
  if (typeof value !== "object" || value === null) return false;
  const d = value as Partial<Draft>;
  const stats = d.stats as Record<string, unknown> | undefined;
  return (
    d.version === 1 &&
    isWaypoints(d.seed) &&
    isWaypoints(d.waypoints) &&
    typeof stats === "object" &&
    stats !== null &&
    ["edit_count", "waypoints_added", "waypoints_removed"].every((k) => Number.isInteger(stats[k])) &&
    [d.undo, d.redo].every((s) => s === undefined || (Array.isArray(s) && s.every((w) => isWaypoints(w))))
  );
}

export class DraftStore {
  constructor(
    private readonly storage: StorageLike,
    private readonly namespace: string,
  ) {}

  private key(assignmentId: number): string {
    return `${this.namespace}:draft:${assignmentId}`;
  }

  /**
   * Saves the draft (stamping ``savedAt``). If the storage refuses it (quota), tries again
   * without the undo history; returns false only if even that fails.
   */
  save(assignmentId: number, draft: Draft): boolean {
    const stamped: Draft = { ...draft, savedAt: Date.now() };
    for (const attempt of [stamped, { ...stamped, undo: [], redo: [] }]) {
      try {
        this.storage.setItem(this.key(assignmentId), JSON.stringify(attempt));
        return true;
      } catch {
        // quota exceeded or storage disabled: try the smaller form, then give up
      }
    }
    return false;
  }

  /** The saved draft, or null if there is none or it cannot be read. */
  load(assignmentId: number): Draft | null {
    const value = readJson(this.storage, this.key(assignmentId));
    return isDraft(value) ? value : null;
  }

  clear(assignmentId: number): void {
    this.storage.removeItem(this.key(assignmentId));
  }
}

/** A submission stored before it is posted. */
export interface PendingSubmission {
  assignmentId: number;
  idempotencyKey: string;
  body: DemonstrationCreate;
  createdAt: number;
}

function isPending(value: unknown): value is PendingSubmission {
  if (typeof value !== "object" || value === null) return false;
  const p = value as Partial<PendingSubmission>;
  return (
    Number.isInteger(p.assignmentId) &&
    typeof p.idempotencyKey === "string" &&
    IDEMPOTENCY_KEY_PATTERN.test(p.idempotencyKey) &&
    typeof p.body === "object" &&
    p.body !== null &&
    p.body.idempotency_key === p.idempotencyKey &&
    isWaypoints(p.body.waypoints)
  );
}

export class Outbox {
  constructor(
    private readonly storage: StorageLike,
    private readonly namespace: string,
  ) {}

  private prefix(): string {
    return `${this.namespace}:outbox:`;
  }

  /** Stores ``pending``; throws if the storage refuses (then do not post: it could be lost). */
  put(pending: PendingSubmission): void {
    if (!IDEMPOTENCY_KEY_PATTERN.test(pending.idempotencyKey) || pending.body.idempotency_key !== pending.idempotencyKey) {
      throw new Error("a pending submission needs a valid idempotency key, the same as its body's");
    }
    this.storage.setItem(this.prefix() + pending.assignmentId, JSON.stringify(pending));
  }

  get(assignmentId: number): PendingSubmission | null {
    const value = readJson(this.storage, this.prefix() + assignmentId);
    return isPending(value) && value.assignmentId === assignmentId ? value : null;
  }

  clear(assignmentId: number): void {
    this.storage.removeItem(this.prefix() + assignmentId);
  }

  /** Every readable pending submission, oldest first. */
  pending(): PendingSubmission[] {
    const out: PendingSubmission[] = [];
    for (let i = 0; i < this.storage.length; i++) {
      const key = this.storage.key(i);
      if (key === null || !key.startsWith(this.prefix())) continue;
      const p = this.get(Number(key.slice(this.prefix().length)));
      if (p) out.push(p);
    }
    return out.sort((a, b) => a.createdAt - b.createdAt);
  }
}

/** What delivery needs of ApiClient. */
export interface Submitter {
  submit(assignmentId: number, body: DemonstrationCreate): Promise<DemonstrationPublic>;
}

/** A failure that no retry can fix (4xx other than 408 and 429): the server refused the body. */
export function isPermanentFailure(error: unknown): boolean {
  return error instanceof ApiError && error.status >= 400 && error.status < 500 && error.status !== 408 && error.status !== 429;
}

/**
 * Submits through the outbox: if a submission for this assignment is already pending it is
 * sent again as it is (same key, same body — the first post may have been stored); otherwise
 * ``build(newKey)`` is stored, then posted. Cleared once acknowledged, and also on a
 * permanent failure (the error is rethrown, and the editor's draft is still there to fix);
 * kept on network errors and 5xx, for {@link flushOutbox} or a reload to retry.
 */
export async function submitThroughOutbox(
  outbox: Outbox,
  api: Submitter,
  assignmentId: number,
  build: (idempotencyKey: string) => DemonstrationCreate,
): Promise<DemonstrationPublic> {
  let pending = outbox.get(assignmentId);
  if (!pending) {
    const idempotencyKey = newIdempotencyKey();
    pending = { assignmentId, idempotencyKey, body: build(idempotencyKey), createdAt: Date.now() };
    outbox.put(pending);
  }
  return deliver(outbox, api, pending);
}

async function deliver(outbox: Outbox, api: Submitter, pending: PendingSubmission): Promise<DemonstrationPublic> {
  try {
    const stored = await api.submit(pending.assignmentId, pending.body);
    outbox.clear(pending.assignmentId);
    return stored;
  } catch (error) {
    if (isPermanentFailure(error)) outbox.clear(pending.assignmentId);
    throw error;
  }
}

export interface FlushResult {
  delivered: DemonstrationPublic[];
  failed: { assignmentId: number; error: unknown }[];
}

/** Retries every pending submission (e.g. on start-up), each with its own key. */
export async function flushOutbox(outbox: Outbox, api: Submitter): Promise<FlushResult> {
  const result: FlushResult = { delivered: [], failed: [] };
  for (const pending of outbox.pending()) {
    try {
      result.delivered.push(await deliver(outbox, api, pending));
    } catch (error) {
      result.failed.push({ assignmentId: pending.assignmentId, error });
    }
  }
  return result;
}

/** A Storage in memory (tests; or the fallback when localStorage is disabled). */
export class MemoryStorage implements StorageLike {
  private readonly items = new Map<string, string>();
  /** setItem throws once the stored text would exceed this many characters (like a quota). */
  constructor(private readonly quota = Infinity) {}
  get length(): number {
    return this.items.size;
  }
  key(index: number): string | null {
    return [...this.items.keys()][index] ?? null;
  }
  getItem(key: string): string | null {
    return this.items.get(key) ?? null;
  }
  setItem(key: string, value: string): void {
    const used = [...this.items].reduce((s, [k, v]) => s + (k === key ? 0 : k.length + v.length), 0);
    if (used + key.length + value.length > this.quota) throw new Error("QuotaExceededError: storage is full");
    this.items.set(key, String(value));
  }
  removeItem(key: string): void {
    this.items.delete(key);
  }
  clear(): void {
    this.items.clear();
  }
}
