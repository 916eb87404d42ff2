/**
 * The waypoint gizmo: three.js TransformControls on a stand-in object in the part frame.
 * Arrows move the waypoint (world axes), rings turn it (about the gripper's own axes).
 */
import * as THREE from "three";
import { TransformControls } from "three/examples/jsm/controls/TransformControls.js";
import type { ScreenPoint, Viewer } from "./viewer";

export type GizmoMode = "translate" | "rotate";
export type GizmoAxis = "x" | "y" | "z";

export interface GizmoEvents {
  begin(): void;
  change(position: THREE.Vector3, quaternion: THREE.Quaternion): void;
  end(): void;
}

const SIZE = 0.9;
/** Where along a translate arrow (in gizmo units, the arrow ends at 0.5) to aim. */
const AIM_ALONG = 0.3;
const AXES: Record<GizmoAxis, THREE.Vector3> = {
  x: new THREE.Vector3(1, 0, 0),
  y: new THREE.Vector3(0, 1, 0),
  z: new THREE.Vector3(0, 0, 1),
};

export class WaypointGizmo {
  readonly controls: TransformControls;
  readonly target = new THREE.Object3D();
  private attachedTo: number | null = null;
  private disabled = false;

  constructor(
    private readonly viewer: Viewer,
    parent: THREE.Object3D,
    events: GizmoEvents,
  ) {
    parent.add(this.target);
    this.controls = new TransformControls(viewer.camera, viewer.renderer.domElement);
    this.controls.setSize(SIZE);
    this.controls.setSpace("world");
    viewer.scene.add(this.controls.getHelper());
    this.controls.addEventListener("dragging-changed", (e) => {
      viewer.orbit.enabled = !e.value;
    });
    this.controls.addEventListener("mouseDown", () => events.begin());
    this.controls.addEventListener("objectChange", () => {
      events.change(this.target.position.clone(), this.target.quaternion.clone());
    });
    this.controls.addEventListener("mouseUp", () => events.end());
    this.controls.addEventListener("change", () => viewer.requestRender());
  }

  get mode(): GizmoMode {
    return this.controls.mode === "rotate" ? "rotate" : "translate";
  }

  get dragging(): boolean {
    return this.controls.dragging;
  }

  /** True while the pointer is over a handle (a press there drags the gizmo). */
  get hovered(): boolean {
    return this.controls.axis !== null;
  }

  get index(): number | null {
    return this.attachedTo;
  }

  setMode(mode: GizmoMode): void {
    this.controls.setMode(mode);
    this.controls.setSpace(mode === "rotate" ? "local" : "world");
    this.viewer.requestRender();
  }

  setEnabled(enabled: boolean): void {
    this.disabled = !enabled;
    this.controls.enabled = enabled;
    if (!enabled) this.detach();
  }

  /** Show the gizmo on waypoint `index` at its pose (part frame); null hides it. */
  show(index: number | null, position?: THREE.Vector3, quaternion?: THREE.Quaternion): void {
    if (index === null || this.disabled || !position || !quaternion) {
      this.detach();
      return;
    }
    if (!this.controls.dragging) {
      this.target.position.copy(position);
      this.target.quaternion.copy(quaternion);
      this.target.updateMatrixWorld();
    }
    if (this.attachedTo !== index || this.controls.object !== this.target) this.controls.attach(this.target);
    this.attachedTo = index;
    this.viewer.requestRender();
  }

  /**
   * Put the gizmo at ``position`` (part frame) even while it is dragged: where the workspace
   * stopped the waypoint, the handle stays on it instead of following the pointer.
   */
  snap(position: THREE.Vector3): void {
    if (this.target.position.equals(position)) return;
    this.target.position.copy(position);
    this.target.updateMatrixWorld();
    this.viewer.requestRender();
  }

  /** The gizmo's position in the world (its handles' centre). */
  worldPosition(): THREE.Vector3 {
    return this.target.getWorldPosition(new THREE.Vector3());
  }

  /** A point ~60 % along the translate arrow of `axis`, in page CSS pixels. */
  screenOfAxis(axis: GizmoAxis): ScreenPoint | null {
    if (this.attachedTo === null || this.controls.mode !== "translate") return null;
    const origin = this.target.getWorldPosition(new THREE.Vector3());
    const eye = this.viewer.camera.position.clone().sub(origin).normalize();
    const dir = AXES[axis];
    if (Math.abs(dir.dot(eye)) > 0.99) return null; // the control hides it
    return this.viewer.screenOf(origin.addScaledVector(dir, AIM_ALONG * this.handleScale(origin)));
  }

  /** Whether a press along `ray` would grab a handle (TransformControls' invisible pickers). */
  hitsHandle(ray: THREE.Raycaster): boolean {
    if (this.attachedTo === null) return false;
    const inner = this.controls as unknown as { _gizmo?: { picker?: Record<string, THREE.Object3D> } };
    const picker = inner._gizmo?.picker?.[this.controls.mode];
    if (!picker) return false;
    this.controls.getHelper().updateMatrixWorld(true);
    return ray.intersectObject(picker, true).length > 0;
  }

  /** World size of one gizmo unit at `origin`, as TransformControls scales its handles. */
  private handleScale(origin: THREE.Vector3): number {
    const camera = this.viewer.camera;
    const factor =
      origin.distanceTo(camera.position) * Math.min((1.9 * Math.tan((Math.PI * camera.fov) / 360)) / camera.zoom, 7);
    return (factor * SIZE) / 4;
  }

  private detach(): void {
    if (this.controls.object) this.controls.detach();
    this.attachedTo = null;
    this.viewer.requestRender();
  }
}
