/**
 * The ghost trail: the whole smoothed trajectory as a faint line coloured by gripper state,
 * a marker at every waypoint (the selected one larger) and a short tick for its approach axis.
 */
import * as THREE from "three";
import { GRIPPER_COLOURS, type GripperState } from "./palette";

export interface TrailPoint {
  position: THREE.Vector3;
  quaternion: THREE.Quaternion;
  gripper: GripperState;
}

const MARKER_RADIUS = 0.006;
/** The ring around a waypoint the server refused. */
const FLAG_COLOUR = 0xff6b6e;
const TICK_LENGTH = 0.03;

export class GhostTrail {
  readonly object = new THREE.Group();
  /** Waypoint markers, index = waypoint index (for picking in 3D). */
  markers: THREE.Mesh[] = [];
  private readonly markerGeometry = new THREE.SphereGeometry(MARKER_RADIUS, 16, 12);
  private readonly materials = new Map<GripperState, THREE.MeshBasicMaterial>();
  private readonly flagMaterial = new THREE.MeshBasicMaterial({ color: FLAG_COLOUR, wireframe: true, depthTest: false });
  private flag: THREE.Mesh | null = null;
  private line: THREE.Line | null = null;
  private ticks: THREE.LineSegments | null = null;

  constructor() {
    for (const state of Object.keys(GRIPPER_COLOURS) as GripperState[]) {
      this.materials.set(state, new THREE.MeshBasicMaterial({ color: GRIPPER_COLOURS[state] }));
    }
  }

  /** Redraw from the dense samples and the waypoints; ``flagged`` gets a warning ring. */
  update(samples: readonly TrailPoint[], waypoints: readonly TrailPoint[], selected: number | null, flagged: number | null = null): void {
    this.clear();
    const colour = new THREE.Color();
    const xyz = new Float32Array(samples.length * 3);
    const rgb = new Float32Array(samples.length * 3);
    samples.forEach((s, i) => {
      s.position.toArray(xyz, i * 3);
      colour.setHex(GRIPPER_COLOURS[s.gripper]).toArray(rgb, i * 3);
    });
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(xyz, 3));
    geometry.setAttribute("color", new THREE.BufferAttribute(rgb, 3));
    this.line = new THREE.Line(
      geometry,
      new THREE.LineBasicMaterial({ vertexColors: true, transparent: true, opacity: 0.55, depthTest: false }),
    );
    this.line.renderOrder = 2;
    this.object.add(this.line);

    const tickXyz = new Float32Array(waypoints.length * 6);
    const forward = new THREE.Vector3();
    waypoints.forEach((w, i) => {
      const marker = new THREE.Mesh(this.markerGeometry, this.materials.get(w.gripper));
      marker.position.copy(w.position);
      marker.scale.setScalar(i === selected ? 1.7 : 1);
      marker.userData.waypoint = i;
      marker.renderOrder = 3;
      this.markers.push(marker);
      this.object.add(marker);
      if (i === flagged) {
        const ring = new THREE.Mesh(this.markerGeometry, this.flagMaterial);
        ring.position.copy(w.position);
        ring.scale.setScalar(2.6);
        ring.renderOrder = 3;
        this.flag = ring;
        this.object.add(ring);
      }
      forward.set(0, 0, -TICK_LENGTH).applyQuaternion(w.quaternion).add(w.position);
      w.position.toArray(tickXyz, i * 6);
      forward.toArray(tickXyz, i * 6 + 3);
    });
    const tickGeometry = new THREE.BufferGeometry();
    tickGeometry.setAttribute("position", new THREE.BufferAttribute(tickXyz, 3));
    this.ticks = new THREE.LineSegments(
      tickGeometry,
      new THREE.LineBasicMaterial({ color: 0xe6e9ef, transparent: true, opacity: 0.35 }),
    );
    this.object.add(this.ticks);
  }

  private clear(): void {
    if (this.flag) this.object.remove(this.flag);
    this.flag = null;
    for (const m of this.markers) this.object.remove(m);
    this.markers = [];
    for (const obj of [this.line, this.ticks]) {
      if (!obj) continue;
      this.object.remove(obj);
      obj.geometry.dispose();
      (obj.material as THREE.Material).dispose();
    }
    this.line = null;
    this.ticks = null;
  }
}
