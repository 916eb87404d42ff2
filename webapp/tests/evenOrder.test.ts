import { describe, expect, it } from "vitest";
import { evenOrder } from "../src/view/evenOrder";
import { seeded } from "./seeded";

/** n points: a dense blob in one corner and a sparse spread over the unit cube. */
function cloud(n: number, seed = 1): Float32Array {
  const r = seeded(seed);
  const xyz = new Float32Array(n * 3);
  for (let i = 0; i < n; i++) {
    const dense = i % 3 === 0;
    for (let a = 0; a < 3; a++) xyz[i * 3 + a] = dense ? 0.2 * r() : r();
  }
  return xyz;
}

/** Points of `order`'s prefix of length k in each of 4×4×4 cells of the unit cube. */
function cellCounts(xyz: Float32Array, order: ArrayLike<number>, k: number): number[] {
  const counts = new Array<number>(64).fill(0);
  for (let j = 0; j < k; j++) {
    const i = order[j]! * 3;
    const c = [0, 1, 2].map((a) => Math.min(3, Math.floor(xyz[i + a]! * 4)));
    counts[c[0]! + 4 * c[1]! + 16 * c[2]!]! += 1;
  }
  return counts;
}

const all = (n: number): Uint32Array => Uint32Array.from({ length: n }, (_, i) => i);

describe("evenOrder", () => {
  it("is a permutation of the indices it is given", () => {
    const xyz = cloud(10_007);
    const indices = all(10_007).filter((i) => i % 2 === 1);
    const order = evenOrder(xyz, indices);
    expect(order.length).toBe(indices.length);
    expect([...order].sort((a, b) => a - b)).toEqual([...indices]);
  });

  it("is deterministic", () => {
    const xyz = cloud(5_000);
    expect(evenOrder(xyz, all(5_000))).toEqual(evenOrder(xyz, all(5_000)));
  });

  it("spreads every prefix over the cloud as the whole cloud is spread", () => {
    const n = 60_000;
    const xyz = cloud(n);
    const order = evenOrder(xyz, all(n));
    const full = cellCounts(xyz, order, n);
    for (const k of [n / 64, n / 16, n / 4, n / 2]) {
      const part = cellCounts(xyz, order, k);
      // Each cell holds its share of the prefix, within 2 points or 15 %: far tighter than
      // a random sample (whose counts vary by about √expected, 30 % in the sparse cells).
      full.forEach((f, c) => {
        const expected = (f * k) / n;
        expect(Math.abs(part[c]! - expected)).toBeLessThanOrEqual(Math.max(2, 0.15 * expected));
      });
    }
  });

  it("handles no points, one point and points all in one place", () => {
    expect(evenOrder(new Float32Array(0), [])).toEqual(new Uint32Array(0));
    expect(evenOrder(new Float32Array([1, 2, 3]), [0])).toEqual(new Uint32Array([0]));
    const same = new Float32Array(30).fill(0.5);
    expect([...evenOrder(same, all(10))].sort((a, b) => a - b)).toEqual([...all(10)]);
  });
});
