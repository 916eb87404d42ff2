/**
 * The edit-bar model: the trajectory being edited, as an undoable document.
 *
 * Snapshots are immutable (deeply frozen): ``waypoints`` may be kept and compared by
 * identity; a new array comes with every change. Pure — no DOM, no three.js.
 */
import type { components } from "../api/schema";
import { DEFAULT_INTERPOLATION, interpolateKeys, poseAt, timeline, type TimelineSample } from "./interpolation";
import { normalize, norm } from "./rotations";
import {
  GRIPPERS,
  TrajectoryError,
  checkWaypoints,
  cloneWaypoints,
  sameWaypoints,
  type Gripper,
  type Quat,
  type Vec3,
  type Waypoint,
} from "./trajectory";

type DemonstrationCreate = components["schemas"]["DemonstrationCreate"];
type LimitsPublic = components["schemas"]["LimitsPublic"];

export interface Limits {
  maxWaypoints: number;
  workspaceHalfExtentM: number;
}

/** Effort counters sent with a demonstration (``DemonstrationStats`` without the duration). */
export interface EditStats {
  edit_count: number;
  waypoints_added: number;
  waypoints_removed: number;
}

/** Work in progress, as {@link DraftStore} keeps it (JSON-safe). */
export interface Draft {
  version: 1;
  /** the seeded trajectory, for reset */
  seed: Waypoint[];
  waypoints: Waypoint[];
  stats: EditStats;
  /** oldest first; optional */
  undo?: Waypoint[][];
  redo?: Waypoint[][];
  selected?: number | null;
  /** free for the UI, e.g. when the assignment was opened (ms since the epoch) */
  startedAt?: number;
  /** set by DraftStore.save (ms since the epoch) */
  savedAt?: number;
}

/** An edit the model refuses; ``message`` says why, for the worker. */
export class EditError extends Error {
  override name = "EditError";
}

/** At most this many undo steps are kept (and {@link DRAFT_HISTORY} in a draft). */
export const UNDO_LIMIT = 500;
/** The fewest waypoints a demonstration has (the server's DemonstrationCreate: two distinct). */
export const MIN_WAYPOINTS = 2;
export const DRAFT_HISTORY = 50;

export function limitsFromPayload(limits: LimitsPublic): Limits {
  return { maxWaypoints: limits.max_waypoints, workspaceHalfExtentM: limits.workspace_half_extent_m };
}

interface Snapshot {
  waypoints: readonly Waypoint[];
  selected: number | null;
}

function freeze(w: readonly Waypoint[]): readonly Waypoint[] {
  for (const wp of w) {
    Object.freeze(wp.translation);
    Object.freeze(wp.rotation);
    Object.freeze(wp);
  }
  return Object.freeze(w);
}

function checkLimits(limits: Limits): Limits {
  if (!(Number.isInteger(limits.maxWaypoints) && limits.maxWaypoints >= 1)) {
    throw new EditError(`maxWaypoints must be a whole number >= 1, got ${limits.maxWaypoints}`);
  }
  if (!(Number.isFinite(limits.workspaceHalfExtentM) && limits.workspaceHalfExtentM > 0)) {
    throw new EditError(`workspaceHalfExtentM must be a positive number, got ${limits.workspaceHalfExtentM}`);
  }
  return { ...limits };
}

function clamp(v: number, bound: number): number {
  return Math.min(bound, Math.max(-bound, v));
}

/** Checked, normalised copies; a bad seed or draft is an {@link EditError}. */
function checked(w: readonly Waypoint[], what: string, limits: Limits): Waypoint[] {
  try {
    return checkWaypoints(w).map((wp) => ({
      gripper: wp.gripper,
      translation: wp.translation.map((v) => clamp(v, limits.workspaceHalfExtentM)) as Vec3,
      rotation: wp.rotation,
    }));
  } catch (error) {
    if (error instanceof TrajectoryError) throw new EditError(`${what}: ${error.message}`);
    throw error;
  }
}

const NEXT_GRIPPER: Record<Gripper, Gripper> = { open: "closed", closed: "open", holding: "open" };

