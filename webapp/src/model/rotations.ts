/**
 * Unit-quaternion maths, (x, y, z, w) as in robobarista_core/rotations.py.
 *
 * The operations are written in the same order as numpy evaluates them, so that
 * the interpolation port gives Python's numbers to rounding (see interpolation.ts).
 */
import type { Quat, Vec3 } from "./trajectory";

export const IDENTITY: Quat = [0, 0, 0, 1];

/** Euclidean norm, summed left to right like numpy's reductions over a short axis. */
export function norm(v: readonly number[]): number {
  let s = 0;
  for (const x of v) s += x * x;
  return Math.sqrt(s);
}

export function dot(a: Quat, b: Quat): number {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
}

/** ``q / ‖q‖``. A zero quaternion gives NaNs, as in numpy; callers check first. */
export function normalize(q: Quat): Quat {
  const n = norm(q);
  return [q[0] / n, q[1] / n, q[2] / n, q[3] / n];
}

export function negate(q: Quat): Quat {
  return [-q[0], -q[1], -q[2], -q[3]];
}

export function conjugate(q: Quat): Quat {
  return [-q[0], -q[1], -q[2], q[3]];
}

/** Hamilton product ``a ⊗ b``: rotation b, then a. */
export function multiply(a: Quat, b: Quat): Quat {
  const [ax, ay, az, aw] = a;
  const [bx, by, bz, bw] = b;
  return [
    aw * bx + ax * bw + ay * bz - az * by,
    aw * by - ax * bz + ay * bw + az * bx,
    aw * bz + ax * by - ay * bx + az * bw,
    aw * bw - ax * bx - ay * by - az * bz,
  ];
}

/** Rotation by ``angle`` radians about ``axis`` (need not be unit). */
export function fromAxisAngle(axis: Vec3, angle: number): Quat {
  const n = norm(axis);
  const s = Math.sin(0.5 * angle);
  return [(axis[0] / n) * s, (axis[1] / n) * s, (axis[2] / n) * s, Math.cos(0.5 * angle)];
}

/** Rotate ``v`` by the unit quaternion ``q``. */
export function rotate(q: Quat, v: Vec3): Vec3 {
  const [x, y, z, w] = normalize(q);
  return [
    (1 - 2 * (y * y + z * z)) * v[0] + 2 * (x * y - z * w) * v[1] + 2 * (x * z + y * w) * v[2],
    2 * (x * y + z * w) * v[0] + (1 - 2 * (x * x + z * z)) * v[1] + 2 * (y * z - x * w) * v[2],
    2 * (x * z - y * w) * v[0] + 2 * (y * z + x * w) * v[1] + (1 - 2 * (x * x + y * y)) * v[2],
  ];
}

/**
 * Rotation angle in radians, in [0, π], between two quaternions: ``4·atan2(‖a − b‖, ‖a + b‖)``
 * of the normalised quaternions with b's sign chosen so that a·b >= 0. Exactly 0 for equal
 * rotations (q and −q included).
 */
export function angleBetween(a: Quat, b: Quat): number {
  const qa = normalize(a);
  let qb = normalize(b);
  if (dot(qa, qb) < 0) qb = negate(qb);
  const diff: Quat = [qa[0] - qb[0], qa[1] - qb[1], qa[2] - qb[2], qa[3] - qb[3]];
  const sum: Quat = [qa[0] + qb[0], qa[1] + qb[1], qa[2] + qb[2], qa[3] + qb[3]];
  return 4 * Math.atan2(norm(diff), norm(sum));
}

/** Spherical linear interpolation from ``a`` to ``b`` at each fraction, along the shorter arc. */
export function slerpMany(a: Quat, b: Quat, fractions: readonly number[]): Quat[] {
  const qa = normalize(a);
  let qb = normalize(b);
  let d = dot(qa, qb);
  if (d < 0) {
    qb = negate(qb);
    d = -d;
  }
  if (d > 0.9995) {
    // Nearly the same rotation: lerp then normalise is exact to rounding.
    return fractions.map((f) =>
      normalize([
        qa[0] + f * (qb[0] - qa[0]),
        qa[1] + f * (qb[1] - qa[1]),
        qa[2] + f * (qb[2] - qa[2]),
        qa[3] + f * (qb[3] - qa[3]),
      ]),
    );
  }
  const theta = Math.acos(d);
  const sinTheta = Math.sin(theta);
  return fractions.map((f) => {
    const wa = Math.sin((1 - f) * theta) / sinTheta;
    const wb = Math.sin(f * theta) / sinTheta;
    return normalize([
      wa * qa[0] + wb * qb[0],
      wa * qa[1] + wb * qb[1],
      wa * qa[2] + wb * qb[2],
      wa * qa[3] + wb * qb[3],
    ]);
  });
}

/** Spherical linear interpolation from ``a`` (t = 0) to ``b`` (t = 1). */
export function slerp(a: Quat, b: Quat, t: number): Quat {
  return slerpMany(a, b, [t])[0] as Quat;
}
