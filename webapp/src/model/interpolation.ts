/**
 * Smooth interpolation and length normalisation — an exact port of
 * robobarista_core/interpolation.py (same numbers within 1e-9, checked against vectors
 * that Python writes: tests/webapp/parity_vectors.py).
 *
 * Both work segment by segment, where a *segment* is a maximal run of waypoints in one
 * gripper state; consecutive segments share the pose at which the gripper changes.
 * Nothing is ever interpolated across a change of gripper state. Inputs are key waypoints
 * as the editor holds them: a change of state with a move gets the held pose inserted
 * first, as the server's ``Trajectory.from_waypoints`` does.
 *
 * Arithmetic follows numpy's order of operations (pairwise summation in ``sum``,
 * sequential ``cumsum``, ``linspace`` as ``j·step``) so that step counts and sample
 * allocations come out identical, not merely close.
 */
import { angleBetween, slerpMany } from "./rotations";
import {
  TrajectoryError,
  cloneWaypoint,
  expandGripperChanges,
  samePose,
  type Gripper,
  type Quat,
  type Vec3,
  type Waypoint,
} from "./trajectory";

export interface InterpolationConfig {
  maxStepM: number;
  maxStepDeg: number;
}

/** robobarista_core/config.py ``InterpolationConfig()``: 1 cm and 5° per step. */
export const DEFAULT_INTERPOLATION: Readonly<InterpolationConfig> = Object.freeze({
  maxStepM: 0.01,
  maxStepDeg: 5.0,
});

/** A configuration value out of its range (Python: ``ConfigError``). */
export class ConfigError extends Error {
  override name = "ConfigError";
}

/** Slack on step counts so that re-interpolating a smooth trajectory is the identity. */
const STEP_SLACK = 1e-9;
const RAD_TO_DEG = 180.0 / Math.PI;

export function checkConfig(config: InterpolationConfig = DEFAULT_INTERPOLATION): InterpolationConfig {
  for (const name of ["maxStepM", "maxStepDeg"] as const) {
    const value = config[name];
    if (!(Number.isFinite(value) && value > 0)) {
      throw new ConfigError(`${name} must be a positive finite number, got ${String(value)}`);
    }
  }
  return config;
}

/** numpy's pairwise summation (``np.sum`` of float64), so that sums agree to the last bit. */
export function pairwiseSum(a: readonly number[], start = 0, n = a.length - start): number {
  if (n < 8) {
    let res = 0;
    for (let i = start; i < start + n; i++) res += a[i]!;
    return res;
  }
  if (n <= 128) {
    const r = a.slice(start, start + 8);
    let i = 8;
    for (; i < n - (n % 8); i += 8) {
      for (let j = 0; j < 8; j++) r[j]! += a[start + i + j]!;
    }
    let res = r[0]! + r[1]! + (r[2]! + r[3]!) + (r[4]! + r[5]! + (r[6]! + r[7]!));
    for (; i < n; i++) res += a[start + i]!;
    return res;
  }
  let n2 = Math.floor(n / 2);
  n2 -= n2 % 8;
  return pairwiseSum(a, start, n2) + pairwiseSum(a, start + n2, n - n2);
}

function distance(a: Vec3, b: Vec3): number {
  const dx = b[0] - a[0];
  const dy = b[1] - a[1];
  const dz = b[2] - a[2];
  return Math.sqrt(dx * dx + dy * dy + dz * dz);
}

function lerp3(a: Vec3, b: Vec3, f: number): Vec3 {
  return [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2])];
}

/** Length of each move between consecutive waypoints, in steps: max(d / 1 cm, angle / 5°). */
export function stepLengths(w: readonly Waypoint[], config: InterpolationConfig = DEFAULT_INTERPOLATION): number[] {
  const out: number[] = [];
  for (let i = 0; i + 1 < w.length; i++) {
    const a = w[i]!;
    const b = w[i + 1]!;
    const d = distance(a.translation, b.translation) / config.maxStepM;
    const r = (angleBetween(a.rotation, b.rotation) * RAD_TO_DEG) / config.maxStepDeg;
    out.push(Math.max(d, r));
  }
  return out;
}

/**
 * For each pair of consecutive key waypoints ``i``, ``i + 1``: how many steps the smooth
 * trajectory takes from one to the other (1 for a change of state in place), as
 * {@link smooth} counts them. The edit bar's timeline places its points with these.
 */
export function smoothSteps(w: readonly Waypoint[], config: InterpolationConfig = DEFAULT_INTERPOLATION): number[] {
  checkConfig(config);
  const lengths = stepLengths(w, config);
  return lengths.map((length, i) =>
    samePose(w[i]!, w[i + 1]!) ? 1 : Math.max(1, Math.ceil(length - STEP_SLACK)),
  );
}

