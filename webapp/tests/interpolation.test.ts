import { describe, expect, it } from "vitest";
import vectors from "./vectors/interpolation.json";
import {
  ConfigError,
  checkConfig,
  interpolateKeys,
  minimumNormalizedLength,
  normalizeLength,
  pairwiseSum,
  poseAt,
  smooth,
  smoothSteps,
  type InterpolationConfig,
} from "../src/model/interpolation";
import { angleBetween } from "../src/model/rotations";
import { TrajectoryError, samePose, type Waypoint } from "../src/model/trajectory";

const TOLERANCE = 1e-9;

interface PyConfig {
  max_step_m: number;
  max_step_deg: number;
}
interface Case {
  name: string;
  config: PyConfig | null;
  waypoints: Waypoint[];
  smooth: Waypoint[];
  minimum_length: number;
  normalized: { length: number; waypoints: Waypoint[] }[];
}
interface ErrorCase {
  name: string;
  op: "smooth" | "normalize_length" | "config";
  waypoints?: { gripper: string; translation: (number | string)[]; rotation: (number | string)[] }[];
  length?: number;
  config?: Record<string, number | string>;
  error: string;
  message: string;
  match: string;
}

const cases = vectors.cases as unknown as Case[];
const errors = vectors.errors as unknown as ErrorCase[];
const config = (c: PyConfig | null): InterpolationConfig | undefined =>
  c ? { maxStepM: c.max_step_m, maxStepDeg: c.max_step_deg } : undefined;

/** Largest difference between two waypoint lists; fails on a length or gripper mismatch. */
function expectSame(actual: Waypoint[], expected: Waypoint[], what: string): void {
  expect(actual.map((w) => w.gripper), `${what}: grippers`).toEqual(expected.map((w) => w.gripper));
  let worst = 0;
  actual.forEach((w, i) => {
    const e = expected[i]!;
    w.translation.forEach((v, k) => (worst = Math.max(worst, Math.abs(v - e.translation[k]!))));
    w.rotation.forEach((v, k) => (worst = Math.max(worst, Math.abs(v - e.rotation[k]!))));
  });
  expect(worst, `${what}: largest difference`).toBeLessThanOrEqual(TOLERANCE);
}

describe("interpolation parity with Python (tests/webapp/parity_vectors.py)", () => {
  it("has the vectors it expects", () => {
    expect(cases.length).toBeGreaterThan(30);
    expect(errors.length).toBeGreaterThan(10);
    expect(vectors.default_config).toEqual({ max_step_m: 0.01, max_step_deg: 5.0 });
    expect(cases.some((c) => c.waypoints.length === 1)).toBe(true);
  });

  it.each(cases.map((c) => [c.name, c] as const))("smooth: %s", (_name, c) => {
    expectSame(smooth(c.waypoints, config(c.config)), c.smooth, "smooth");
  });

  it.each(cases.map((c) => [c.name, c] as const))("normalizeLength: %s", (_name, c) => {
    expect(minimumNormalizedLength(c.waypoints)).toBe(c.minimum_length);
    expect(c.normalized.map((n) => n.length)).toContain(c.minimum_length);
    for (const n of c.normalized) {
      const out = normalizeLength(c.waypoints, n.length, config(c.config));
      expect(out).toHaveLength(n.length);
      expectSame(out, n.waypoints, `length ${n.length}`);
    }
  });

  it.each(errors.map((e) => [e.name, e] as const))("error like Python: %s", (_name, e) => {
    const num = (v: number | string): number => (typeof v === "number" ? v : Number(v));
    const waypoints = (e.waypoints ?? []).map((w) => ({
      gripper: w.gripper,
      translation: w.translation.map(num),
      rotation: w.rotation.map(num),
    })) as unknown as Waypoint[];
    if (e.op === "config") {
      const c = e.config!;
      const ts = { maxStepM: num(c.max_step_m!), maxStepDeg: num(c.max_step_deg!) };
      expect(e.error).toBe("ConfigError");
      const field = e.match.startsWith("max_step_m") ? "maxStepM" : "maxStepDeg";
      expect(() => checkConfig(ts)).toThrow(ConfigError);
      expect(() => smooth([{ gripper: "open", translation: [0, 0, 0], rotation: [0, 0, 0, 1] }], ts)).toThrow(
        `${field} must be a positive finite number`,
      );
      return;
    }
    expect(e.error).toBe("TrajectoryError");
    const run = e.op === "smooth" ? () => smooth(waypoints) : () => normalizeLength(waypoints, e.length!);
    expect(run).toThrow(TrajectoryError);
    expect(run).toThrow(e.match);
  });
});