export class EditBarModel {
  readonly limits: Readonly<Limits>;
  private readonly seed: readonly Waypoint[];
  private current: readonly Waypoint[];
  private _selected: number | null = null;
  private _playhead = 0;
  private _revision = 0;
  private undoStack: Snapshot[] = [];
  private redoStack: Snapshot[] = [];
  private gesture: { depth: number; before: Snapshot } | null = null;
  private counts: EditStats = { edit_count: 0, waypoints_added: 0, waypoints_removed: 0 };
  private readonly listeners = new Set<() => void>();
  private cache: { revision: number; samples: TimelineSample[] } | null = null;

  /** ``initial``: the seeded trajectory (checked, normalised, clamped to the workspace). */
  constructor(initial: readonly Waypoint[], limits: Limits) {
    this.limits = Object.freeze(checkLimits(limits));
    this.seed = freeze(checked(initial, "seeded trajectory", this.limits));
    this.current = this.seed;
  }

  get waypoints(): readonly Waypoint[] {
    return this.current;
  }
  /** Bumped by every change (edit, selection, playhead): a cheap key for memoising views. */
  get revision(): number {
    return this._revision;
  }
  get selected(): number | null {
    return this._selected;
  }
  get playhead(): number {
    return this._playhead;
  }
  get canUndo(): boolean {
    return this.undoStack.length > 0 || this.gestureChanged();
  }
  get canRedo(): boolean {
    return this.redoStack.length > 0 && this.gesture === null;
  }
  get inGesture(): boolean {
    return this.gesture !== null;
  }

  select(i: number | null): void {
    if (i !== null) this.index(i);
    if (i === this._selected) return;
    this._selected = i;
    this.changed();
  }

  /** Playback / scrub position, 0..1 (clamped); not an undo step. */
  setPlayhead(time: number): void {
    if (!Number.isFinite(time)) throw new EditError(`playhead must be a number in 0..1, got ${time}`);
    const t = Math.min(1, Math.max(0, time));
    if (t === this._playhead) return;
    this._playhead = t;
    this.changed();
  }

  /** The edit bar's samples ({@link timeline}), memoised per revision. */
  timeline(): TimelineSample[] {
    if (this.cache?.revision !== this._revision) {
      this.cache = { revision: this._revision, samples: timeline(this.current, DEFAULT_INTERPOLATION) };
    }
    return this.cache.samples;
  }

  /** The pose at ``time`` along the smooth trajectory ({@link poseAt}). */
  poseAt(time: number = this._playhead): Waypoint {
    return poseAt(this.current, time);
  }

  /**
   * "+" on an interpolated point: a new key waypoint with the interpolated pose between key
   * ``segment`` and ``segment + 1`` at fraction ``u``. Its gripper is the state the move is
   * made in — key ``segment + 1``'s (a change of state happens at key ``segment``'s pose) —
   * so the smooth trajectory keeps its path. Returns the new index and selects it.
   */
  insertAt(segment: number, u: number): number {
    const n = this.current.length;
    if (!Number.isInteger(segment) || segment < 0 || segment >= n - 1) {
      throw new EditError(`no segment ${segment} to add a waypoint in: there are ${n - 1} between ${n} waypoints`);
    }
    if (!(u >= 0 && u <= 1)) throw new EditError(`the new waypoint must lie between two waypoints (fraction 0..1), got ${u}`);
    if (n >= this.limits.maxWaypoints) {
      throw new EditError(`a trajectory has at most ${this.limits.maxWaypoints} waypoints; remove one first`);
    }
    const wp = interpolateKeys(this.current, segment, u);
    wp.translation = wp.translation.map((v) => clamp(v, this.limits.workspaceHalfExtentM)) as Vec3;
    const next = [...this.current];
    next.splice(segment + 1, 0, wp);
    this.counts.waypoints_added += 1;
    this.commit(next, segment + 1);
    return segment + 1;
  }

  /** "−": removes waypoint ``i``; keeps at least two (a demonstration moves). */
  remove(i: number): void {
    this.index(i);
    if (this.current.length <= MIN_WAYPOINTS) {
      throw new EditError(`a trajectory needs at least ${MIN_WAYPOINTS} waypoints: add one before removing this one`);
    }
    const next = this.current.filter((_, k) => k !== i);
    const s = this._selected;
    const selected = s === null ? null : s === i ? Math.max(0, i - 1) : s > i ? s - 1 : s;
    this.counts.waypoints_removed += 1;
    this.commit(next, selected);
  }

