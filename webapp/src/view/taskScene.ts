/**
 * One assignment in 3D: the scene cloud (world frame) and, in the part frame, the part proxy,
 * the ghost trail, the gripper and the gizmo. Takes plain poses; knows nothing of editing.
 */
import * as THREE from "three";
import { driveJoint, valueAt, type DriveSample, type JointSpec } from "./jointDrive";
import { GripperModel } from "./gripper";
import { WaypointGizmo, type GizmoEvents } from "./gizmo";
import { PartProxy } from "./partProxy";
import { SceneCloud, parsePly } from "./pointcloud";
import { GhostTrail, type TrailPoint } from "./trail";
import { frameMatrix, type PartFrame } from "./frames";
import type { GripperState } from "./palette";
import type { Viewer } from "./viewer";

export type { PartFrame } from "./frames";

export interface Pose {
  gripper: GripperState;
  translation: readonly number[];
  rotation: readonly number[]; // x, y, z, w
}

/** Inflation (metres) of the part box when picking its rest-pose points out of the scene. */
const REGION_MARGIN_M = 0.006;

export function toTrailPoint(p: Pose): TrailPoint {
  const [x = 0, y = 0, z = 0] = p.translation;
  const [qx = 0, qy = 0, qz = 0, qw = 1] = p.rotation;
  return {
    position: new THREE.Vector3(x, y, z),
    quaternion: new THREE.Quaternion(qx, qy, qz, qw),
    gripper: p.gripper,
  };
}

export class TaskScene {
  readonly partGroup = new THREE.Group();
  readonly cloud: SceneCloud;
  readonly proxy: PartProxy;
  readonly trail = new GhostTrail();
  readonly gripper = new GripperModel();
  readonly gizmo: WaypointGizmo;
  private jointTimes: number[] = [];
  private keyPositions: THREE.Vector3[] = [];
  private framed = false;
  private jointValues: Float64Array = new Float64Array(0);
  private readonly tween = (now: number): boolean => this.gripper.tick(now);

  constructor(
    private readonly viewer: Viewer,
    ply: ArrayBuffer,
    frame: PartFrame,
    partPoints: readonly (readonly number[])[],
    joint: JointSpec | null,
    gizmoEvents: GizmoEvents,
  ) {
    this.partGroup.matrixAutoUpdate = false;
    this.partGroup.matrix.copy(frameMatrix(frame));
    this.partGroup.updateMatrixWorld(true);

    this.proxy = new PartProxy(partPoints, joint);
    const toPart = this.partGroup.matrix.clone().invert();
    const region = this.proxy.box.clone().expandByScalar(REGION_MARGIN_M);
    const local = new THREE.Vector3();
    this.cloud = new SceneCloud(parsePly(ply), (p) => region.containsPoint(local.copy(p).applyMatrix4(toPart)));

    viewer.staticLayer.scene.add(this.cloud.rest);
    viewer.staticLayer.invalidate();
    viewer.detail.add(this.cloud);
    viewer.scene.add(this.cloud.region, this.partGroup);
    this.partGroup.add(this.proxy.object, this.trail.object, this.gripper.object);
    this.gizmo = new WaypointGizmo(viewer, this.partGroup, gizmoEvents);
  }

  /**
   * Home view: from the sensor's side (the world origin), a little above and to the side so
   * that depth reads, far enough to see the part and the whole trajectory.
   */
  frameView(): void {
    const m = this.partGroup.matrix;
    const box = this.proxy.box.clone();
    for (const p of this.keyPositions) box.expandByPoint(p);
    const centre = box.getCenter(new THREE.Vector3());
    // The gripper's body reaches about 16 cm behind its fingertips.
    const radius = Math.max(0.12, box.getSize(new THREE.Vector3()).length() / 2) + 0.12;
    const target = centre.clone().applyMatrix4(m);
    const toSensor = target.clone().negate();
    toSensor.z = Math.max(toSensor.z, 0);
    if (toSensor.lengthSq() < 1e-6) toSensor.set(0, -1, 0);
    toSensor.normalize();
    const side = new THREE.Vector3(0, 0, 1).cross(toSensor).normalize();
    const dir = toSensor.addScaledVector(side, 0.8).add(new THREE.Vector3(0, 0, 0.6)).normalize();
    const fov = (this.viewer.camera.fov * Math.PI) / 180;
    const distance = radius / Math.sin(fov / 2);
    this.viewer.setHome(target, target.clone().addScaledVector(dir, distance));
  }

