/**
 * The labelling page's 3D stage: the scene cloud (LabelCloud) in the shared Viewer, the
 * support plane as a grid at z = 0, the selected part's frame axes, and the pointer: a
 * click adds the supervoxel under it, Shift+click removes it, dragging with B held
 * brushes; in "pick the floor" mode clicks collect points instead.
 */
import * as THREE from "three";
import type { SceneLabels } from "../api/admin";
import { FrameAxes, type PartFrame } from "../view/frames";
import { LabelCloud, type LabelStyle } from "../view/labelCloud";
import type { ScreenPoint, Viewer } from "../view/viewer";
import type { SupervoxelInfo } from "./hooks";

const CLICK_PX = 5;
const BRUSH_PX = 14;

export interface StageEvents {
  /** a supervoxel clicked or brushed: add (or remove with Shift) */
  pick(supervoxels: number[], remove: boolean): void;
  /** a point clicked in "pick the floor" mode (world frame) */
  floorPoint(point: THREE.Vector3): void;
}

export class LabelStage {
  cloud: LabelCloud | null = null;
  floorMode = false;
  private labels: Int32Array | null = null;
  private grid: THREE.GridHelper | null = null;
  private axes: FrameAxes | null = null;
  private brushing = false;
  private brushKey = false;
  private readonly cleanups: (() => void)[] = [];

  constructor(
    readonly viewer: Viewer,
    private readonly events: StageEvents,
  ) {
    this.bindPointer();
    this.bindKeys();
  }

  /** Show a scene: the PLY at some level of detail and its labels (same points, same order). */
  setScene(ply: ArrayBuffer, labels: SceneLabels, home: { sensor: readonly number[] | null }): void {
    this.cloud?.dispose();
    if (this.cloud) this.viewer.scene.remove(this.cloud.points);
    this.labels = labels.supervoxels ? Int32Array.from(labels.supervoxels) : null;
    this.cloud = new LabelCloud(ply, this.labels);
    this.viewer.scene.add(this.cloud.points);
    const box = this.cloud.geometry.boundingBox ?? new THREE.Box3();
    if (this.grid) this.viewer.scene.remove(this.grid);
    const size = Math.max(0.5, box.getSize(new THREE.Vector3()).length());
    this.grid = new THREE.GridHelper(size, Math.round(size / 0.05), 0x4c8dff, 0x2b3240);
    this.grid.rotation.x = Math.PI / 2; // the world is z up
    this.grid.position.set(...(box.getCenter(new THREE.Vector3()).setZ(0).toArray() as [number, number, number]));
    (this.grid.material as THREE.Material).transparent = true;
    (this.grid.material as THREE.Material).opacity = 0.35;
    this.viewer.scene.add(this.grid);
    const centre = box.getCenter(new THREE.Vector3());
    const radius = Math.max(0.2, box.getSize(new THREE.Vector3()).length() / 2);
    const from = home.sensor ? new THREE.Vector3(...(home.sensor as [number, number, number])) : centre.clone().add(new THREE.Vector3(0, -1, 0.6));
    const dir = from.clone().sub(centre);
    if (dir.lengthSq() < 1e-6) dir.set(0, -1, 0.6);
    dir.normalize();
    const distance = radius / Math.sin((this.viewer.camera.fov * Math.PI) / 360);
    this.viewer.setHome(centre, centre.clone().addScaledVector(dir, distance));
  }

  restyle(style: LabelStyle): void {
    this.cloud?.restyle(style);
    this.viewer.requestRender();
  }

  showFrame(frame: PartFrame | null): void {
    if (this.axes) {
      this.viewer.scene.remove(this.axes.object);
      this.axes.dispose();
      this.axes = null;
    }
    if (frame) {
      this.axes = new FrameAxes(frame);
      this.viewer.scene.add(this.axes.object);
    }
    this.viewer.requestRender();
  }

  setPointSize(mm: number): void {
    this.cloud?.setPointSize(mm);
    this.viewer.requestRender();
  }

