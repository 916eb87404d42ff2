/**
 * Many trajectories of one task over its part, in the part frame: each a line coloured by
 * its DTW-MT to the consensus, the consensus itself a bold tube, the selected one brighter.
 * Takes smoothed poses; knows nothing of the data behind them.
 */
import * as THREE from "three";
import type { Pose } from "./taskScene";
import { toTrailPoint } from "./taskScene";

export interface OverlayTrajectory {
  id: number;
  /** the smooth trajectory (part frame) */
  poses: readonly Pose[];
  colour: number;
  bold: boolean;
  /** drawn faint (e.g. a rejected demonstration) */
  faint?: boolean;
}

const TUBE_RADIUS_M = 0.0022;

export class TrajectoryOverlay {
  readonly object = new THREE.Group();
  private readonly items = new Map<number, THREE.Object3D>();

  set(trajectories: readonly OverlayTrajectory[], selected: number | null): void {
    this.clear();
    for (const t of trajectories) {
      const points = t.poses.map((p) => toTrailPoint(p).position);
      if (points.length < 2) continue;
      const emphasis = t.id === selected;
      let item: THREE.Object3D;
      if (t.bold) {
        const path = new THREE.CurvePath<THREE.Vector3>();
        for (let k = 1; k < points.length; k++) path.add(new THREE.LineCurve3(points[k - 1]!, points[k]!));
        const geometry = new THREE.TubeGeometry(path, Math.min(600, points.length * 2), TUBE_RADIUS_M * (emphasis ? 1.4 : 1), 8, false);
        item = new THREE.Mesh(geometry, new THREE.MeshBasicMaterial({ color: t.colour, depthTest: false, transparent: true, opacity: 0.95 }));
      } else {
        const geometry = new THREE.BufferGeometry().setFromPoints(points);
        const opacity = t.faint ? 0.25 : emphasis ? 1 : 0.7;
        item = new THREE.Line(geometry, new THREE.LineBasicMaterial({ color: t.colour, transparent: true, opacity, depthTest: false }));
      }
      item.renderOrder = emphasis ? 6 : t.bold ? 5 : 4;
      item.userData.trajectory = t.id;
      this.items.set(t.id, item);
      this.object.add(item);
    }
  }

  get size(): number {
    return this.items.size;
  }

  clear(): void {
    for (const item of this.items.values()) {
      this.object.remove(item);
      if (item instanceof THREE.Mesh || item instanceof THREE.Line) {
        item.geometry.dispose();
        (item.material as THREE.Material).dispose();
      }
    }
    this.items.clear();
  }
}