  /** Redraw the trail and recompute how the trajectory drives the joint. */
  setTrajectory(smooth: readonly Pose[], keys: readonly Pose[], selected: number | null): void {
    const samples = smooth.map(toTrailPoint);
    if (!this.framed) {
      this.keyPositions = keys.map((k) => toTrailPoint(k).position);
      this.framed = true;
      this.frameView();
    }
    this.trail.update(samples, keys.map(toTrailPoint), selected);
    const joint = this.proxy.joint;
    const n = samples.length;
    this.jointTimes = samples.map((_, j) => (n > 1 ? j / (n - 1) : 0));
    this.jointValues = joint ? driveJoint(joint, this.proxy.box, samples as DriveSample[]) : new Float64Array(n);
    this.viewer.requestRender();
  }

  /** Put the gripper at `pose` and the part at its joint value for `time`. */
  showAt(pose: Pose, time: number, animateFingers = true): void {
    const p = toTrailPoint(pose);
    this.gripper.setPose(p.position, p.quaternion);
    if (this.gripper.state !== pose.gripper) {
      this.gripper.setState(pose.gripper, !animateFingers);
      if (animateFingers) this.viewer.animate(this.tween);
    }
    this.proxy.setJointValue(valueAt(this.jointTimes, this.jointValues, time));
    this.cloud.setRegionOpacity(1 - 0.85 * Math.min(1, this.proxy.travelled * 4));
    this.viewer.requestRender();
  }

  setPointSize(mm: number): void {
    this.cloud.setPointSize(mm);
    this.viewer.staticLayer.invalidate();
    this.proxy.setPointSize(mm);
    this.viewer.requestRender();
  }

  /** The waypoint marker or gripper under a pointer event. */
  pick(event: { clientX: number; clientY: number }): { kind: "waypoint"; index: number } | { kind: "gripper" } | null {
    const ray = this.viewer.rayAt(event);
    const hits = ray.intersectObjects([...this.trail.markers, ...this.gripper.pickables], false);
    const first = hits[0];
    if (!first) return null;
    const index = first.object.userData.waypoint;
    if (typeof index === "number") return { kind: "waypoint", index };
    return { kind: "gripper" };
  }

  /** A point on the gripper body in page CSS pixels, clear of the gizmo's handles. */
  gripperScreenPoint(): { x: number; y: number } | null {
    this.gripper.object.updateMatrixWorld(true);
    let fallback: { x: number; y: number } | null = null;
    for (const local of GripperModel.aimPoints) {
      const world = local.clone().applyMatrix4(this.gripper.object.matrixWorld);
      const s = this.viewer.screenOf(world);
      if (!s) continue;
      const at = { clientX: s.x, clientY: s.y };
      if (this.pick(at)?.kind !== "gripper") continue;
      if (!this.gizmo.hitsHandle(this.viewer.rayAt(at))) return s;
      fallback ??= s;
    }
    return fallback;
  }

  dispose(): void {
    this.viewer.stopAnimation(this.tween);
    this.gizmo.controls.detach();
    this.gizmo.controls.dispose();
    this.viewer.scene.remove(this.gizmo.controls.getHelper(), this.cloud.region, this.partGroup);
    this.viewer.staticLayer.scene.remove(this.cloud.rest);
    this.viewer.staticLayer.invalidate();
    this.viewer.detail.remove(this.cloud);
    this.cloud.dispose();
  }
}
