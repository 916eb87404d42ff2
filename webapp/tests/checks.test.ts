import { describe, expect, it } from "vitest";
import { closestApproach, distinctWaypoints, submitChecks, unchangedSeed, type CheckInput } from "../src/model/checks";
import type { Gripper, Waypoint } from "../src/model/trajectory";

const wp = (gripper: Gripper, x: number, y = 0, z = 0): Waypoint => ({ gripper, translation: [x, y, z], rotation: [0, 0, 0, 1] });
const PART = [
  [0, 0, 0],
  [0.01, 0, 0],
  [0, 0.01, 0],
];
const input = (waypoints: Waypoint[], seed: Waypoint[] = [wp("open", 9), wp("open", 8)]): CheckInput => ({
  waypoints,
  seed,
  partPoints: PART,
  nearPartM: 0.03,
  unchangedSeedM: 0.001,
  unchangedSeedDeg: 0.5,
  partName: "knob",
});

describe("unchangedSeed", () => {
  const seed = [wp("open", 0.1), wp("closed", 0.2)];
  it("absorbs moves below the tolerance and sees any move beyond it", () => {
    expect(unchangedSeed([wp("open", 0.100001), wp("closed", 0.2)], seed, 0.001, 0.5)).toBe(true);
    expect(unchangedSeed([wp("open", 0.1025), wp("closed", 0.2)], seed, 0.001, 0.5)).toBe(false);
    const turned = (deg: number): Waypoint => ({ ...wp("closed", 0.2), rotation: [0, 0, Math.sin((deg * Math.PI) / 360), Math.cos((deg * Math.PI) / 360)] });
    expect(unchangedSeed([wp("open", 0.1), turned(0.3)], seed, 0.001, 0.5)).toBe(true);
    expect(unchangedSeed([wp("open", 0.1), turned(1)], seed, 0.001, 0.5)).toBe(false);
    expect(unchangedSeed([wp("open", 0.1), wp("open", 0.2)], seed, 0.001, 0.5)).toBe(false);
    expect(unchangedSeed([wp("open", 0.1)], seed, 0.001, 0.5)).toBe(false);
  });
});

describe("closestApproach", () => {
  it("measures along the smooth trajectory, not only at the key waypoints", () => {
    // both keys 30 cm from the part, the straight move between them passes 1 cm above it
    expect(closestApproach([wp("open", -0.3, 0, 0.01), wp("open", 0.3, 0, 0.01)], PART)).toBeCloseTo(0.01, 3);
    expect(closestApproach([wp("open", 0, 0, 0.2), wp("closed", 0, 0, 0.2)], PART)).toBeCloseTo(0.2, 9);
    expect(closestApproach([wp("open", 0, 0, 0.2)], [])).toBe(Infinity);
  });
});

describe("submitChecks", () => {
  it("passes a trajectory that was edited and reaches the part", () => {
    expect(submitChecks(input([wp("open", 0, 0, 0.1), wp("closed", 0, 0, 0.02)]))).toEqual([]);
  });

  it("warns of an unchanged seed and of a gripper that never reaches the part, naming it", () => {
    const seed = [wp("open", 0, 0, 0.3), wp("closed", 0, 0, 0.3)];
    const checks = submitChecks(input(seed, seed));
    expect(checks.map((c) => [c.code, c.blocking])).toEqual([
      ["unchanged_seed", false],
      ["far_from_part", false],
    ]);
    expect(checks[1]!.message).toMatch(/within 3 cm of the knob/);
  });

  it("refuses fewer than two distinct waypoints", () => {
    const same = [wp("open", 0, 0, 0.01), wp("open", 0, 0, 0.01)];
    expect(distinctWaypoints(same)).toBe(1);
    const checks = submitChecks(input(same));
    expect(checks[0]).toMatchObject({ code: "too_few_waypoints", blocking: true });
    expect(checks[0]!.message).toMatch(/at least 2 different waypoints \(this one has 1\)/);
    // the same pose in another state is another waypoint
    expect(distinctWaypoints([wp("open", 0), wp("closed", 0)])).toBe(2);
  });
});
