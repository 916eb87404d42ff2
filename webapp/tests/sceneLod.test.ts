import { describe, expect, it } from "vitest";
import { chooseLod } from "../src/ui/sceneLod";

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
