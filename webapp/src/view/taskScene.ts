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
/** Waypoint markers this close (metres) are at the same place: a click goes through them. */
const COINCIDENT_M = 0.002;
/** A scene point this close (metres) to one of the part's points is drawn highlighted. */
const PART_POINT_M = 0.003;
/** The home view shows at least this far (metres) around the part: the appliance around it. */
export const CONTEXT_RADIUS_M = 0.3;
/** The appliance right around the part (metres), which the gripper should not hide either. */
const AROUND_PART_M = 0.05;
/** Home view candidates: turned from the sensor's side (degrees about the vertical), and raised. */
const AZIMUTHS_DEG = [0, 15, -15, 30, -30, 45, -45, 60, -60];
const ELEVATIONS_DEG = [25, 40, 55, 10, 70];

export interface ScreenRect {
  left: number;
  top: number;
  right: number;
  bottom: number;
}

/** How the scene cloud is drawn, for checks. */
export interface CloudColours {
  /** mean HSV saturation of the points outside the part's region (0: grays) */
  restSaturation: number;
  /** points drawn in the highlight colour (the target part's own), and in the part's region */
  highlighted: number;
  region: number;
  points: number;
}

/** What the view shows, for checks: the part, the gripper and the canvas in page pixels. */
export interface Framing {
  canvas: ScreenRect;
  part: ScreenRect;
  gripper: ScreenRect;
  /** share of the part's outline that the gripper's covers */
  gripperOverPart: number;
  /** share of the scene points within {@link CONTEXT_RADIUS_M} of the part that are in view */
  contextInView: number;
}

function area(r: ScreenRect): number {
  return Math.max(0, r.right - r.left) * Math.max(0, r.bottom - r.top);
}

function overlap(a: ScreenRect, b: ScreenRect): number {
  const i = { left: Math.max(a.left, b.left), top: Math.max(a.top, b.top), right: Math.min(a.right, b.right), bottom: Math.min(a.bottom, b.bottom) };
  const whole = area(b);
  return whole > 0 ? area(i) / whole : 0;
}

/** The 8 corners of ``box`` (in its object's frame), through ``matrix`` (to the world). */
function corners(box: THREE.Box3, matrix?: THREE.Matrix4): THREE.Vector3[] {
  return Array.from({ length: 8 }, (_, k) => {
    const c = new THREE.Vector3(k & 1 ? box.max.x : box.min.x, k & 2 ? box.max.y : box.min.y, k & 4 ? box.max.z : box.min.z);
    return matrix ? c.applyMatrix4(matrix) : c;
  });
}

/** The rectangle (NDC, y down, clipped to the view) that world ``points`` cover seen by ``camera``. */
function ndcRect(points: readonly THREE.Vector3[], camera: THREE.Camera): ScreenRect {
  const r = { left: Infinity, top: Infinity, right: -Infinity, bottom: -Infinity };
  const c = new THREE.Vector3();
  for (const p of points) {
    c.copy(p).project(camera);
    r.left = Math.min(r.left, c.x);
    r.right = Math.max(r.right, c.x);
    r.top = Math.min(r.top, -c.y);
    r.bottom = Math.max(r.bottom, -c.y);
  }
  const clip = (v: number): number => Math.min(1, Math.max(-1, v));
  return { left: clip(r.left), top: clip(r.top), right: clip(r.right), bottom: clip(r.bottom) };
}

