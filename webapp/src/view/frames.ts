/** Part frames in 3D: the frame's matrix, and its axes drawn where it sits in the world. */
import * as THREE from "three";

export interface PartFrame {
  origin: readonly number[];
  rotation: readonly (readonly number[])[]; // columns = part axes in the world
}

/** The part-to-world matrix of a frame (origin (3,) metres, rotation (3, 3)). */
export function frameMatrix(frame: PartFrame): THREE.Matrix4 {
  const R = frame.rotation;
  const o = frame.origin;
  const r = (i: number, j: number): number => R[i]?.[j] ?? (i === j ? 1 : 0);
  return new THREE.Matrix4().set(
    r(0, 0), r(0, 1), r(0, 2), o[0] ?? 0,
    r(1, 0), r(1, 1), r(1, 2), o[1] ?? 0,
    r(2, 0), r(2, 1), r(2, 2), o[2] ?? 0,
    0, 0, 0, 1,
  );
}

/** A part frame's axes (x red, y green, z blue, as everywhere), ``length`` metres. */
export class FrameAxes {
  readonly object = new THREE.Group();

  constructor(frame: PartFrame, length = 0.08) {
    this.object.matrixAutoUpdate = false;
    this.object.matrix.copy(frameMatrix(frame));
    const axes = new THREE.AxesHelper(length);
    const material = axes.material as THREE.LineBasicMaterial;
    material.depthTest = false;
    material.transparent = true;
    axes.renderOrder = 4;
    this.object.add(axes);
    for (const [dir, colour] of [
      [new THREE.Vector3(1, 0, 0), 0xff5a5f],
      [new THREE.Vector3(0, 1, 0), 0x5ee38a],
      [new THREE.Vector3(0, 0, 1), 0x5aa0ff],
    ] as const) {
      const arrow = new THREE.ArrowHelper(dir, new THREE.Vector3(), length, colour, length * 0.22, length * 0.12);
      arrow.renderOrder = 4;
      this.object.add(arrow);
    }
    this.object.updateMatrixWorld(true);
  }

  dispose(): void {
    this.object.traverse((o) => {
      if (o instanceof THREE.Line || o instanceof THREE.Mesh) {
        o.geometry.dispose();
        (o.material as THREE.Material).dispose();
      }
    });
  }
}
