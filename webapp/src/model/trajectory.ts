/**
 * Waypoints of a two-fingered gripper in the part frame: metres and unit quaternions
 * (x, y, z, w) — the browser's mirror of robobarista_core/trajectory.py.
 *
 * A change of gripper state happens *at a pose*. Key waypoints as the editor holds them
 * may change state and move at once (waypoint i open at A, waypoint i+1 closed at B):
 * like ``Trajectory.from_waypoints`` on the server, the gripper then changes at A and
 * the move to B happens in the new state ({@link expandGripperChanges}).
 */

export type Gripper = "open" | "closed" | "holding";
export type Vec3 = [number, number, number];
export type Quat = [number, number, number, number]; // x, y, z, w — part frame, metres
export interface Waypoint {
  gripper: Gripper;
  translation: Vec3;
  rotation: Quat;
}

export const GRIPPERS: readonly Gripper[] = ["open", "closed", "holding"];

/** Quaternions whose norm is within this of 1 are normalised; others are rejected. */
export const QUATERNION_NORM_TOLERANCE = 1e-2;
/** Within this of 1 a quaternion is kept as written (Python keeps it too). */
export const QUATERNION_KEEP_TOLERANCE = 1e-5;

/** A waypoint or trajectory breaks an invariant (Python: ``TrajectoryError``). */
export class TrajectoryError extends Error {
  override name = "TrajectoryError";
}

export function cloneWaypoint(w: Waypoint): Waypoint {
  return {
    gripper: w.gripper,
    translation: [w.translation[0], w.translation[1], w.translation[2]],
    rotation: [w.rotation[0], w.rotation[1], w.rotation[2], w.rotation[3]],
  };
}

export function cloneWaypoints(w: readonly Waypoint[]): Waypoint[] {
  return w.map(cloneWaypoint);
}

/** Same translation and quaternion, exactly (q and −q differ, as in Python). */
export function samePose(a: Waypoint, b: Waypoint): boolean {
  return (
    a.translation.every((v, k) => v === b.translation[k]) &&
    a.rotation.every((v, k) => v === b.rotation[k])
  );
}

export function sameWaypoints(a: readonly Waypoint[], b: readonly Waypoint[]): boolean {
  return a.length === b.length && a.every((w, i) => w.gripper === b[i]!.gripper && samePose(w, b[i]!));
}

function quaternionNorm(q: readonly number[]): number {
  let s = 0;
  for (const x of q) s += x * x;
  return Math.sqrt(s);
}

/**
 * One waypoint checked like ``Waypoint.make``: a known gripper state, 3 + 4 finite
 * numbers, a quaternion of norm 1 ± 0.01 (normalised unless within 1e-5 of 1).
 * Throws {@link TrajectoryError} naming the waypoint.
 */
export function checkWaypoint(w: Waypoint, index?: number): Waypoint {
  const where = index === undefined ? "waypoint" : `waypoint ${index}`;
  if (typeof w !== "object" || w === null) throw new TrajectoryError(`${where} is not a waypoint: ${String(w)}`);
  if (!GRIPPERS.includes(w.gripper)) {
    throw new TrajectoryError(
      `${where}: unknown gripper state '${String(w.gripper)}'; expected one of ${GRIPPERS.join(", ")}`,
    );
  }
  const t = Array.from(w.translation ?? []);
  const q = Array.from(w.rotation ?? []);
  if (t.length !== 3 || q.length !== 4) {
    throw new TrajectoryError(
      `${where} needs 3 translation and 4 rotation values, got ${t.length} and ${q.length}`,
    );
  }
  if (![...t, ...q].every((v) => typeof v === "number" && Number.isFinite(v))) {
    throw new TrajectoryError(`${where} has a non-finite value: [${t.join(", ")}] [${q.join(", ")}]`);
  }
  const n = quaternionNorm(q);
  if (Math.abs(n - 1) > QUATERNION_NORM_TOLERANCE) {
    throw new TrajectoryError(
      `${where}: quaternion [${q.join(", ")}] has norm ${n.toFixed(4)}; a rotation needs a unit ` +
        `quaternion (x, y, z, w) (tolerance ±${QUATERNION_NORM_TOLERANCE})`,
    );
  }
  const rotation = (Math.abs(n - 1) <= QUATERNION_KEEP_TOLERANCE ? q : q.map((v) => v / n)) as Quat;
  return { gripper: w.gripper, translation: t as Vec3, rotation };
}

/** Every waypoint checked ({@link checkWaypoint}); at least one. */
export function checkWaypoints(w: readonly Waypoint[]): Waypoint[] {
  if (!Array.isArray(w)) throw new TrajectoryError("a trajectory is a list of waypoints");
  if (w.length === 0) throw new TrajectoryError("a trajectory needs at least one waypoint");
  return w.map((wp, i) => checkWaypoint(wp, i));
}

export interface Expanded {
  /** The waypoints with the held pose inserted before each change of state with a move. */
  waypoints: Waypoint[];
  /** For each expanded waypoint, the index of its key waypoint, or null for an inserted hold. */
  keyOf: (number | null)[];
}

/**
 * ``Trajectory.from_waypoints``: checked waypoints, and wherever the gripper changes while
 * the pose moves, the previous pose repeated in the new state.
 */
export function expandGripperChanges(w: readonly Waypoint[]): Expanded {
  const checked = checkWaypoints(w);
  const waypoints: Waypoint[] = [];
  const keyOf: (number | null)[] = [];
  checked.forEach((wp, i) => {
    const last = waypoints[waypoints.length - 1];
    if (last && last.gripper !== wp.gripper && !samePose(last, wp)) {
      waypoints.push({ ...cloneWaypoint(last), gripper: wp.gripper });
      keyOf.push(null);
    }
    waypoints.push(wp);
    keyOf.push(i);
  });
  return { waypoints, keyOf };
}
