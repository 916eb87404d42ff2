/**
 * The labelling view's scene cloud: every point in the PLY's order (so that the server's
 * per-point supervoxels and parts line up), coloured by what the labeller looks at —
 * the scan's colours, its supervoxels, the parts picked so far and the selection — and
 * picked under the pointer (a click, or a brush of a few pixels).
 */
import * as THREE from "three";
import { PART_COLOURS, SELECTION_COLOUR, supervoxelColour } from "./palette";
import { cloudMaterial, parsePly } from "./pointcloud";
import type { Viewer } from "./viewer";

export interface LabelStyle {
  /** Colour points by supervoxel (else the scan's own colours). */
  supervoxels: boolean;
  /** Part index (into PART_COLOURS) of each point, -1 for none. */
  partOf: Int32Array | null;
  /** Supervoxels picked now (drawn white). */
  selected: ReadonlySet<number>;
  /** Points within this height (metres) of the plane z = 0 are tinted (the support), or 0. */
  planeBand: number;
}

const PLANE_TINT: [number, number, number] = [64, 120, 200];

function rgbOf(hex: number): [number, number, number] {
  return [(hex >> 16) & 255, (hex >> 8) & 255, hex & 255];
}

/**
 * The colour of every point (Uint8 r, g, b) for ``style``: the selection over parts over
 * the plane band over the base (supervoxels or the scan). Pure, for tests.
 */
export function labelColours(
  base: ArrayLike<number>,
  z: ArrayLike<number>,
  labels: ArrayLike<number> | null,
  style: LabelStyle,
): Uint8Array {
  const n = z.length;
  const out = new Uint8Array(n * 3);
  const cache = new Map<number, [number, number, number]>();
  const parts = PART_COLOURS.map(rgbOf);
  const white = rgbOf(SELECTION_COLOUR);
  for (let i = 0; i < n; i++) {
    const label = labels ? (labels[i] ?? -1) : -1;
    let c: readonly number[];
    if (label >= 0 && style.selected.has(label)) c = white;
    else if (style.partOf && (style.partOf[i] ?? -1) >= 0) c = parts[(style.partOf[i] ?? 0) % parts.length]!;
    else if (style.supervoxels && label >= 0) {
      let sv = cache.get(label);
      if (!sv) cache.set(label, (sv = supervoxelColour(label)));
      c = sv;
    } else c = [base[i * 3] ?? 200, base[i * 3 + 1] ?? 200, base[i * 3 + 2] ?? 200];
    if (style.planeBand > 0 && Math.abs(z[i] ?? 1) < style.planeBand && !(label >= 0 && style.selected.has(label))) {
      c = [(c[0]! + PLANE_TINT[0]) / 2, (c[1]! + PLANE_TINT[1]) / 2, (c[2]! + PLANE_TINT[2]) / 2];
    }
    out[i * 3] = c[0]!;
    out[i * 3 + 1] = c[1]!;
    out[i * 3 + 2] = c[2]!;
  }
  return out;
}

export class LabelCloud {
  readonly points: THREE.Points;
  readonly geometry: THREE.BufferGeometry;
  private readonly base: Uint8Array;
  private readonly z: Float32Array;
  private readonly material: THREE.PointsMaterial;

  constructor(
    ply: ArrayBuffer,
    /** The supervoxel of each point (the labels route), or null before segmentation. */
    readonly labels: Int32Array | null,
  ) {
    this.geometry = parsePly(ply);
    const colour = this.geometry.getAttribute("color") as THREE.BufferAttribute;
    this.base = new Uint8Array(colour.array as ArrayLike<number>);
    const position = this.geometry.getAttribute("position") as THREE.BufferAttribute;
    this.z = new Float32Array(position.count);
    for (let i = 0; i < position.count; i++) this.z[i] = position.getZ(i);
    this.geometry.computeBoundingBox();
    this.geometry.computeBoundingSphere();
    this.material = cloudMaterial();
    this.points = new THREE.Points(this.geometry, this.material);
    if (labels && labels.length !== position.count) {
      throw new Error(`${labels.length} supervoxel labels for ${position.count} points`);
    }
  }

  get count(): number {
    return this.z.length;
  }

  restyle(style: LabelStyle): void {
    const colour = this.geometry.getAttribute("color") as THREE.BufferAttribute;
    (colour.array as Uint8Array).set(labelColours(this.base, this.z, this.labels, style));
    colour.needsUpdate = true;
  }

  setPointSize(mm: number): void {
    this.material.size = mm / 1000;
  }

  position(i: number, out = new THREE.Vector3()): THREE.Vector3 {
    return out.fromBufferAttribute(this.geometry.getAttribute("position") as THREE.BufferAttribute, i);
  }

  /** The point under a pointer event (nearest to the camera), or null. */
  pick(viewer: Viewer, event: { clientX: number; clientY: number }): number | null {
    const ray = viewer.rayAt(event);
    const distance = viewer.camera.position.distanceTo(viewer.orbit.target);
    ray.params.Points = { threshold: Math.max(0.002, distance * 0.006) };
    const hits = ray.intersectObject(this.points, false);
    return hits[0]?.index ?? null;
  }

  /** Points whose screen position lies within ``radiusPx`` of a pointer event (the brush),
   * in front of the camera. */
  within(viewer: Viewer, event: { clientX: number; clientY: number }, radiusPx: number): number[] {
    const rect = viewer.renderer.domElement.getBoundingClientRect();
    const m = new THREE.Matrix4().multiplyMatrices(viewer.camera.projectionMatrix, viewer.camera.matrixWorldInverse);
    const e = m.elements;
    const pos = (this.geometry.getAttribute("position") as THREE.BufferAttribute).array as Float32Array;
    const out: number[] = [];
    const r2 = radiusPx * radiusPx;
    const sx = rect.width / 2;
    const sy = rect.height / 2;
    const cx = event.clientX - rect.left;
    const cy = event.clientY - rect.top;
    for (let i = 0, n = this.count; i < n; i++) {
      const x = pos[i * 3]!;
      const y = pos[i * 3 + 1]!;
      const z = pos[i * 3 + 2]!;
      const w = e[3]! * x + e[7]! * y + e[11]! * z + e[15]!;
      if (w <= 0) continue;
      const px = ((e[0]! * x + e[4]! * y + e[8]! * z + e[12]!) / w + 1) * sx;
      const py = (1 - (e[1]! * x + e[5]! * y + e[9]! * z + e[13]!) / w) * sy;
      const dx = px - cx;
      const dy = py - cy;
      if (dx * dx + dy * dy <= r2) out.push(i);
    }
    return out;
  }

  dispose(): void {
    this.geometry.dispose();
    this.material.dispose();
  }
}
