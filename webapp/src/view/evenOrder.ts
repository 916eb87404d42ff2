/**
 * An order of points in which every prefix is an even spread over the cloud: points sorted
 * along a Morton (Z-order) curve, then taken in bit-reversed order of that sorted list, so
 * the first k are about every (n/k)-th point along the curve — stratified in space, not a
 * random sample. Deterministic: the same cloud always gives the same order.
 */

const BITS = 10; // per axis: 1024³ cells

/** Spread the low 10 bits of v over every third bit. */
function part1by2(v: number): number {
  let x = v & 0x3ff;
  x = (x | (x << 16)) & 0x030000ff;
  x = (x | (x << 8)) & 0x0300f00f;
  x = (x | (x << 4)) & 0x030c30c3;
  x = (x | (x << 2)) & 0x09249249;
  return x >>> 0;
}

function reverseBits(v: number, bits: number): number {
  let r = 0;
  for (let b = 0; b < bits; b++) {
    r = (r << 1) | (v & 1);
    v >>>= 1;
  }
  return r >>> 0;
}

/**
 * `indices` (into `xyz`, 3 numbers a point) in an order whose every prefix is spread evenly.
 * Up to 2²³ points (the sort key packs the Morton code and the position in one double).
 */
export function evenOrder(xyz: ArrayLike<number>, indices: ArrayLike<number>): Uint32Array {
  const n = indices.length;
  const out = new Uint32Array(n);
  if (n === 0) return out;
  if (n > 1 << 23) throw new RangeError(`evenOrder takes up to ${1 << 23} points, got ${n}`);
  const lo = [Infinity, Infinity, Infinity];
  const hi = [-Infinity, -Infinity, -Infinity];
  for (let k = 0; k < n; k++) {
    const i = indices[k]! * 3;
    for (let a = 0; a < 3; a++) {
      const v = xyz[i + a]!;
      if (v < lo[a]!) lo[a] = v;
      if (v > hi[a]!) hi[a] = v;
    }
  }
  const cells = (1 << BITS) - 1;
  const scale = [0, 1, 2].map((a) => (hi[a]! > lo[a]! ? cells / (hi[a]! - lo[a]!) : 0));
  const keys = new Float64Array(n);
  for (let k = 0; k < n; k++) {
    const i = indices[k]! * 3;
    const cx = Math.round((xyz[i]! - lo[0]!) * scale[0]!);
    const cy = Math.round((xyz[i + 1]! - lo[1]!) * scale[1]!);
    const cz = Math.round((xyz[i + 2]! - lo[2]!) * scale[2]!);
    const code = (part1by2(cx) | (part1by2(cy) << 1) | (part1by2(cz) << 2)) >>> 0;
    keys[k] = code * n + k;
  }
  keys.sort();
  let bits = 0;
  while (1 << bits < n) bits++;
  let o = 0;
  for (let r = 0; o < n; r++) {
    const s = reverseBits(r, bits);
    if (s < n) out[o++] = indices[keys[s]! % n]!;
  }
  return out;
}