/** Whether a point (part frame) lies within ``PART_POINT_M`` of one of ``points``. */
function nearPoints(points: readonly (readonly number[])[]): (p: THREE.Vector3) => boolean {
  const cell = PART_POINT_M;
  const grid = new Map<string, number[]>();
  const key = (x: number, y: number, z: number): string => `${x},${y},${z}`;
  for (const q of points) {
    const [x = 0, y = 0, z = 0] = q;
    const k = key(Math.floor(x / cell), Math.floor(y / cell), Math.floor(z / cell));
    const list = grid.get(k) ?? [];
    list.push(x, y, z);
    grid.set(k, list);
  }
  return (p) => {
    const [cx, cy, cz] = [Math.floor(p.x / cell), Math.floor(p.y / cell), Math.floor(p.z / cell)];
    for (let dx = -1; dx <= 1; dx++) {
      for (let dy = -1; dy <= 1; dy++) {
        for (let dz = -1; dz <= 1; dz++) {
          const list = grid.get(key(cx + dx, cy + dy, cz + dz));
          if (!list) continue;
          for (let j = 0; j < list.length; j += 3) {
            if ((list[j]! - p.x) ** 2 + (list[j + 1]! - p.y) ** 2 + (list[j + 2]! - p.z) ** 2 <= cell * cell) return true;
          }
        }
      }
    }
    return false;
  };
}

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
  private sceneCloud: SceneCloud;
  private readonly cloudOf: (ply: ArrayBuffer) => SceneCloud;
  private pointSizeMm: number | null = null;
  private regionOpacity = 1;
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
    const ofPart = nearPoints(partPoints);
    this.cloudOf = (bytes) =>
      new SceneCloud(
        parsePly(bytes),
        (p) => region.containsPoint(local.copy(p).applyMatrix4(toPart)),
        (p) => ofPart(local.copy(p).applyMatrix4(toPart)),
      );
    this.sceneCloud = this.cloudOf(ply);
    this.showCloud();
    viewer.scene.add(this.partGroup);
    this.partGroup.add(this.proxy.object, this.trail.object, this.gripper.object);
    this.gizmo = new WaypointGizmo(viewer, this.partGroup, gizmoEvents);
  }

  /** The scene cloud drawn now (a finer level of detail replaces it: {@link refine}). */
  get cloud(): SceneCloud {
    return this.sceneCloud;
  }

  /** Draw the scene from a finer level of detail's PLY instead (same colours, same view). */
  refine(ply: ArrayBuffer): void {
    const finer = this.cloudOf(ply);
    this.hideCloud();
    this.sceneCloud.dispose();
    this.sceneCloud = finer;
    if (this.pointSizeMm !== null) finer.setPointSize(this.pointSizeMm);
    finer.setRegionOpacity(this.regionOpacity);
    this.showCloud();
    this.viewer.requestRender();
  }

  private showCloud(): void {
    this.viewer.staticLayer.scene.add(this.sceneCloud.rest);
    this.viewer.staticLayer.invalidate();
    this.viewer.detail.add(this.sceneCloud);
    this.viewer.scene.add(this.sceneCloud.region);
  }

  private hideCloud(): void {
    this.viewer.scene.remove(this.sceneCloud.region);
    this.viewer.staticLayer.scene.remove(this.sceneCloud.rest);
    this.viewer.staticLayer.invalidate();
    this.viewer.detail.remove(this.sceneCloud);
  }

  /**
   * Home view: the part and the whole trajectory, with at least {@link CONTEXT_RADIUS_M} of
   * the appliance around them, seen from the sensor's side (where the scan shows surfaces)
   * a little from above — turned and raised as little as will keep the gripper, at the
   * pose it starts in, off the part.
   */
  frameView(start?: Pose): void {
    const m = this.partGroup.matrix;
    const box = this.proxy.box.clone();
    for (const p of this.keyPositions) box.expandByPoint(p);
    const centre = box.getCenter(new THREE.Vector3());
    // The gripper's body reaches about 16 cm behind its fingertips.
    const radius = Math.max(CONTEXT_RADIUS_M, Math.max(0.12, box.getSize(new THREE.Vector3()).length() / 2) + 0.12);
    const target = centre.clone().applyMatrix4(m);
    const toSensor = target.clone().negate();
    toSensor.z = 0;
    if (toSensor.lengthSq() < 1e-6) toSensor.set(0, -1, 0);
    toSensor.normalize();
    const camera = this.viewer.camera.clone();
    const fov = (camera.fov * Math.PI) / 180;
    const distance = radius / Math.sin(Math.min(fov, 2 * Math.atan(Math.tan(fov / 2) * camera.aspect)) / 2);
    const part = corners(this.proxy.box, m);
    const around = corners(this.proxy.box.clone().expandByScalar(AROUND_PART_M), m);
    const gripper = start ? this.gripperCorners(start) : null;
    let best: { score: number; position: THREE.Vector3 } | null = null;
    for (const a of AZIMUTHS_DEG) {
      for (const e of ELEVATIONS_DEG) {
        const [az, el] = [(a * Math.PI) / 180, (e * Math.PI) / 180];
        const dir = toSensor.clone().applyAxisAngle(new THREE.Vector3(0, 0, 1), az).multiplyScalar(Math.cos(el));
        dir.z = Math.sin(el);
        const position = target.clone().addScaledVector(dir, distance);
        camera.position.copy(position);
        camera.up.set(0, 0, 1);
        camera.lookAt(target);
        camera.updateMatrixWorld(true);
        const g = gripper ? ndcRect(gripper, camera) : null;
        // The part hidden costs most, then the appliance right around it, then turning away.
        const hidden = g ? 4 * overlap(g, ndcRect(part, camera)) + 0.6 * overlap(g, ndcRect(around, camera)) : 0;
        const score = hidden + Math.abs(a) / 180 + Math.abs(e - 25) / 180;
        if (!best || score < best.score) best = { score, position };
      }
    }
    this.viewer.setHome(target, best!.position);
  }

  /** Where the view stands (see {@link Framing}), for checks. */
  framing(): Framing {
    const camera = this.viewer.camera;
    camera.updateMatrixWorld(true);
    const canvas = this.viewer.renderer.domElement.getBoundingClientRect();
    const toPage = (r: ScreenRect): ScreenRect => ({
      left: canvas.left + ((r.left + 1) / 2) * canvas.width,
      right: canvas.left + ((r.right + 1) / 2) * canvas.width,
      top: canvas.top + ((r.top + 1) / 2) * canvas.height,
      bottom: canvas.top + ((r.bottom + 1) / 2) * canvas.height,
    });
    const m = this.partGroup.matrix;
    const part = toPage(ndcRect(corners(this.proxy.box, m), camera));
    this.gripper.object.updateMatrixWorld(true);
    const gripper = toPage(ndcRect(corners(GripperModel.bounds, this.gripper.object.matrixWorld), camera));
    const centre = this.proxy.box.getCenter(new THREE.Vector3()).applyMatrix4(m);
    const xyz = this.cloud.rest.geometry.getAttribute("position") as THREE.BufferAttribute;
    const p = new THREE.Vector3();
    let near = 0;
    let seen = 0;
    for (let i = 0; i < xyz.count; i++) {
      p.fromBufferAttribute(xyz, i);
      if (p.distanceToSquared(centre) > CONTEXT_RADIUS_M ** 2) continue;
      near += 1;
      p.project(camera);
      if (Math.abs(p.x) <= 1 && Math.abs(p.y) <= 1 && p.z >= -1 && p.z <= 1) seen += 1;
    }
    return {
      canvas: { left: canvas.left, top: canvas.top, right: canvas.right, bottom: canvas.bottom },
      part,
      gripper,
      gripperOverPart: overlap(gripper, part),
      contextInView: near > 0 ? seen / near : 0,
    };
  }

  /** How the cloud is coloured (see {@link CloudColours}). */
  colours(): CloudColours {
    const c = this.cloud.colours;
    const head = this.cloud.head;
    let sum = 0;
    for (let i = 0; i < head; i++) {
      const [r, g, b] = [c[i * 3]!, c[i * 3 + 1]!, c[i * 3 + 2]!];
      const max = Math.max(r, g, b);
      sum += max > 0 ? (max - Math.min(r, g, b)) / max : 0;
    }
    return {
      restSaturation: head > 0 ? sum / head : 0,
      highlighted: this.cloud.highlightedCount,
      region: this.cloud.pointCount - head,
      points: this.cloud.pointCount,
    };
  }

  /** The corners (world) of the gripper's box at ``pose`` (part frame). */
  private gripperCorners(pose: Pose): THREE.Vector3[] {
    const p = toTrailPoint(pose);
    const local = new THREE.Matrix4().compose(p.position, p.quaternion, new THREE.Vector3(1, 1, 1));
    return corners(GripperModel.bounds, this.partGroup.matrixWorld.clone().multiply(local));
  }

  /**
   * Redraw the trail and recompute how the trajectory drives the joint. ``drive``: the poses
   * and times (0..1) that ``showAt`` is given along the trajectory (the edit bar's timeline);
   * by default the smooth samples, evenly in time.
   */
  setTrajectory(
    smooth: readonly Pose[],
    keys: readonly Pose[],
    selected: number | null,
    flagged: number | null = null,
    drive?: { poses: readonly Pose[]; times: readonly number[] },
  ): void {
    const samples = smooth.map(toTrailPoint);
    if (!this.framed) {
      this.keyPositions = keys.map((k) => toTrailPoint(k).position);
      this.framed = true;
      this.frameView(keys[selected ?? 0]);
    }
    this.trail.update(samples, keys.map(toTrailPoint), selected, flagged);
    const joint = this.proxy.joint;
    const driving = drive ? drive.poses.map(toTrailPoint) : samples;
    const n = driving.length;
    this.jointTimes = drive ? [...drive.times] : driving.map((_, j) => (n > 1 ? j / (n - 1) : 0));
    this.jointValues = joint ? driveJoint(joint, this.proxy.box, driving as DriveSample[]) : new Float64Array(n);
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
    this.regionOpacity = 1 - 0.85 * Math.min(1, this.proxy.travelled * 4);
    this.cloud.setRegionOpacity(this.regionOpacity);
    this.viewer.requestRender();
  }

  setPointSize(mm: number): void {
    this.pointSizeMm = mm;
    this.cloud.setPointSize(mm);
    this.viewer.staticLayer.invalidate();
    this.proxy.setPointSize(mm);
    this.viewer.requestRender();
  }

  /**
   * The waypoint marker (before the gripper) or the gripper under a pointer event. ``together``:
   * every waypoint whose marker is at the same place as the one hit (waypoints at one pose in
   * different states), in order, so that repeated clicks can go through them.
   */
  pick(
    event: { clientX: number; clientY: number },
  ): { kind: "waypoint"; index: number; together: number[] } | { kind: "gripper" } | null {
    const ray = this.viewer.rayAt(event);
    // Markers made since the last frame have no world matrix yet.
    this.partGroup.updateMatrixWorld(true);
    const marker = ray.intersectObjects(this.trail.markers, false)[0];
    if (marker) {
      const index = marker.object.userData.waypoint as number;
      const at = this.trail.markers[index]!.position;
      const together = this.trail.markers.flatMap((m, i) => (m.position.distanceTo(at) <= COINCIDENT_M ? [i] : []));
      return { kind: "waypoint", index, together };
    }
    return ray.intersectObjects(this.gripper.pickables, false).length > 0 ? { kind: "gripper" } : null;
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
    this.viewer.scene.remove(this.gizmo.controls.getHelper(), this.partGroup);
    this.hideCloud();
    this.sceneCloud.dispose();
  }
}