  /** open ↔ closed; holding → open. */
  toggleGripper(i: number): void {
    this.setGripper(i, NEXT_GRIPPER[this.waypoint(i).gripper]);
  }

  setGripper(i: number, gripper: Gripper): void {
    const wp = this.waypoint(i);
    if (!GRIPPERS.includes(gripper)) throw new EditError(`unknown gripper state ${String(gripper)}`);
    if (wp.gripper === gripper) return;
    this.commit(this.replaced(i, { ...wp, gripper }), this._selected);
  }

  /** Moves waypoint ``i``: the rotation normalised, the translation clamped to the workspace. */
  setPose(i: number, translation: Vec3, rotation: Quat): void {
    const wp = this.waypoint(i);
    const values = [...translation, ...rotation];
    if (translation.length !== 3 || rotation.length !== 4 || !values.every(Number.isFinite)) {
      throw new EditError(`waypoint ${i}: a pose is 3 + 4 finite numbers, got [${translation}] [${rotation}]`);
    }
    const n = norm(rotation);
    if (!(n > 1e-9)) throw new EditError(`waypoint ${i}: a zero quaternion is not a rotation`);
    const bound = this.limits.workspaceHalfExtentM;
    const next: Waypoint = {
      gripper: wp.gripper,
      translation: translation.map((v) => clamp(v, bound)) as Vec3,
      rotation: normalize(rotation),
    };
    if (sameWaypoints([next], [wp])) return;
    this.commit(this.replaced(i, next), this._selected);
  }

  /** Everything until the matching {@link endGesture} is one undo step (e.g. a gizmo drag). */
  beginGesture(): void {
    if (this.gesture) {
      this.gesture.depth += 1;
      return;
    }
    this.gesture = { depth: 1, before: this.snapshot() };
  }

  endGesture(): void {
    const g = this.gesture;
    if (!g) throw new EditError("endGesture without beginGesture");
    g.depth -= 1;
    if (g.depth > 0) return;
    this.gesture = null;
    if (!sameWaypoints(g.before.waypoints, this.current)) {
      this.push(this.undoStack, g.before);
      this.redoStack = [];
      this.counts.edit_count += 1;
    }
    this.changed();
  }

  /** Undo the last edit (ending an open gesture first). False if there is nothing to undo. */
  undo(): boolean {
    return this.travel(this.undoStack, this.redoStack);
  }

  /** Redo the last undone edit. False if there is nothing to redo. */
  redo(): boolean {
    return this.travel(this.redoStack, this.undoStack);
  }

  /** Back to the seeded trajectory, as one undoable edit. */
  reset(): void {
    this.commit(this.seed, null);
  }

  /** ``listener`` runs after every change, selection and playhead included. Returns an unsubscribe. */
  subscribe(listener: () => void): () => void {
    this.listeners.add(listener);
    return () => this.listeners.delete(listener);
  }

  /**
   * Effort counters: ``edit_count`` counts committed edits (each command, each gesture that
   * changed something, reset); ``waypoints_added`` / ``waypoints_removed`` count "+" and "−".
   * Undo and redo neither count nor take counts back.
   */
  stats(): EditStats {
    return { ...this.counts };
  }

  /** The body of ``POST /assignments/{id}/demonstration``. */
  demonstration(idempotencyKey: string, durationS: number): DemonstrationCreate {
    return {
      idempotency_key: idempotencyKey,
      waypoints: cloneWaypoints(this.current),
      stats: { duration_s: Math.max(0, durationS), ...this.stats() },
    };
  }

  toDraft(): Draft {
    const history = (stack: Snapshot[]) => stack.slice(-DRAFT_HISTORY).map((s) => cloneWaypoints(s.waypoints));
    return {
      version: 1,
      seed: cloneWaypoints(this.seed),
      waypoints: cloneWaypoints(this.current),
      stats: this.stats(),
      undo: history(this.gesture ? [...this.undoStack, this.gesture.before] : this.undoStack),
      redo: history(this.redoStack),
      selected: this._selected,
    };
  }

