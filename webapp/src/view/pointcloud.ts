/** The scene point cloud: PLY bytes → coloured points, with the target part's region apart. */
import * as THREE from "three";
import { PLYLoader } from "three/examples/jsm/loaders/PLYLoader.js";
import { evenOrder } from "./evenOrder";
import { PART_HIGHLIGHT } from "./palette";

export const DEFAULT_POINT_SIZE_MM = 4;

/** Positions (Float32) and colours (Uint8, normalized) of a binary PLY. */
export function parsePly(buffer: ArrayBuffer): THREE.BufferGeometry {
  const parsed = new PLYLoader().parse(buffer);
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", parsed.getAttribute("position"));
  const colour = parsed.getAttribute("color") as THREE.BufferAttribute | undefined;
  const n = parsed.getAttribute("position").count;
  if (colour && colour.array instanceof Uint8Array && colour.normalized) {
    geometry.setAttribute("color", colour); // PLYLoader keeps uchar colours as they are
  } else {
    const rgb = new Uint8Array(n * 3);
    if (colour) {
      const src = colour.array;
      for (let i = 0; i < rgb.length; i++) rgb[i] = Math.round(Math.min(1, Math.max(0, src[i] ?? 0)) * 255);
    } else {
      rgb.fill(200);
    }
    geometry.setAttribute("color", new THREE.BufferAttribute(rgb, 3, true));
  }
  return geometry;
}

let disc: THREE.Texture | null = null;

/** A round sprite, so that points read as dots rather than squares. */
export function discTexture(): THREE.Texture {
  if (disc) return disc;
  const size = 64;
  const canvas = document.createElement("canvas");
  canvas.width = canvas.height = size;
  const ctx = canvas.getContext("2d");
  if (ctx) {
    ctx.fillStyle = "#fff";
    ctx.beginPath();
    ctx.arc(size / 2, size / 2, size / 2 - 1, 0, Math.PI * 2);
    ctx.fill();
  }
  disc = new THREE.CanvasTexture(canvas);
  disc.colorSpace = THREE.SRGBColorSpace;
  return disc;
}

/** How much of a scan colour's saturation the editor keeps: the appliance in quiet tones. */
export const NEUTRAL_SATURATION = 0.2;

/** Neutral tones keep the brightness order but lift the darkest off the dark background. */
const LIGHTEST = 235;
const DARKEST = 72;

/**
 * A scan colour in neutral tones (sRGB bytes): its luminance mapped to DARKEST..LIGHTEST
 * (a black appliance stays visible on the dark background), with
 * {@link NEUTRAL_SATURATION} of its colour, so that shapes, light and dark parts still read
 * but nothing competes with the highlighted part and the gripper's state colours.
 */
export function neutralColour(r: number, g: number, b: number, out: Uint8Array, at: number): void {
  const y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
  const lifted = DARKEST + ((LIGHTEST - DARKEST) * y) / 255;
  const tone = (c: number): number => Math.round(Math.min(255, Math.max(0, lifted + NEUTRAL_SATURATION * (c - y))));
  out[at] = tone(r);
  out[at + 1] = tone(g);
  out[at + 2] = tone(b);
}

/** A scan colour as the highlight colour ``hex``, shaded by the point's own brightness. */
export function highlightColour(hex: number, r: number, g: number, b: number, out: Uint8Array, at: number): void {
  const shade = 0.6 + 0.4 * ((0.2126 * r + 0.7152 * g + 0.0722 * b) / 255);
  out[at] = Math.round(((hex >> 16) & 255) * shade);
  out[at + 1] = Math.round(((hex >> 8) & 255) * shade);
  out[at + 2] = Math.round((hex & 255) * shade);
}

/** The material of a scene cloud: round dots of ``sizeMm``, coloured per point. */
export function cloudMaterial(sizeMm = DEFAULT_POINT_SIZE_MM): THREE.PointsMaterial {
  return new THREE.PointsMaterial({
    size: sizeMm / 1000,
    sizeAttenuation: true,
    vertexColors: true,
    map: discTexture(),
    alphaTest: 0.5,
  });
}

/**
 * The scene as two draws over one reordered buffer: everything else, and the points inside
 * `region` (the target part at rest), which can be dimmed while the part proxy moves away.
 * Colours are neutral ({@link neutralColour}); points for which `highlight` holds (the
 * target part's own) are in `highlightHex`.
 */
export class SceneCloud {
  readonly material: THREE.PointsMaterial;
  private readonly regionMaterial: THREE.PointsMaterial;
  /** Everything but the part's region: static, for the viewer's static layer. */
  readonly rest: THREE.Points;
  /** The part's rest-pose points: dimmed while the proxy moves, so drawn every frame. */
  readonly region: THREE.Points;

