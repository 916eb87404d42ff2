import { describe, expect, it } from "vitest";
import { PointBudget } from "../src/view/pointBudget";

/** Run `frames` moving frames against a cost model; the counts drawn. */
function simulate(budget: PointBudget, cost: (points: number) => number, frames: number): number[] {
  const drawn: number[] = [];
  for (let f = 0; f < frames; f++) {
    const n = budget.drawCount(true);
    drawn.push(n);
    budget.record(n, cost(n));
  }
  return drawn;
}

describe("PointBudget", () => {
  it("converges to the count that meets the target frame time", () => {
    const budget = new PointBudget({ targetMs: 33, floor: 10_000 });
    budget.setTotal(1_000_000);
    const cost = (n: number): number => 8 + n * 1e-4; // 250k points in 33 ms
    const drawn = simulate(budget, cost, 40);
    const last = drawn.slice(-10);
    for (const n of last) {
      expect(n).toBeGreaterThan(250_000 * 0.85);
      expect(n).toBeLessThan(250_000 * 1.15);
      expect(cost(n)).toBeLessThan(33 * 1.15);
    }
  });

  it("comes down from too many points quickly, and stays down", () => {
    const budget = new PointBudget({ targetMs: 33, floor: 5_000, initial: 800_000 });
    budget.setTotal(800_000);
    const cost = (n: number): number => 10 + n * 2e-4; // 115k in 33 ms
    const drawn = simulate(budget, cost, 12);
    expect(cost(drawn[drawn.length - 1]!)).toBeLessThan(40);
    expect(Math.max(...drawn.slice(-4))).toBeLessThan(140_000);
  });

  it("never goes below the floor, even when the overhead alone is over the target", () => {
    const budget = new PointBudget({ targetMs: 33, floor: 12_000 });
    budget.setTotal(300_000);
    const drawn = simulate(budget, (n) => 70 + n * 1e-4, 30);
    expect(Math.min(...drawn)).toBe(12_000);
    expect(drawn[drawn.length - 1]).toBe(12_000);
  });

  it("grows to the whole cloud when frames are fast, and no further", () => {
    const budget = new PointBudget({ targetMs: 33, floor: 10_000 });
    budget.setTotal(300_000);
    const drawn = simulate(budget, () => 16.7, 20); // vsync-bound: every count is cheap
    expect(drawn[drawn.length - 1]).toBe(300_000);
    expect(Math.max(...drawn)).toBe(300_000);
  });

  it("draws the whole cloud at rest, whatever the budget", () => {
    const budget = new PointBudget({ targetMs: 33, floor: 10_000 });
    budget.setTotal(300_000);
    simulate(budget, (n) => 70 + n * 1e-4, 10);
    expect(budget.drawCount(true)).toBe(10_000);
    expect(budget.drawCount(false)).toBe(300_000);
  });

  it("draws a cloud smaller than the floor in full", () => {
    const budget = new PointBudget({ targetMs: 33, floor: 10_000 });
    budget.setTotal(4_000);
    expect(budget.drawCount(true)).toBe(4_000);
    simulate(budget, () => 100, 5);
    expect(budget.drawCount(true)).toBe(4_000);
  });

  it("shrugs off a single slow frame", () => {
    const budget = new PointBudget({ targetMs: 33, floor: 10_000 });
    budget.setTotal(1_000_000);
    const cost = (n: number): number => 8 + n * 1e-4;
    simulate(budget, cost, 40);
    const before = budget.drawCount(true);
    budget.record(before, 600); // a hiccup: garbage collection, a tab switch
    expect(budget.drawCount(true)).toBeGreaterThan(before * 0.9);
  });

  it("ignores meaningless samples", () => {
    const budget = new PointBudget({ targetMs: 33, floor: 10_000, initial: 50_000 });
    budget.setTotal(100_000);
    budget.record(0, 20);
    budget.record(50_000, 0);
    budget.record(50_000, Number.NaN);
    budget.record(50_000, Infinity);
    expect(budget.drawCount(true)).toBe(50_000);
  });
});
