/**
 * The edit-bar model: the trajectory being edited, as an undoable document.
 *
 * Snapshots are immutable (deeply frozen): ``waypoints`` may be kept and compared by
 * identity; a new array comes with every change. Pure — no DOM, no three.js.
 */
import type { components } from "../api/schema";
import { DEFAULT_INTERPOLATION, interpolateKeys } from "./interpolation";
import { normalize, norm } from "./rotations";
import { keyTime, poseAtTime, timeline, type TimelineSample } from "./timeline";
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
export type SubmitWarning = NonNullable<DemonstrationCreate["overridden_warnings"]>[number];
type LimitsPublic = components["schemas"]["LimitsPublic"];

export interface Limits {
  maxWaypoints: number;
  workspaceHalfExtentM: number;
}

/**
 * Effort counters sent with a demonstration (``DemonstrationStats`` without the duration):
 * the edits that made the current trajectory from the seed. An undone edit no longer
 * counts, a redone one counts again; back to the seed ("reset") counts nothing.
 */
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
  /** the counters of each undo / redo step (same order); optional */
  undoStats?: EditStats[];
  redoStats?: EditStats[];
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
  counts: Readonly<EditStats>;
}

export type Axis = "x" | "y" | "z";

/** What {@link EditBarModel.setPose} did: the axes on which the workspace stopped it. */
export interface PoseResult {
  clamped: Axis[];
}

const ZERO: Readonly<EditStats> = Object.freeze({ edit_count: 0, waypoints_added: 0, waypoints_removed: 0 });
/** How far above a lone waypoint "+" puts the second one (metres, part frame: z up). */
export const EXTEND_M = 0.05;
const AXES: readonly Axis[] = ["x", "y", "z"];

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