/** One sample of the smooth trajectory and where it comes from in the expanded input. */
interface DenseSample {
  waypoint: Waypoint;
  /** index into the expanded waypoints of the move's start */
  from: number;
  /** step k of `steps` of that move (k = 0: the waypoint itself) */
  k: number;
  steps: number;
}

function dense(expanded: readonly Waypoint[], config: InterpolationConfig): DenseSample[] {
  const n = expanded.length;
  if (n === 1) return [{ waypoint: cloneWaypoint(expanded[0]!), from: 0, k: 0, steps: 1 }];
  const lengths = stepLengths(expanded, config);
  const out: DenseSample[] = [];
  for (let i = 0; i < n - 1; i++) {
    const a = expanded[i]!;
    const b = expanded[i + 1]!;
    const steps = a.gripper !== b.gripper ? 1 : Math.max(1, Math.ceil(lengths[i]! - STEP_SLACK));
    out.push({ waypoint: cloneWaypoint(a), from: i, k: 0, steps });
    if (steps > 1) {
      const fractions = Array.from({ length: steps }, (_, k) => k / steps);
      const quats = slerpMany(a.rotation, b.rotation, fractions);
      for (let k = 1; k < steps; k++) {
        out.push({
          waypoint: { gripper: a.gripper, translation: lerp3(a.translation, b.translation, fractions[k]!), rotation: quats[k]! },
          from: i,
          k,
          steps,
        });
      }
    }
  }
  out.push({ waypoint: cloneWaypoint(expanded[n - 1]!), from: n - 1, k: 0, steps: 1 });
  return out;
}

/**
 * The smooth trajectory: at most ``maxStepM`` and ``maxStepDeg`` between waypoints.
 * Between two consecutive waypoints of the same state, ``ceil(max(d / 1 cm, angle / 5°))``
 * evenly spaced steps (start included; translation lerp, rotation slerp); the last
 * waypoint is appended; a change of gripper state is one step that holds the pose.
 * Throws {@link TrajectoryError} on bad waypoints and {@link ConfigError} on a bad config.
 */
export function smooth(w: readonly Waypoint[], config: InterpolationConfig = DEFAULT_INTERPOLATION): Waypoint[] {
  checkConfig(config);
  return dense(expandGripperChanges(w).waypoints, config).map((s) => s.waypoint);
}

/** ``[start, stop)`` index ranges of the maximal runs of one gripper state. */
export function segments(w: readonly Waypoint[]): [number, number][] {
  const out: [number, number][] = [];
  let start = 0;
  for (let i = 1; i <= w.length; i++) {
    if (i === w.length || w[i]!.gripper !== w[start]!.gripper) {
      out.push([start, i]);
      start = i;
    }
  }
  return out;
}

/** The fewest samples that keep a run's ends: 1 when its poses are all written alike, else 2. */
function runMinimum(w: readonly Waypoint[], a: number, b: number): number {
  const first = w[a]!;
  for (let i = a; i < b; i++) {
    const x = w[i]!;
    if (x.translation.some((v, k) => v !== first.translation[k]) || x.rotation.some((v, k) => v !== first.rotation[k])) return 2;
  }
  return 1;
}

function minimumOfExpanded(w: readonly Waypoint[]): number {
  return segments(w).reduce((total, [a, b]) => total + runMinimum(w, a, b), 0);
}

/** The fewest waypoints {@link normalizeLength} can keep every gripper change in. */
export function minimumNormalizedLength(w: readonly Waypoint[]): number {
  return minimumOfExpanded(expandGripperChanges(w).waypoints);
}

/** Split ``total`` samples over segments: each its minimum, the rest by length (largest remainder, ties to the earlier). */
function allocate(lengths: number[], minimum: number[], total: number): number[] {
  const counts = [...minimum];
  const spare = total - counts.reduce((s, c) => s + c, 0);
  let weights = [...lengths];
  if (pairwiseSum(weights) <= 0) weights = weights.map(() => 1);
  const weightSum = pairwiseSum(weights);
  const share = weights.map((x) => (spare * x) / weightSum);
  const whole = share.map((s) => Math.floor(s + 1e-12));
  whole.forEach((extra, k) => (counts[k]! += extra));
  const remainder = share.map((s, k) => s - whole[k]!);
  const left = total - counts.reduce((s, c) => s + c, 0);
  const order = counts.map((_, k) => k).sort((i, j) => remainder[j]! - remainder[i]! || i - j);
  for (const k of order.slice(0, left)) counts[k]! += 1;
  return counts;
}