  /** The drawn colours (sRGB bytes, N × 3), in the draw order: [0, head) the rest. */
  readonly colours: Uint8Array;
  /** Points drawn in the highlight colour (the target part's own). */
  readonly highlightedCount: number;

  /** Points in the part's region: [head, n) of the shared buffer; the rest is [0, head). */
  readonly head: number;
  private readonly total: number;
  private fraction = 1;

  constructor(
    geometry: THREE.BufferGeometry,
    inRegion: (p: THREE.Vector3) => boolean,
    highlight: (p: THREE.Vector3) => boolean = () => false,
    highlightHex = PART_HIGHLIGHT,
  ) {
    const pos = geometry.getAttribute("position") as THREE.BufferAttribute;
    const col = geometry.getAttribute("color") as THREE.BufferAttribute;
    const n = pos.count;
    const restIndices: number[] = [];
    const regionIndices: number[] = [];
    const highlighted = new Uint8Array(n);
    const p = new THREE.Vector3();
    for (let i = 0; i < n; i++) {
      p.fromBufferAttribute(pos, i);
      if (inRegion(p)) {
        regionIndices.push(i);
        highlighted[i] = highlight(p) ? 1 : 0;
      } else {
        restIndices.push(i);
      }
    }
    const head = restIndices.length;
    // Each draw's every prefix is an even spread, so a draw range of k points is a thinned
    // copy of the whole (the viewer's point budget while the view moves).
    const srcXyz = pos.array;
    const srcRgb = col.array;
    const order = new Uint32Array(n);
    order.set(evenOrder(srcXyz, restIndices), 0);
    order.set(evenOrder(srcXyz, regionIndices), head);
    const xyz = new Float32Array(n * 3);
    const rgb = new Uint8Array(n * 3);
    for (let k = 0; k < n; k++) {
      const i = order[k]! * 3;
      xyz[k * 3] = srcXyz[i]!;
      xyz[k * 3 + 1] = srcXyz[i + 1]!;
      xyz[k * 3 + 2] = srcXyz[i + 2]!;
      const [r, g, b] = [srcRgb[i]!, srcRgb[i + 1]!, srcRgb[i + 2]!];
      if (highlighted[order[k]!]) highlightColour(highlightHex, r, g, b, rgb, k * 3);
      else neutralColour(r, g, b, rgb, k * 3);
    }
    this.colours = rgb;
    this.highlightedCount = highlighted.reduce((a, v) => a + v, 0);
    this.head = head;
    this.total = n;
    const position = new THREE.BufferAttribute(xyz, 3);
    const colour = new THREE.BufferAttribute(rgb, 3, true);
    const restGeometry = new THREE.BufferGeometry();
    restGeometry.setAttribute("position", position);
    restGeometry.setAttribute("color", colour);
    restGeometry.setDrawRange(0, head);
    restGeometry.computeBoundingBox();
    restGeometry.computeBoundingSphere();
    const regionGeometry = new THREE.BufferGeometry();
    regionGeometry.setAttribute("position", position);
    regionGeometry.setAttribute("color", colour);
    regionGeometry.setDrawRange(head, n - head);
    regionGeometry.computeBoundingSphere();
    geometry.dispose();

    this.material = cloudMaterial();
    this.regionMaterial = this.material.clone();
    this.regionMaterial.transparent = true;
    this.rest = new THREE.Points(restGeometry, this.material);
    this.region = new THREE.Points(regionGeometry, this.regionMaterial);
  }

  get pointCount(): number {
    return this.total;
  }

  /** Points drawn now (both draws). */
  get drawnCount(): number {
    return this.rest.geometry.drawRange.count + (this.region.visible ? this.region.geometry.drawRange.count : 0);
  }

  /** Draw an even `fraction` (0..1] of the points: the same share of each draw. */
  setDrawFraction(fraction: number): void {
    const f = Math.min(1, Math.max(0, fraction));
    if (f === this.fraction) return;
    this.fraction = f;
    const region = this.total - this.head;
    this.rest.geometry.setDrawRange(0, Math.ceil(this.head * f));
    this.region.geometry.setDrawRange(this.head, Math.ceil(region * f));
  }

  setPointSize(mm: number): void {
    this.material.size = mm / 1000;
    this.regionMaterial.size = mm / 1000;
  }

  /** 1: the part's rest-pose points as captured; lower while the proxy has moved away. */
  setRegionOpacity(opacity: number): void {
    this.regionMaterial.opacity = opacity;
    this.region.visible = opacity > 0.02;
  }

  dispose(): void {
    this.rest.geometry.dispose();
    this.region.geometry.dispose();
    this.material.dispose();
    this.regionMaterial.dispose();
  }
}
