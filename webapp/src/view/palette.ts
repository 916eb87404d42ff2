/** Colours shared by the 3D view and the edit bar, so a state looks the same in both. */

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
