/**
 * The edit bar's timeline: key waypoints evenly spaced by index, the interpolated points of
 * the smooth trajectory between them. Pure — no DOM.
 *
 * Spacing by index keeps the timeline still under the worker: moving a waypoint or changing
 * its gripper state moves no marker (only adding or removing one re-spaces them, by one
 * slot), and two markers are never closer than {@link minimumGap}. Key ``i`` of ``n`` sits
 * at ``i / (n − 1)``; an interpolated point at fraction ``u`` between keys ``i`` and
 * ``i + 1`` at ``(i + u) / (n − 1)``. Playback goes through each segment in equal time.
 */
import { DEFAULT_INTERPOLATION, interpolateKeys, smoothSteps, type InterpolationConfig } from "./interpolation";
import { cloneWaypoint, samePose, type Waypoint } from "./trajectory";

export interface TimelineSample {
  /** 0..1 along the timeline: key ``i`` at ``i / (n − 1)`` */
  time: number;
  waypoint: Waypoint;
  /** index of the key waypoint, if this sample is one */
  key: number | null;
  /** index of the key waypoint before it (the key itself for a key sample) */
  segment: number;
  /** fraction 0..1 between key `segment` and `segment + 1` (0 for a key sample) */
  u: number;
}

/** Where key waypoint ``i`` of ``n`` sits on the timeline (0..1). */
export function keyTime(i: number, n: number): number {
  return n > 1 ? i / (n - 1) : 0;
}

/** The smallest distance between two markers of a timeline of at most ``maxWaypoints`` keys. */
export function minimumGap(maxWaypoints: number): number {
  return maxWaypoints > 1 ? 1 / (maxWaypoints - 1) : 1;
}

/** The segment and fraction of timeline ``time`` (clamped to 0..1) for ``n`` keys. */
export function locate(time: number, n: number): { segment: number; u: number } {
  if (n <= 1) return { segment: 0, u: 0 };
  const t = Number.isFinite(time) ? Math.min(1, Math.max(0, time)) : 0;
  const s = t * (n - 1);
  const segment = Math.min(Math.floor(s), n - 2);
  return { segment, u: s - segment };
}

/**
 * Every key waypoint and the smooth trajectory's interpolated points between them (each at
 * the fraction of its step: ``insertAt(segment, u)`` reproduces its pose). A change of
 * gripper state adds no point of its own.
 */
export function timeline(w: readonly Waypoint[], config: InterpolationConfig = DEFAULT_INTERPOLATION): TimelineSample[] {
  const n = w.length;
  const steps = smoothSteps(w, config);
  const out: TimelineSample[] = [];
  w.forEach((wp, i) => {
    out.push({ time: keyTime(i, n), waypoint: cloneWaypoint(wp), key: i, segment: i, u: 0 });
    const count = steps[i] ?? 0;
    for (let k = 1; k < count; k++) {
      const u = k / count;
      out.push({ time: (i + u) / (n - 1), waypoint: interpolateKeys(w, i, u), key: null, segment: i, u });
    }
  });
  return out;
}

/**
 * The pose at timeline ``time``: key waypoints at their times, lerp and slerp between
 * them. Between two keys of different states the move is made in the later state (the
 * change happens at the earlier pose); two keys at one pose switch state halfway.
 */
export function poseAtTime(w: readonly Waypoint[], time: number): Waypoint {
  const { segment, u } = locate(time, w.length);
  const a = w[segment]!;
  const b = w[segment + 1];
  if (!b || u === 0) return cloneWaypoint(a);
  if (samePose(a, b)) return { ...cloneWaypoint(u < 0.5 ? a : b) };
  return interpolateKeys(w, segment, u);
}
