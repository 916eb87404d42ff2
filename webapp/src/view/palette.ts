/** Colours shared by the 3D views, the edit bar and the dashboard, so a thing looks the same everywhere. */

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

/** sRGB bytes of a hue (degrees), saturation and lightness (0..1). */
export function hsl(hue: number, saturation: number, lightness: number): [number, number, number] {
  const k = (n: number): number => (n + hue / 30) % 12;
  const a = saturation * Math.min(lightness, 1 - lightness);
  const f = (n: number): number => lightness - a * Math.max(-1, Math.min(k(n) - 3, 9 - k(n), 1));
  return [Math.round(f(0) * 255), Math.round(f(8) * 255), Math.round(f(4) * 255)];
}

/** A distinct, stable colour per supervoxel id (golden-angle hues). */
export function supervoxelColour(id: number): [number, number, number] {
  return hsl((id * 137.508) % 360, 0.55, 0.32 + 0.12 * (id % 3));
}

/** DTW-MT as a colour: green near 0, yellow at 10 (the "accurate" threshold), red from 20. */
export function distanceColour(dtw: number): number {
  const t = Math.min(1, Math.max(0, Number.isFinite(dtw) ? dtw / 20 : 1));
  const [r, g, b] = hsl((1 - t) * 120, 0.75, 0.5);
  return (r << 16) | (g << 8) | b;
}
