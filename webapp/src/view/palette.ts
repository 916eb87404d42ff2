/** Colours shared by the 3D views, the edit bar and the dashboard, so a thing looks the same everywhere. */
import { Color } from "three";

export type GripperState = "open" | "closed" | "holding";

export const GRIPPER_COLOURS: Record<GripperState, number> = {
  open: 0x2fbf71,
  closed: 0xe5484d,
  holding: 0xf0a020,
};

export const GRIPPER_LABELS: Record<GripperState, string> = {
  open: "open",
  closed: "closed",
  holding: "holding",
};

export const PART_HIGHLIGHT = 0x38bdf8;
export const BACKGROUND = 0x1b1f27;

export function cssColour(hex: number): string {
  return `#${hex.toString(16).padStart(6, "0")}`;
}

/** Colours of the parts picked in a scene (the first is the target part's highlight). */
export const PART_COLOURS: readonly number[] = [0x38bdf8, 0xf472b6, 0xa3e635, 0xfbbf24, 0xc084fc, 0x2dd4bf, 0xfb7185, 0x60a5fa];
export const SELECTION_COLOUR = 0xffffff;

/** A distinct, stable colour per supervoxel id (golden-angle hues). */
export function supervoxelColour(id: number): [number, number, number] {
  const hue = ((id * 137.508) % 360) / 360;
  const c = new Color().setHSL(hue, 0.55, 0.3 + 0.25 * ((id * 7) % 3) / 2);
  return [Math.round(c.r * 255), Math.round(c.g * 255), Math.round(c.b * 255)];
}

/** DTW-MT as a colour: green near 0, yellow at 10 (the "accurate" threshold), red from 20. */
export function distanceColour(dtw: number): number {
  const t = Math.min(1, Math.max(0, dtw / 20));
  const c = new Color().setHSL((1 - t) * (120 / 360), 0.75, 0.5);
  return c.getHex();
}