  /** Each supervoxel's points at this level of detail, centroid and place on the screen. */
  supervoxels(): SupervoxelInfo[] {
    const cloud = this.cloud;
    const labels = this.labels;
    if (!cloud || !labels) return [];
    const sums = new Map<number, [number, number, number, number]>();
    const p = new THREE.Vector3();
    for (let i = 0; i < labels.length; i++) {
      const id = labels[i]!;
      cloud.position(i, p);
      const s = sums.get(id) ?? [0, 0, 0, 0];
      s[0] += p.x;
      s[1] += p.y;
      s[2] += p.z;
      s[3] += 1;
      sums.set(id, s);
    }
    return [...sums.entries()].map(([id, [x, y, z, n]]) => {
      const centroid: [number, number, number] = [x / n, y / n, z / n];
      return { id, points: n, centroid, screen: this.viewer.screenOf(new THREE.Vector3(...centroid)) };
    });
  }

  screenOfPoint(index: number): ScreenPoint | null {
    if (!this.cloud || index < 0 || index >= this.cloud.count) return null;
    return this.viewer.screenOf(this.cloud.position(index));
  }

  dispose(): void {
    for (const c of this.cleanups.splice(0)) c();
    this.axes?.dispose();
    this.cloud?.dispose();
    this.viewer.dispose();
  }

  private supervoxelsAt(indices: number[]): number[] {
    if (!this.labels) return [];
    const out = new Set<number>();
    for (const i of indices) {
      const id = this.labels[i];
      if (id !== undefined && id >= 0) out.add(id);
    }
    return [...out];
  }

  private bindPointer(): void {
    const canvas = this.viewer.renderer.domElement;
    let down: { x: number; y: number; shift: boolean } | null = null;
    const onDown = (e: PointerEvent): void => {
      if (e.button !== 0) return;
      down = { x: e.clientX, y: e.clientY, shift: e.shiftKey };
      if (this.brushKey && this.cloud && !this.floorMode) {
        this.brushing = true;
        this.viewer.orbit.enabled = false;
        this.brush(e);
      }
    };
    const onMove = (e: PointerEvent): void => {
      if (this.brushing && e.buttons & 1) this.brush(e);
    };
    const onUp = (e: PointerEvent): void => {
      const d = down;
      down = null;
      if (this.brushing) {
        this.brushing = false;
        this.viewer.orbit.enabled = true;
        return;
      }
      if (!d || !this.cloud || Math.hypot(e.clientX - d.x, e.clientY - d.y) > CLICK_PX) return;
      const hit = this.cloud.pick(this.viewer, e);
      if (hit === null) return;
      if (this.floorMode) {
        this.events.floorPoint(this.cloud.position(hit));
        return;
      }
      const ids = this.supervoxelsAt([hit]);
      if (ids.length) this.events.pick(ids, d.shift || e.shiftKey);
    };
    const handlers = { pointerdown: onDown, pointermove: onMove, pointerup: onUp } as const;
    for (const [type, fn] of Object.entries(handlers)) canvas.addEventListener(type, fn as EventListener);
    this.cleanups.push(() => {
      for (const [type, fn] of Object.entries(handlers)) canvas.removeEventListener(type, fn as EventListener);
    });
  }

  private brush(e: PointerEvent): void {
    if (!this.cloud) return;
    const ids = this.supervoxelsAt(this.cloud.within(this.viewer, e, BRUSH_PX));
    if (ids.length) this.events.pick(ids, e.shiftKey);
  }

  private bindKeys(): void {
    const down = (e: KeyboardEvent): void => {
      if (e.key === "b" || e.key === "B") {
        if ((e.target as HTMLElement | null)?.closest("input, textarea, select")) return;
        this.brushKey = true;
        this.viewer.renderer.domElement.classList.add("brush");
      }
    };
    const up = (e: KeyboardEvent): void => {
      if (e.key === "b" || e.key === "B") {
        this.brushKey = false;
        this.viewer.renderer.domElement.classList.remove("brush");
      }
    };
    window.addEventListener("keydown", down);
    window.addEventListener("keyup", up);
    this.cleanups.push(() => {
      window.removeEventListener("keydown", down);
      window.removeEventListener("keyup", up);
    });
  }
}
