import * as THREE from "three";
import { describe, expect, it } from "vitest";
import { driveJoint, jointMatrix, parseJoint, valueAt, type DriveSample } from "../src/view/jointDrive";
import type { GripperState } from "../src/view/palette";

const IDENTITY = new THREE.Quaternion();
const box = new THREE.Box3(new THREE.Vector3(-0.01, -0.01, -0.01), new THREE.Vector3(0.01, 0.01, 0.01));

function sample(x: number, y: number, z: number, gripper: GripperState, q = IDENTITY): DriveSample {
  return { position: new THREE.Vector3(x, y, z), quaternion: q.clone(), gripper };
}

describe("parseJoint", () => {
  it("reads the assignment's revolute and prismatic joints", () => {
    const lever = parseJoint({ type: "revolute", axis: [0, 0, 2], origin: [0.1, 0, 0], range: [1.2, -0.3] });
    expect(lever).not.toBeNull();
    expect(lever!.axis.toArray()).toEqual([0, 0, 1]);
    expect([lever!.lo, lever!.hi]).toEqual([-0.3, 1.2]);
    const button = parseJoint({ type: "press", axis: [0, 0, -1], origin: [0, 0, 0], travel: 0.004 });
    expect([button!.lo, button!.hi]).toEqual([0, 0.004]);
  });
  it("refuses what it does not understand", () => {
    expect(parseJoint(null)).toBeNull();
    expect(parseJoint({ type: "revolute", axis: [0, 0, 0], range: [0, 1] })).toBeNull();
    expect(parseJoint({ type: "revolute", axis: [0, 0, 1] })).toBeNull();
    expect(parseJoint({ type: "ball", axis: [0, 0, 1] })).toBeNull();
    expect(parseJoint({ type: "prismatic", axis: "up", travel: 0.1 })).toBeNull();
  });
});

describe("driveJoint", () => {
  it("a lever turns about its joint when the closed gripper pulls it round", () => {
    // pivot 5 cm from the handle's grasp point, axis z; a quarter turn is clamped to 1 rad
    const spec = parseJoint({ type: "revolute", axis: [0, 0, 1], origin: [-0.05, 0, 0], range: [0, 1] })!;
    const steps = [0, 0.25, 0.5, 0.75, 1, 1.25, 1.5].map((a) =>
      sample(-0.05 + 0.05 * Math.cos(a), 0.05 * Math.sin(a), 0, "closed"),
    );
    const q = driveJoint(spec, box, [sample(0, 0, 0, "open"), ...steps]);
    expect(q[0]).toBe(0);
    expect(q[2]).toBeCloseTo(0.25, 6);
    expect(q[4]).toBeCloseTo(0.75, 6);
    expect(Math.max(...q)).toBeCloseTo(1, 9); // clamped to the range
  });

  it("a knob turns with the gripper's twist about its axis", () => {
    const spec = parseJoint({ type: "revolute", axis: [0, 0, 1], origin: [0, 0, 0], range: [-3, 3] })!;
    const twist = (a: number) => new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 0, 1), a);
    const q = driveJoint(spec, box, [
      sample(0, 0, 0, "closed", twist(0)),
      sample(0, 0, 0, "closed", twist(0.4)),
      sample(0, 0, 0, "closed", twist(0.9)),
    ]);
    expect(q[2]).toBeCloseTo(0.9, 6);
  });

  it("a button presses in and springs back once released", () => {
    const spec = parseJoint({ type: "press", axis: [0, 0, -1], origin: [0, 0, 0], travel: 0.004 })!;
    const q = driveJoint(spec, box, [
      sample(0, 0, 0.005, "closed"),
      sample(0, 0, 0.002, "closed"),
      sample(0, 0, -0.01, "closed"), // pushed past its travel
      sample(0, 0, 0.03, "open"),
    ]);
    expect(q[1]).toBeCloseTo(0.003, 9);
    expect(q[2]).toBeCloseTo(0.004, 9);
    expect(q[3]).toBe(0);
  });

  it("a drawer handle slides and stays where it was left", () => {
    const spec = parseJoint({ type: "prismatic", axis: [1, 0, 0], origin: [0, 0, 0], travel: 0.1 })!;
    const q = driveJoint(spec, box, [
      sample(0, 0, 0, "closed"),
      sample(0.04, 0, 0, "closed"),
      sample(0.06, 0, 0, "open"),
      sample(0.2, 0, 0, "open"),
    ]);
    expect(q[1]).toBeCloseTo(0.04, 9);
    expect(q[3]).toBeCloseTo(0.04, 9);
  });

  it("nothing moves without contact or with the gripper open", () => {
    const spec = parseJoint({ type: "prismatic", axis: [1, 0, 0], origin: [0, 0, 0], travel: 0.1 })!;
    const far = driveJoint(spec, box, [sample(0.2, 0.2, 0, "closed"), sample(0.3, 0.2, 0, "closed")]);
    const open = driveJoint(spec, box, [sample(0, 0, 0, "open"), sample(0.05, 0, 0, "open")]);
    expect([...far, ...open].every((v) => v === 0)).toBe(true);
  });
});

describe("jointMatrix and valueAt", () => {
  it("rotates about the joint's origin and interpolates in time", () => {
    const spec = parseJoint({ type: "revolute", axis: [0, 0, 1], origin: [1, 0, 0], range: [0, 4] })!;
    const p = new THREE.Vector3(2, 0, 0).applyMatrix4(jointMatrix(spec, Math.PI / 2));
    expect(p.x).toBeCloseTo(1, 9);
    expect(p.y).toBeCloseTo(1, 9);
    expect(valueAt([0, 0.5, 1], Float64Array.from([0, 1, 3]), 0.75)).toBeCloseTo(2, 9);
    expect(valueAt([0, 1], Float64Array.from([5, 7]), -1)).toBe(5);
    expect(valueAt([0, 1], Float64Array.from([5, 7]), 2)).toBe(7);
  });
});