  /** A model from a draft (see {@link parseDraft} for untrusted input); throws {@link EditError}. */
  static fromDraft(d: Draft, limits: Limits): EditBarModel {
    if (!d || d.version !== 1) throw new EditError(`unknown draft version ${String(d?.version)}`);
    const model = new EditBarModel(d.seed, limits);
    const l = model.limits;
    model.current = freeze(checked(d.waypoints, "draft", l));
    const stack = (s: Waypoint[][] | undefined, what: string): Snapshot[] =>
      (s ?? []).slice(-UNDO_LIMIT).map((w, k) => ({ waypoints: freeze(checked(w, `${what} ${k}`, l)), selected: null }));
    model.undoStack = stack(d.undo, "draft undo step");
    model.redoStack = stack(d.redo, "draft redo step");
    const s = d.stats;
    for (const key of ["edit_count", "waypoints_added", "waypoints_removed"] as const) {
      const v = s?.[key];
      if (!(Number.isInteger(v) && v >= 0)) throw new EditError(`draft: stats.${key} must be a whole number >= 0`);
      model.counts[key] = v;
    }
    const sel = d.selected;
    model._selected = typeof sel === "number" && Number.isInteger(sel) && sel >= 0 && sel < model.current.length ? sel : null;
    return model;
  }

  // -- internals -------------------------------------------------------------------------
  private index(i: number): number {
    if (!Number.isInteger(i) || i < 0 || i >= this.current.length) {
      throw new EditError(`no waypoint ${i}: there are ${this.current.length}`);
    }
    return i;
  }

  private waypoint(i: number): Waypoint {
    return this.current[this.index(i)]!;
  }

  private replaced(i: number, wp: Waypoint): Waypoint[] {
    return this.current.map((w, k) => (k === i ? wp : w));
  }

  private snapshot(): Snapshot {
    return { waypoints: this.current, selected: this._selected };
  }

  private push(stack: Snapshot[], s: Snapshot): void {
    stack.push(s);
    if (stack.length > UNDO_LIMIT) stack.shift();
  }

  private gestureChanged(): boolean {
    return this.gesture !== null && !sameWaypoints(this.gesture.before.waypoints, this.current);
  }

  private finishGesture(): void {
    if (!this.gesture) return;
    this.gesture.depth = 1;
    this.endGesture();
  }

  private commit(next: readonly Waypoint[], selected: number | null): void {
    const frozen = Object.isFrozen(next) ? next : freeze(next);
    if (this.gesture) {
      this.current = frozen;
      this._selected = selected;
      this.changed();
      return;
    }
    if (sameWaypoints(frozen, this.current)) {
      if (selected !== this._selected) this.select(selected);
      return;
    }
    this.push(this.undoStack, this.snapshot());
    this.redoStack = [];
    this.current = frozen;
    this._selected = selected;
    this.counts.edit_count += 1;
    this.changed();
  }

  /** Undo or redo: the top of ``from`` becomes the document, the document goes onto ``to``. */
  private travel(from: Snapshot[], to: Snapshot[]): boolean {
    this.finishGesture();
    const s = from.pop();
    if (!s) return false;
    this.push(to, this.snapshot());
    this.current = s.waypoints;
    this._selected = s.selected !== null && s.selected < s.waypoints.length ? s.selected : null;
    this.changed();
    return true;
  }

  private changed(): void {
    this._revision += 1;
    for (const listener of [...this.listeners]) listener();
  }
}

/** A {@link Draft} from untrusted JSON (localStorage), or null if it is not one. */
export function parseDraft(value: unknown, limits: Limits): Draft | null {
  try {
    const model = EditBarModel.fromDraft(value as Draft, limits);
    const draft = value as Draft;
    return {
      ...model.toDraft(),
      ...(typeof draft.startedAt === "number" ? { startedAt: draft.startedAt } : {}),
      ...(typeof draft.savedAt === "number" ? { savedAt: draft.savedAt } : {}),
    };
  } catch {
    return null;
  }
}