/** G (or a click on the gripper) cycles through every state: open → closed → holding → open. */
export const NEXT_GRIPPER: Readonly<Record<Gripper, Gripper>> = Object.freeze({ open: "closed", closed: "holding", holding: "open" });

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
  private counts: Readonly<EditStats> = ZERO;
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
  /** The seeded trajectory the assignment started from. */
  get seeded(): readonly Waypoint[] {
    return this.seed;
  }
  /** Whether the trajectory is the seed, exactly (what the edits left). */
  get unchanged(): boolean {
    return sameWaypoints(this.current, this.seed);
  }
  /** Bumped by every change (edit, selection, playhead): a cheap key for memoising views. */
  get revision(): number {
    return this._revision;
  }
  /**
   * The selected waypoint. While one is selected the playhead is on it: selecting moves the
   * playhead there, moving the playhead elsewhere deselects, and no edit moves either (an
   * edit never changes which waypoint is selected, but "+" selects the new waypoint and "−"
   * its neighbour).
   */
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
  /** "+" can add a waypoint (below the limit). */
  get canAdd(): boolean {
    return this.current.length < this.limits.maxWaypoints;
  }
  /** "−" can remove waypoint ``i`` (a demonstration keeps {@link MIN_WAYPOINTS}). */
  canRemove(i: number | null = this._selected): boolean {
    return i !== null && i >= 0 && i < this.current.length && this.current.length > MIN_WAYPOINTS;
  }

  /** Timeline time of key waypoint ``i`` ({@link keyTime}). */
  keyTime(i: number): number {
    return keyTime(this.index(i), this.current.length);
  }

  /** Select waypoint ``i`` (the playhead goes to it), or nothing. */
  select(i: number | null): void {
    if (i !== null) this.index(i);
    const playhead = i === null ? this._playhead : keyTime(i, this.current.length);
    if (i === this._selected && playhead === this._playhead) return;
    this._selected = i;
    this._playhead = playhead;
    this.changed();
  }

  /** Playback / scrub position, 0..1 (clamped); not an undo step. Off the selected
   * waypoint's time, the selection is cleared. */
  setPlayhead(time: number): void {
    if (!Number.isFinite(time)) throw new EditError(`playhead must be a number in 0..1, got ${time}`);
    const t = Math.min(1, Math.max(0, time));
    const keep = this._selected !== null && Math.abs(keyTime(this._selected, this.current.length) - t) < 1e-9;
    if (t === this._playhead && (keep || this._selected === null)) return;
    this._playhead = t;
    if (!keep) this._selected = null;
    this.changed();
  }

  /** The edit bar's samples ({@link timeline}), memoised per revision. */
  timeline(): TimelineSample[] {
    if (this.cache?.revision !== this._revision) {
      this.cache = { revision: this._revision, samples: timeline(this.current, DEFAULT_INTERPOLATION) };
    }
    return this.cache.samples;
  }

  /** The pose at timeline ``time`` ({@link poseAtTime}). */
  poseAt(time: number = this._playhead): Waypoint {
    return poseAtTime(this.current, time);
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
    this.checkRoom();
    const wp = interpolateKeys(this.current, segment, u);
    wp.translation = wp.translation.map((v) => clamp(v, this.limits.workspaceHalfExtentM)) as Vec3;
    const next = [...this.current];
    next.splice(segment + 1, 0, wp);
    this.commit(next, segment + 1, { waypoints_added: 1 });
    return segment + 1;
  }

  /**
   * "+" with a single waypoint: a second one {@link EXTEND_M} above it (below, at the top of
   * the workspace), same state and turn, so that the trajectory moves. Returns its index.
   */
  extend(): number {
    this.checkRoom();
    const last = this.current[this.current.length - 1]!;
    const bound = this.limits.workspaceHalfExtentM;
    const z = last.translation[2] + EXTEND_M <= bound ? last.translation[2] + EXTEND_M : last.translation[2] - EXTEND_M;
    const wp: Waypoint = { ...last, translation: [last.translation[0], last.translation[1], clamp(z, bound)] };
    this.commit([...this.current, wp], this.current.length, { waypoints_added: 1 });
    return this.current.length - 1;
  }

  /** "−": removes waypoint ``i``; keeps at least two (a demonstration moves). */
  remove(i: number): void {
    this.index(i);
    if (!this.canRemove(i)) {
      throw new EditError(`a trajectory needs at least ${MIN_WAYPOINTS} waypoints: add one before removing this one`);
    }
    const next = this.current.filter((_, k) => k !== i);
    const s = this._selected;
    const selected = s === null ? null : s === i ? Math.max(0, i - 1) : s > i ? s - 1 : s;
    this.commit(next, selected, { waypoints_removed: 1 });
  }

  /** The next state in {@link NEXT_GRIPPER}'s cycle: every state is reachable. */
  cycleGripper(i: number): Gripper {
    const next = NEXT_GRIPPER[this.waypoint(i).gripper];
    this.setGripper(i, next);
    return next;
  }

  setGripper(i: number, gripper: Gripper): void {
    const wp = this.waypoint(i);
    if (!GRIPPERS.includes(gripper)) throw new EditError(`unknown gripper state ${String(gripper)}`);
    if (wp.gripper === gripper) return;
    this.commit(this.replaced(i, { ...wp, gripper }), this._selected);
  }

  /**
   * Moves waypoint ``i``: the rotation normalised, the translation clamped to the workspace.
   * Returns the axes on which the workspace stopped it (for the worker to be told why).
   */
  setPose(i: number, translation: Vec3, rotation: Quat): PoseResult {
    const wp = this.waypoint(i);
    const values = [...translation, ...rotation];
    if (translation.length !== 3 || rotation.length !== 4 || !values.every(Number.isFinite)) {
      throw new EditError(`waypoint ${i + 1}: a pose is 3 + 4 finite numbers, got [${translation}] [${rotation}]`);
    }
    const n = norm(rotation);
    if (!(n > 1e-9)) throw new EditError(`waypoint ${i + 1}: a zero quaternion is not a rotation`);
    const bound = this.limits.workspaceHalfExtentM;
    const clamped = AXES.filter((_, k) => Math.abs(translation[k]!) > bound);
    const next: Waypoint = {
      gripper: wp.gripper,
      translation: translation.map((v) => clamp(v, bound)) as Vec3,
      rotation: normalize(rotation),
    };
    if (!sameWaypoints([next], [wp])) this.commit(this.replaced(i, next), this._selected);
    return { clamped };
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
      this.counts = { ...this.counts, edit_count: this.counts.edit_count + 1 };
    } else {
      this.counts = g.before.counts;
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

  /** Back to the seeded trajectory, as one undoable edit (the counters back to zero). */
  reset(): void {
    if (this.gesture) this.finishGesture();
    if (sameWaypoints(this.seed, this.current)) return;
    this.push(this.undoStack, this.snapshot());
    this.redoStack = [];
    this.current = this.seed;
    this.counts = ZERO;
    this._selected = null;
    this.changed();
  }

  /** ``listener`` runs after every change, selection and playhead included. Returns an unsubscribe. */
  subscribe(listener: () => void): () => void {
    this.listeners.add(listener);
    return () => this.listeners.delete(listener);
  }

  /**
   * Effort counters of the current trajectory: ``edit_count`` counts the edits (each command,
   * each gesture that changed something) that made it from the seed, ``waypoints_added`` /
   * ``waypoints_removed`` the "+" and "−" among them. Undo takes an edit back, redo counts it
   * again; selecting, scrubbing and playing are no edits.
   */
  stats(): EditStats {
    return { ...this.counts };
  }

  /** The body of ``POST /assignments/{id}/demonstration``. */
  demonstration(idempotencyKey: string, durationS: number, overriddenWarnings: readonly SubmitWarning[] = []): DemonstrationCreate {
    return {
      idempotency_key: idempotencyKey,
      waypoints: cloneWaypoints(this.current),
      stats: { duration_s: Math.max(0, durationS), ...this.stats() },
      ...(overriddenWarnings.length > 0 ? { overridden_warnings: [...overriddenWarnings] } : {}),
    };
  }

  toDraft(): Draft {
    const undo = this.gesture ? [...this.undoStack, this.gesture.before] : this.undoStack;
    const last = (stack: Snapshot[]) => stack.slice(-DRAFT_HISTORY);
    return {
      version: 1,
      seed: cloneWaypoints(this.seed),
      waypoints: cloneWaypoints(this.current),
      stats: this.stats(),
      undo: last(undo).map((s) => cloneWaypoints(s.waypoints)),
      redo: last(this.redoStack).map((s) => cloneWaypoints(s.waypoints)),
      undoStats: last(undo).map((s) => ({ ...s.counts })),
      redoStats: last(this.redoStack).map((s) => ({ ...s.counts })),
      selected: this._selected,
    };
  }

  /** A model from a draft (see {@link parseDraft} for untrusted input); throws {@link EditError}. */
  static fromDraft(d: Draft, limits: Limits): EditBarModel {
    if (!d || d.version !== 1) throw new EditError(`unknown draft version ${String(d?.version)}`);
    const model = new EditBarModel(d.seed, limits);
    const l = model.limits;
    model.current = freeze(checked(d.waypoints, "draft", l));
    model.counts = checkedStats(d.stats, "draft: stats");
    const stack = (s: Waypoint[][] | undefined, counts: EditStats[] | undefined, what: string): Snapshot[] => {
      const steps = (s ?? []).slice(-UNDO_LIMIT);
      // Drafts written before the counters were kept per step: the current ones for each.
      const stats = counts && counts.length === (s ?? []).length ? counts.slice(-UNDO_LIMIT) : null;
      return steps.map((w, k) => ({
        waypoints: freeze(checked(w, `${what} ${k}`, l)),
        selected: null,
        counts: stats ? checkedStats(stats[k], `${what} ${k}: stats`) : model.counts,
      }));
    };
    model.undoStack = stack(d.undo, d.undoStats, "draft undo step");
    model.redoStack = stack(d.redo, d.redoStats, "draft redo step");
    const sel = d.selected;
    if (typeof sel === "number" && Number.isInteger(sel) && sel >= 0 && sel < model.current.length) model.select(sel);
    return model;
  }

  // -- internals -------------------------------------------------------------------------
  private index(i: number): number {
    if (!Number.isInteger(i) || i < 0 || i >= this.current.length) {
      throw new EditError(`no waypoint ${i + 1}: there are ${this.current.length}`);
    }
    return i;
  }

  private waypoint(i: number): Waypoint {
    return this.current[this.index(i)]!;
  }

  private checkRoom(): void {
    if (!this.canAdd) throw new EditError(`a trajectory has at most ${this.limits.maxWaypoints} waypoints; remove one first`);
  }

  private replaced(i: number, wp: Waypoint): Waypoint[] {
    return this.current.map((w, k) => (k === i ? wp : w));
  }

  private snapshot(): Snapshot {
    return { waypoints: this.current, selected: this._selected, counts: this.counts };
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

  /** Make ``next`` the document with ``selected``, the playhead on it; ``added`` counts "+"/"−". */
  private commit(next: readonly Waypoint[], selected: number | null, added: Partial<EditStats> = {}): void {
    const frozen = Object.isFrozen(next) ? next : freeze(next);
    const counts = {
      edit_count: this.counts.edit_count,
      waypoints_added: this.counts.waypoints_added + (added.waypoints_added ?? 0),
      waypoints_removed: this.counts.waypoints_removed + (added.waypoints_removed ?? 0),
    };
    if (!this.gesture) {
      if (sameWaypoints(frozen, this.current)) {
        if (selected !== this._selected) this.select(selected);
        return;
      }
      this.push(this.undoStack, this.snapshot());
      this.redoStack = [];
      counts.edit_count += 1;
    }
    this.current = frozen;
    this.counts = counts;
    this._selected = selected;
    this.follow();
    this.changed();
  }

  /** Undo or redo: the top of ``from`` becomes the document, the document goes onto ``to``. */
  private travel(from: Snapshot[], to: Snapshot[]): boolean {
    this.finishGesture();
    const s = from.pop();
    if (!s) return false;
    this.push(to, this.snapshot());
    this.current = s.waypoints;
    this.counts = s.counts;
    this._selected = s.selected !== null && s.selected < s.waypoints.length ? s.selected : null;
    this.follow();
    this.changed();
    return true;
  }

  /** The playhead on the selected waypoint (its time changes when one is added or removed). */
  private follow(): void {
    if (this._selected !== null) this._playhead = keyTime(this._selected, this.current.length);
  }

  private changed(): void {
    this._revision += 1;
    for (const listener of [...this.listeners]) listener();
  }
}

function checkedStats(s: EditStats | undefined, what: string): Readonly<EditStats> {
  const out = { ...ZERO };
  for (const key of ["edit_count", "waypoints_added", "waypoints_removed"] as const) {
    const v = s?.[key];
    if (!(typeof v === "number" && Number.isInteger(v) && v >= 0)) throw new EditError(`${what}.${key} must be a whole number >= 0`);
    out[key] = v;
  }
  return Object.freeze(out);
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