/** ``count`` poses evenly spaced by step length along one segment, ends included. */
function resampleSegment(seg: readonly Waypoint[], count: number, config: InterpolationConfig): Waypoint[] {
  const first = seg[0]!;
  if (count === 1 || seg.length === 1) return Array.from({ length: count }, () => cloneWaypoint(first));
  const cumulative = [0];
  for (const s of stepLengths(seg, config)) cumulative.push(cumulative[cumulative.length - 1]! + s);
  const end = cumulative[cumulative.length - 1]!;
  const step = end / (count - 1);
  const out: Waypoint[] = [];
  for (let j = 0; j < count; j++) {
    if (j === 0 || j === count - 1) {
      // the ends as written (a run's first poses may not move)
      out.push(cloneWaypoint(j === 0 ? first : seg[seg.length - 1]!));
      continue;
    }
    const s = step === 0 ? (j / (count - 1)) * end : j * step;
    let k = cumulative.filter((c) => c <= s).length - 1; // searchsorted(side="right") − 1
    k = Math.min(Math.max(k, 0), seg.length - 2);
    const a = seg[k]!;
    const b = seg[k + 1]!;
    const span = cumulative[k + 1]! - cumulative[k]!;
    const f = span <= 0 ? 0 : (s - cumulative[k]!) / span;
    out.push({
      gripper: first.gripper,
      translation: lerp3(a.translation, b.translation, f),
      rotation: f === 0 ? [...a.rotation] : slerpMany(a.rotation, b.rotation, [f])[0]!,
    });
  }
  return out;
}

/**
 * Resample to exactly ``n`` waypoints, keeping every gripper change: each segment keeps its
 * first and last pose (one pose if it does not move); the other samples are spread over
 * segments in proportion to their length and evenly along each segment.
 * Throws {@link TrajectoryError} when ``n`` is below {@link minimumNormalizedLength}.
 */
export function normalizeLength(
  w: readonly Waypoint[],
  n: number,
  config: InterpolationConfig = DEFAULT_INTERPOLATION,
): Waypoint[] {
  checkConfig(config);
  const expanded = expandGripperChanges(w).waypoints;
  if (!Number.isInteger(n)) throw new TrajectoryError(`cannot normalise to ${n} waypoints: a length is a whole number`);
  const needed = minimumOfExpanded(expanded);
  if (n < needed) {
    throw new TrajectoryError(
      `cannot normalise to ${n} waypoints: this trajectory needs at least ${needed} to keep its gripper changes`,
    );
  }
  const spans = segments(expanded);
  const lengths = spans.map(([a, b]) => (b - a > 1 ? pairwiseSum(stepLengths(expanded.slice(a, b), config)) : 0));
  const minimum = spans.map(([a, b]) => runMinimum(expanded, a, b));
  const counts = allocate(lengths, minimum, n);
  return spans.flatMap(([a, b], s) => resampleSegment(expanded.slice(a, b), counts[s]!, config));
}

/**
 * The pose between key ``segment`` and ``segment + 1`` at fraction ``u`` (lerp and slerp,
 * as {@link smooth} places its samples), in the state of the move: that of key
 * ``segment + 1`` (a change of state happens at key ``segment``'s pose, then the move).
 */
export function interpolateKeys(w: readonly Waypoint[], segment: number, u: number): Waypoint {
  const a = w[segment];
  const b = w[segment + 1];
  if (!a || !b || !Number.isInteger(segment)) {
    throw new TrajectoryError(`no segment ${segment}: there are ${Math.max(0, w.length - 1)} between ${w.length} waypoints`);
  }
  if (!(u >= 0 && u <= 1)) throw new TrajectoryError(`fraction ${u} is outside 0..1`);
  const gripper: Gripper = b.gripper;
  const rotation: Quat = u === 0 ? [...a.rotation] : slerpMany(a.rotation, b.rotation, [u])[0]!;
  return { gripper, translation: lerp3(a.translation, b.translation, u), rotation };
}

/**
 * The pose at ``time`` (0..1, clamped) along the smooth trajectory, continuous in time:
 * lerp and slerp between consecutive smooth samples; at a change of state the pose is
 * held and the gripper switches halfway through that step.
 */
export function poseAt(w: readonly Waypoint[], time: number, config: InterpolationConfig = DEFAULT_INTERPOLATION): Waypoint {
  const samples = smooth(w, config);
  const t = Number.isFinite(time) ? Math.min(1, Math.max(0, time)) : 0;
  const s = t * (samples.length - 1);
  const j = Math.min(Math.floor(s), samples.length - 1);
  const a = samples[j]!;
  const b = samples[j + 1];
  const f = s - j;
  if (!b || f === 0) return cloneWaypoint(a);
  if (a.gripper !== b.gripper) return cloneWaypoint(f < 0.5 ? a : b);
  return {
    gripper: a.gripper,
    translation: lerp3(a.translation, b.translation, f),
    rotation: slerpMany(a.rotation, b.rotation, [f])[0]!,
  };
}
