/**
 * A PR2-like two-finger gripper. Its frame is the waypoint's: the origin is the point between
 * the fingertips, +z the approach direction (fingers point along +z), x the closing axis.
 */
import * as THREE from "three";
import { GRIPPER_COLOURS, type GripperState } from "./palette";

/** Finger gap (metres) per state. */
const GAP: Record<GripperState, number> = { open: 0.08, closed: 0.004, holding: 0.03 };
const FINGER = { thick: 0.012, wide: 0.022, long: 0.055 };
const TWEEN_PER_MS = 0.0006; // metres of gap per millisecond

export class GripperModel {
  readonly object = new THREE.Group();
  /** Meshes to raycast against for a click on the gripper. */
  readonly pickables: THREE.Mesh[] = [];
  private readonly fingers: [THREE.Group, THREE.Group];
  private readonly padMaterial: THREE.MeshStandardMaterial;
  private gap = GAP.open;
  private targetGap = GAP.open;
  private lastTick = 0;
  state: GripperState = "open";

  constructor() {
    const body = new THREE.MeshStandardMaterial({ color: 0x3a4150, metalness: 0.35, roughness: 0.5 });
    const light = new THREE.MeshStandardMaterial({ color: 0xc9ced8, metalness: 0.2, roughness: 0.45 });
    this.padMaterial = new THREE.MeshStandardMaterial({ color: GRIPPER_COLOURS.open, roughness: 0.6 });

    const wrist = new THREE.Mesh(new THREE.CylinderGeometry(0.022, 0.022, 0.05, 24), body);
    wrist.rotation.x = Math.PI / 2;
    wrist.position.z = -0.14;
    const palm = new THREE.Mesh(new THREE.BoxGeometry(0.11, 0.045, 0.05), light);
    palm.position.z = -0.09;
    const rail = new THREE.Mesh(new THREE.BoxGeometry(0.115, 0.03, 0.012), body);
    rail.position.z = -0.062;
    this.object.add(wrist, palm, rail);
    this.pickables.push(wrist, palm, rail);

    const makeFinger = (side: 1 | -1): THREE.Group => {
      const finger = new THREE.Group();
      const link = new THREE.Mesh(new THREE.BoxGeometry(FINGER.thick, FINGER.wide, FINGER.long), light);
      link.position.set((side * FINGER.thick) / 2, 0, -FINGER.long / 2 - 0.004);
      const pad = new THREE.Mesh(new THREE.BoxGeometry(0.004, FINGER.wide * 0.9, 0.022), this.padMaterial);
      pad.position.set(-side * 0.001, 0, -0.013);
      const tip = new THREE.Mesh(new THREE.BoxGeometry(FINGER.thick, FINGER.wide, 0.008), body);
      tip.position.set((side * FINGER.thick) / 2, 0, 0);
      finger.add(link, pad, tip);
      this.pickables.push(link, pad, tip);
      return finger;
    };
    this.fingers = [makeFinger(1), makeFinger(-1)];
    this.object.add(...this.fingers);
    this.placeFingers();
    for (const mesh of this.pickables) mesh.userData.gripper = true;
  }

  /** Show `state`; the fingers move there over a few frames (see `tick`). */
  setState(state: GripperState, immediate = false): void {
    this.state = state;
    this.targetGap = GAP[state];
    this.padMaterial.color.setHex(GRIPPER_COLOURS[state]);
    if (immediate) {
      this.gap = this.targetGap;
      this.placeFingers();
    }
  }

  /** Advance the finger tween; true while still moving. */
  tick(now: number): boolean {
    const dt = this.lastTick === 0 ? 16 : Math.min(64, now - this.lastTick);
    this.lastTick = now;
    const delta = this.targetGap - this.gap;
    if (Math.abs(delta) < 1e-5) {
      this.lastTick = 0;
      return false;
    }
    const step = TWEEN_PER_MS * dt;
    this.gap = Math.abs(delta) <= step ? this.targetGap : this.gap + Math.sign(delta) * step;
    this.placeFingers();
    return true;
  }

  setPose(position: THREE.Vector3, quaternion: THREE.Quaternion): void {
    this.object.position.copy(position);
    this.object.quaternion.copy(quaternion);
  }

  /** The gripper's box in its own frame (fingers open): what it can hide of the scene. */
  static readonly bounds = new THREE.Box3(new THREE.Vector3(-0.065, -0.025, -0.165), new THREE.Vector3(0.065, 0.025, 0.004));

  /** Points on the body (gripper frame) that a click can aim at: palm, rail, wrist, fingers. */
  static readonly aimPoints: readonly THREE.Vector3[] = [
    [0.035, -0.09], [-0.035, -0.09], [0, -0.09], [0.045, -0.1], [-0.045, -0.1], [0.05, -0.062], [-0.05, -0.062],
    [0, -0.145], [0, -0.155], [0.046, -0.035], [-0.046, -0.035],
  ].flatMap(([x, z]) => [new THREE.Vector3(x, 0.015, z), new THREE.Vector3(x, -0.015, z)]);

  private placeFingers(): void {
    this.fingers[0].position.x = this.gap / 2;
    this.fingers[1].position.x = -this.gap / 2;
  }
}
