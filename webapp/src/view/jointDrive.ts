/**
 * How far the gripper moves the part's joint along a trajectory: while the gripper is closed or
 * holding and touches the part, its motion along (prismatic, press) or around (revolute) the
 * joint axis drives the joint, clamped to the joint's range or travel. A pressed button
 * springs back once released. Display only: the server never sees these values.
 */
import * as THREE from "three";
import type { GripperState } from "./palette";

export type JointType = "revolute" | "prismatic" | "press";

export interface JointSpec {
  type: JointType;
  axis: THREE.Vector3; // unit, part frame
  origin: THREE.Vector3; // part frame
  lo: number; // radians or metres
  hi: number;
}

export interface DriveSample {
  position: THREE.Vector3; // part frame
  quaternion: THREE.Quaternion;
  gripper: GripperState;
}

/** How close (metres) to the part's box the fingertips must be to move it. */
const CONTACT_M = 0.015;
/** Closer than this to a revolute axis, the gripper's twist (not its path) turns the part. */
const KNOB_RADIUS_M = 0.02;

function vec(raw: unknown): THREE.Vector3 | null {
  if (!Array.isArray(raw) || raw.length !== 3 || !raw.every((v) => typeof v === "number")) return null;
  return new THREE.Vector3(raw[0], raw[1], raw[2]);
}

/** The assignment's joint dict, or null when it is missing or not understood. */
export function parseJoint(raw: Record<string, unknown> | null | undefined): JointSpec | null {
  if (!raw) return null;
  const type = raw.type;
  const axis = vec(raw.axis);
  const origin = vec(raw.origin) ?? new THREE.Vector3();
  if (axis === null || axis.lengthSq() < 1e-12) return null;
  axis.normalize();
  if (type === "revolute") {
    const range = raw.range;
    if (!Array.isArray(range) || range.length !== 2) return null;
    const [a, b] = range as [number, number];
    return { type, axis, origin, lo: Math.min(a, b), hi: Math.max(a, b) };
  }
  if (type === "prismatic" || type === "press") {
    const travel = typeof raw.travel === "number" ? raw.travel : 0;
    return { type, axis, origin, lo: Math.min(0, travel), hi: Math.max(0, travel) };
  }
  return null;
}

/** The part's rigid motion (part frame) at joint value `q`. */
export function jointMatrix(spec: JointSpec, q: number, out = new THREE.Matrix4()): THREE.Matrix4 {
  if (spec.type === "revolute") {
    const o = spec.origin;
    const rot = new THREE.Matrix4().makeRotationAxis(spec.axis, q);
    return out
      .makeTranslation(o.x, o.y, o.z)
      .multiply(rot)
      .multiply(new THREE.Matrix4().makeTranslation(-o.x, -o.y, -o.z));
  }
  const d = spec.axis.clone().multiplyScalar(q);
  return out.makeTranslation(d.x, d.y, d.z);
}

const clamp = (v: number, lo: number, hi: number): number => Math.min(hi, Math.max(lo, v));

function angleAround(spec: JointSpec, from: THREE.Vector3, to: THREE.Vector3): number {
  const a = spec.axis;
  const v0 = from.clone().sub(spec.origin);
  const v1 = to.clone().sub(spec.origin);
  v0.addScaledVector(a, -v0.dot(a));
  v1.addScaledVector(a, -v1.dot(a));
  if (v0.lengthSq() < 1e-10 || v1.lengthSq() < 1e-10) return 0;
  return Math.atan2(a.dot(v0.clone().cross(v1)), v0.dot(v1));
}

function twistAround(axis: THREE.Vector3, from: THREE.Quaternion, to: THREE.Quaternion): number {
  const d = to.clone().multiply(from.clone().invert());
  const s = d.x * axis.x + d.y * axis.y + d.z * axis.z;
  let angle = 2 * Math.atan2(s, d.w);
  if (angle > Math.PI) angle -= 2 * Math.PI;
  if (angle < -Math.PI) angle += 2 * Math.PI;
  return angle;
}

/** The joint value at each sample (starting at the rest value 0, clamped to the range). */
export function driveJoint(spec: JointSpec, box: THREE.Box3, samples: readonly DriveSample[]): Float64Array {
  const out = new Float64Array(samples.length);
  const reach = box.clone().expandByScalar(CONTACT_M);
  const inverse = new THREE.Matrix4();
  const local = new THREE.Vector3();
  let q = clamp(0, spec.lo, spec.hi);
  for (let k = 0; k < samples.length; k++) {
    const cur = samples[k]!;
    const prev = k > 0 ? samples[k - 1]! : null;
    const gripping = cur.gripper !== "open" && prev !== null && prev.gripper !== "open";
    let touching = false;
    if (gripping && prev) {
      inverse.copy(jointMatrix(spec, q)).invert();
      touching = reach.containsPoint(local.copy(prev.position).applyMatrix4(inverse));
    }
    if (touching && prev) {
      let delta: number;
      if (spec.type === "revolute") {
        const radius = local.copy(prev.position).sub(spec.origin).projectOnPlane(spec.axis).length();
        delta =
          radius > KNOB_RADIUS_M
            ? angleAround(spec, prev.position, cur.position)
            : twistAround(spec.axis, prev.quaternion, cur.quaternion);
      } else {
        delta = local.copy(cur.position).sub(prev.position).dot(spec.axis);
      }
      q = clamp(q + delta, spec.lo, spec.hi);
    } else if (spec.type === "press") {
      q = clamp(0, spec.lo, spec.hi);
    }
    out[k] = q;
  }
  return out;
}

/** The joint value at `time` (0..1) from the per-sample values at `times`. */
export function valueAt(times: readonly number[], values: Float64Array, time: number): number {
  const n = times.length;
  if (n === 0) return 0;
  if (time <= times[0]!) return values[0]!;
  for (let k = 1; k < n; k++) {
    const t1 = times[k]!;
    if (time <= t1) {
      const t0 = times[k - 1]!;
      const w = t1 > t0 ? (time - t0) / (t1 - t0) : 1;
      return values[k - 1]! + (values[k]! - values[k - 1]!) * w;
    }
  }
  return values[n - 1]!;
}
