import { describe, expect, it } from "vitest";
import { MAX_SCENE_BYTES, chooseLod, loadPlan, maxSceneBytes } from "../src/ui/sceneLod";

const scene = (lod_points: number[], n_points: number) => ({
  url: "/scene.ply",
  levels_of_detail: lod_points.map((_, i) => i),
  lod_points,
  n_points,
});

describe("chooseLod", () => {
  it("takes the finest level under 1 MB", () => {
    expect(chooseLod(scene([4_000, 16_000, 64_000], 200_000))).toBe(2);
    expect(chooseLod(scene([4_000, 16_000, 100_000], 200_000))).toBe(1);
  });
  it("takes the coarsest level when none fits", () => {
    expect(chooseLod(scene([500_000, 900_000], 900_000))).toBe(0);
  });
  it("follows the server's budgets, whatever they are", () => {
    expect(chooseLod(scene([1_000, 2_000], 2_000), 20_000)).toBe(0);
    expect(chooseLod(scene([1_000, 2_000], 2_000), 40_000)).toBe(1);
  });
  it("answers 0 without levels", () => {
    expect(chooseLod(scene([], 10))).toBe(0);
  });
});

describe("maxSceneBytes", () => {
  it("lifts the cap with detail=full, so the finest level is fetched", () => {
    const levels = scene([4_000, 16_000, 64_000, 300_000], 310_000);
    expect(chooseLod(levels, maxSceneBytes("?invite=abc&detail=full"))).toBe(3);
    expect(chooseLod(levels, maxSceneBytes("?invite=abc"))).toBe(2);
  });
  it("keeps the 1 MB cap otherwise", () => {
    expect(maxSceneBytes("")).toBe(MAX_SCENE_BYTES);
    expect(maxSceneBytes("?detail=high")).toBe(MAX_SCENE_BYTES);
  });
});

describe("loadPlan", () => {
  const levels = (lod_points: number[], n_points: number) => scene(lod_points, n_points);
  it("fetches the coarsest first, then the finest that keeps both under 1 MB", () => {
    expect(loadPlan(levels([4_000, 16_000, 60_000], 200_000))).toEqual([0, 2]);
    // 4k + 64k points would pass 1 MB together: the 16k level instead
    expect(loadPlan(levels([4_000, 16_000, 64_000], 200_000))).toEqual([0, 1]);
  });
  it("fetches one level when nothing finer fits, or the scene is smaller than the levels", () => {
    expect(loadPlan(levels([60_000, 100_000], 200_000))).toEqual([0]);
    expect(loadPlan(levels([3_000, 3_000, 3_000], 3_000))).toEqual([0]);
    expect(loadPlan(levels([], 10))).toEqual([0]);
  });
  it("fetches the finest of all after the coarsest with detail=full", () => {
    const plan = loadPlan(levels([4_000, 16_000, 60_000, 300_000], 310_000), maxSceneBytes("?detail=full"));
    expect(plan).toEqual([0, 3]);
  });
});
