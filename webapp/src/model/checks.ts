/**
 * The checks before submitting: what the worker is warned about (and may override) and what
 * is refused. The server makes the same checks again and stores them with the
 * demonstration (``CrowdDemonstration.checks``); the distance comes from the payload. Pure.
 */
import { smooth } from "./interpolation";
import type { SubmitWarning } from "./editbar";
import { MIN_WAYPOINTS } from "./editbar";
import { angleBetween } from "./rotations";
import { sameWaypoints, type Waypoint } from "./trajectory";

export interface SubmitCheck {
  code: SubmitWarning | "too_few_waypoints";
  /** refused: the worker must fix it (else a warning the worker may override) */
  blocking: boolean;
  message: string;
}

export interface CheckInput {
  waypoints: readonly Waypoint[];
  seed: readonly Waypoint[];
  /** (K, 3) the target part's points, part frame, metres */
  partPoints: readonly (readonly number[])[];
  /** the payload's ``checks.near_part_m`` */
  nearPartM: number;
  /** the payload's ``checks.unchanged_seed_m`` and ``unchanged_seed_deg``: closer is unchanged */
  unchangedSeedM: number;
  unchangedSeedDeg: number;
  /** how the worker calls the part ("knob") */
  partName: string;
}

/**
 * The smallest distance (metres) from the smooth trajectory's waypoints (the point between
 * the fingertips, at most 1 cm apart) to ``points``; Infinity without points. The server's
 * ``closest_approach`` is the same measure.
 */
export function closestApproach(waypoints: readonly Waypoint[], points: readonly (readonly number[])[]): number {
  let best = Infinity;
  for (const w of smooth(waypoints)) {
    const [x, y, z] = w.translation;
    for (const p of points) {
      const dx = (p[0] ?? 0) - x;
      const dy = (p[1] ?? 0) - y;
      const dz = (p[2] ?? 0) - z;
      const d = dx * dx + dy * dy + dz * dz;
      if (d < best) best = d;
    }
  }
  return Math.sqrt(best);
}

/**
 * Whether ``waypoints`` are the ``seed`` unchanged: the same gripper states, each waypoint
 * within ``metres`` and ``degrees`` of the seed's pose (the server's ``unchanged_seed``).
 */
export function unchangedSeed(waypoints: readonly Waypoint[], seed: readonly Waypoint[], metres: number, degrees: number): boolean {
  return (
    waypoints.length === seed.length &&
    waypoints.every((w, i) => {
      const s = seed[i]!;
      const moved = Math.hypot(w.translation[0] - s.translation[0], w.translation[1] - s.translation[1], w.translation[2] - s.translation[2]);
      return w.gripper === s.gripper && moved <= metres && angleBetween(w.rotation, s.rotation) <= (degrees * Math.PI) / 180;
    })
  );
}

/** Distinct waypoints (state and pose), as the server counts them. */
export function distinctWaypoints(w: readonly Waypoint[]): number {
  const seen: Waypoint[] = [];
  for (const wp of w) if (!seen.some((s) => sameWaypoints([s], [wp]))) seen.push(wp);
  return seen.length;
}

/** Every check that fails, refusals first. */
export function submitChecks(input: CheckInput): SubmitCheck[] {
  const out: SubmitCheck[] = [];
  const distinct = distinctWaypoints(input.waypoints);
  if (distinct < MIN_WAYPOINTS) {
    out.push({
      code: "too_few_waypoints",
      blocking: true,
      message: `A demonstration needs at least ${MIN_WAYPOINTS} different waypoints (this one has ${distinct}): add one with “+” and move it.`,
    });
  }
  if (unchangedSeed(input.waypoints, input.seed, input.unchangedSeedM, input.unchangedSeedDeg)) {
    out.push({
      code: "unchanged_seed",
      blocking: false,
      message: "You have not changed the suggested path. Does it really do what the instruction says?",
    });
  }
  const cm = Math.round(input.nearPartM * 100);
  if (closestApproach(input.waypoints, input.partPoints) > input.nearPartM) {
    out.push({
      code: "far_from_part",
      blocking: false,
      message: `The gripper never comes within ${cm} cm of the ${input.partName}: to operate it, the gripper has to reach it.`,
    });
  }
  return out;
}