const open = (x: number, y = 0, z = 0, q: Waypoint["rotation"] = [0, 0, 0, 1]): Waypoint => ({
  gripper: "open",
  translation: [x, y, z],
  rotation: q,
});

describe("pairwiseSum", () => {
  it("sums like numpy: exact for short inputs, blockwise for long ones", () => {
    expect(pairwiseSum([])).toBe(0);
    expect(pairwiseSum([1, 2, 3])).toBe(6);
    const xs = Array.from({ length: 300 }, (_, i) => 0.1 * (i + 1));
    expect(Math.abs(pairwiseSum(xs) - 4515)).toBeLessThan(1e-9);
    // 1e16 + 1 + ... : sequential summation loses every 1, pairwise keeps some of them.
    const big = [1e16, ...Array.from({ length: 15 }, () => 1)];
    expect(pairwiseSum(big)).not.toBe(big.reduce((s, x) => s + x, 0));
  });
});

describe("normalizeLength input checks beyond Python's", () => {
  it("refuses a fractional length", () => {
    expect(() => normalizeLength([open(0), open(0.1)], 2.5)).toThrow(/whole number/);
  });
});

describe("smoothSteps", () => {
  it("counts the steps smooth takes between consecutive keys", () => {
    for (const c of cases) {
      const w = c.waypoints;
      const steps = smoothSteps(w, config(c.config));
      expect(steps).toHaveLength(w.length - 1);
      // a change of state with a move takes one more step: to the held pose
      const holds = w.slice(1).filter((b, i) => b.gripper !== w[i]!.gripper && !samePose(b, w[i]!)).length;
      expect(steps.reduce((a, b) => a + b, 0) + holds + 1, c.name).toBe(smooth(w, config(c.config)).length);
    }
  });
});

describe("interpolateKeys", () => {
  it("refuses a segment or fraction that does not exist", () => {
    expect(() => interpolateKeys([open(0), open(1)], 1, 0.5)).toThrow(TrajectoryError);
    expect(() => interpolateKeys([open(0), open(1)], 0, 1.5)).toThrow(/outside 0..1/);
  });
});

describe("poseAt", () => {
  const w = [open(0), open(0.1, 0, 0, [0, 0, Math.SQRT1_2, Math.SQRT1_2])];

  it("starts and ends at the key waypoints and clamps outside 0..1", () => {
    expect(poseAt(w, 0)).toEqual(w[0]);
    expect(poseAt(w, 1)).toEqual(smooth(w).at(-1));
    expect(poseAt(w, -3)).toEqual(poseAt(w, 0));
    expect(poseAt(w, 7)).toEqual(poseAt(w, 1));
    expect(poseAt(w, Number.NaN)).toEqual(poseAt(w, 0));
  });

  it("is continuous: small steps in time give small moves", () => {
    let previous = poseAt(w, 0);
    for (let k = 1; k <= 1000; k++) {
      const p = poseAt(w, k / 1000);
      expect(Math.abs(p.translation[0] - previous.translation[0])).toBeLessThan(0.0002);
      expect(angleBetween(p.rotation, previous.rotation)).toBeLessThan(0.002);
      previous = p;
    }
  });

  it("holds the pose through a change of state and switches the gripper", () => {
    const g: Waypoint[] = [open(0), { gripper: "closed", translation: [0, 0, 0], rotation: [0, 0, 0, 1] }];
    expect(poseAt(g, 0.25).gripper).toBe("open");
    expect(poseAt(g, 0.75).gripper).toBe("closed");
    expect(poseAt(g, 0.75).translation).toEqual([0, 0, 0]);
  });
});
