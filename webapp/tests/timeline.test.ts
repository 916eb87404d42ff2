import { describe, expect, it } from "vitest";
import { smooth } from "../src/model/interpolation";
import { angleBetween } from "../src/model/rotations";
import { keyTime, locate, minimumGap, poseAtTime, timeline } from "../src/model/timeline";
import { expandGripperChanges, type Gripper, type Waypoint } from "../src/model/trajectory";

const wp = (gripper: Gripper, x: number, y = 0, z = 0): Waypoint => ({ gripper, translation: [x, y, z], rotation: [0, 0, 0, 1] });

describe("timeline", () => {
  it("spaces key waypoints by index, whatever the distances between them", () => {
    const w = [wp("open", 0), wp("open", 0.5), wp("closed", 0.5), wp("closed", 0.51)];
    const keys = timeline(w).filter((s) => s.key !== null);
    expect(keys.map((s) => [s.key, s.time])).toEqual([
      [0, 0],
      [1, 1 / 3],
      [2, 2 / 3],
      [3, 1],
    ]);
    // 50 cm in one segment: 49 points between keys 0 and 1, none between 1 and 2 (a change in place)
    const between = timeline(w).filter((s) => s.key === null);
    expect(between.filter((s) => s.segment === 0)).toHaveLength(49);
    expect(between.filter((s) => s.segment === 1)).toHaveLength(0);
    for (const s of between) expect(s.time).toBeCloseTo((s.segment + s.u) / 3, 12);
  });

  it("gives the smooth trajectory's points, in order, at increasing times", () => {
    const w = [wp("open", 0), wp("open", 0.03), wp("closed", 0.05, 0.02), wp("holding", 0.05, 0.02), wp("open", 0, 0, 0.04)];
    const samples = timeline(w);
    for (let j = 1; j < samples.length; j++) expect(samples[j]!.time).toBeGreaterThan(samples[j - 1]!.time);
    // the smooth trajectory's samples, in order, but the held poses it inserts at a
    // change of state with a move
    const held = expandGripperChanges(w).keyOf.filter((k) => k === null).length;
    expect(held).toBeGreaterThan(0);
    const smoothed = smooth(w);
    expect(smoothed.length - samples.length).toBe(held);
    const near = (a: Waypoint, b: Waypoint): boolean =>
      a.gripper === b.gripper &&
      Math.hypot(...a.translation.map((v, i) => v - b.translation[i]!)) < 1e-12 &&
      angleBetween(a.rotation, b.rotation) < 1e-7;
    let k = 0;
    for (const s of samples) {
      while (k < smoothed.length && !near(smoothed[k]!, s.waypoint)) k += 1;
      expect(k, `the sample at ${s.time} is on the smooth trajectory, in order`).toBeLessThan(smoothed.length);
      k += 1;
    }
  });

  it("has one key at time 0 for one waypoint", () => {
    expect(timeline([wp("open", 0.1)])).toEqual([{ time: 0, waypoint: wp("open", 0.1), key: 0, segment: 0, u: 0 }]);
  });
});

describe("keyTime, minimumGap, locate", () => {
  it("places key i of n at i / (n - 1), never closer than the gap of the most keys", () => {
    expect(keyTime(0, 1)).toBe(0);
    expect(keyTime(2, 5)).toBe(0.5);
    expect(minimumGap(200)).toBeCloseTo(1 / 199, 15);
    for (let n = 2; n <= 200; n++) expect(keyTime(1, n) - keyTime(0, n)).toBeGreaterThanOrEqual(minimumGap(200));
  });

  it("finds the segment and fraction of a time, clamped", () => {
    expect(locate(0.5, 3)).toEqual({ segment: 1, u: 0 });
    expect(locate(0.75, 3)).toEqual({ segment: 1, u: 0.5 });
    expect(locate(1, 3)).toEqual({ segment: 1, u: 1 });
    expect(locate(-2, 3)).toEqual({ segment: 0, u: 0 });
    expect(locate(Number.NaN, 3)).toEqual({ segment: 0, u: 0 });
    expect(locate(0.3, 1)).toEqual({ segment: 0, u: 0 });
  });
});

describe("poseAtTime", () => {
  const w = [wp("open", 0), wp("open", 0.2), wp("closed", 0.2), wp("closed", 0.2, 0.1)];

  it("is at each key waypoint at its time, and between them on the straight move", () => {
    w.forEach((k, i) => expect(poseAtTime(w, keyTime(i, w.length))).toEqual(k));
    const mid = poseAtTime(w, keyTime(0.5, w.length));
    expect(mid.translation[0]).toBeCloseTo(0.1, 12);
    expect(mid.gripper).toBe("open");
  });

  it("switches the state halfway through a change in place, and moves in the later state", () => {
    expect(poseAtTime(w, (1 + 0.4) / 3).gripper).toBe("open");
    expect(poseAtTime(w, (1 + 0.6) / 3).gripper).toBe("closed");
    expect(poseAtTime(w, (1 + 0.6) / 3).translation).toEqual([0.2, 0, 0]);
    const moving = [wp("open", 0), wp("closed", 0.1)];
    expect(poseAtTime(moving, 0.01).gripper).toBe("closed");
    expect(poseAtTime(moving, 0).gripper).toBe("open");
  });

  it("is continuous in time", () => {
    let previous = poseAtTime(w, 0);
    for (let k = 1; k <= 3000; k++) {
      const p = poseAtTime(w, k / 3000);
      expect(Math.hypot(...p.translation.map((v, i) => v - previous.translation[i]!))).toBeLessThan(0.0005);
      previous = p;
    }
  });
});
