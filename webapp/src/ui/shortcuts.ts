/** Keyboard shortcuts: one table for the key handling and for the help overlay. */

export type ShortcutAction =
  | "play"
  | "prev"
  | "next"
  | "remove"
  | "add"
  | "toggle"
  | "undo"
  | "redo"
  | "translate"
  | "rotate"
  | "resetView"
  | "help"
  | "escape";

export interface Shortcut {
  action: ShortcutAction;
  keys: string[]; // as shown in the help overlay
  label: string;
  match(e: KeyboardEvent): boolean;
}

const mod = (e: KeyboardEvent): boolean => e.ctrlKey || e.metaKey;
const plain = (e: KeyboardEvent): boolean => !e.ctrlKey && !e.metaKey && !e.altKey;

export const SHORTCUTS: readonly Shortcut[] = [
  { action: "play", keys: ["Space"], label: "Play / pause", match: (e) => plain(e) && e.code === "Space" },
  { action: "prev", keys: ["←"], label: "Previous waypoint", match: (e) => plain(e) && e.key === "ArrowLeft" },
  { action: "next", keys: ["→"], label: "Next waypoint", match: (e) => plain(e) && e.key === "ArrowRight" },
  { action: "add", keys: ["+"], label: "Add a waypoint at the playhead", match: (e) => plain(e) && (e.key === "+" || e.key === "=") },
  { action: "remove", keys: ["Delete"], label: "Remove the selected waypoint", match: (e) => plain(e) && (e.key === "Delete" || e.key === "Backspace") },
  { action: "toggle", keys: ["G"], label: "Gripper: next state (open → closed → holding)", match: (e) => plain(e) && e.key.toLowerCase() === "g" },
  { action: "translate", keys: ["W"], label: "Gizmo: move (arrows)", match: (e) => plain(e) && e.key.toLowerCase() === "w" },
  { action: "rotate", keys: ["E"], label: "Gizmo: turn (rings)", match: (e) => plain(e) && e.key.toLowerCase() === "e" },
  { action: "undo", keys: ["Ctrl", "Z"], label: "Undo", match: (e) => mod(e) && !e.shiftKey && e.key.toLowerCase() === "z" },
  {
    action: "redo",
    keys: ["Ctrl", "Shift", "Z"],
    label: "Redo (also Ctrl+Y)",
    match: (e) => mod(e) && ((e.shiftKey && e.key.toLowerCase() === "z") || (!e.shiftKey && e.key.toLowerCase() === "y")),
  },
  { action: "resetView", keys: ["F"], label: "Reset the view", match: (e) => plain(e) && e.key.toLowerCase() === "f" },
  { action: "help", keys: ["?"], label: "Show / hide this help", match: (e) => !mod(e) && e.key === "?" },
  { action: "escape", keys: ["Esc"], label: "Close help, deselect", match: (e) => e.key === "Escape" },
];

/** Mouse and trackpad gestures, shown in the help overlay next to the keys. */
export const GESTURES: readonly { keys: string[]; label: string }[] = [
  { keys: ["Drag"], label: "Orbit the view" },
  { keys: ["Shift", "Drag"], label: "Pan (or right-drag)" },
  { keys: ["Scroll"], label: "Zoom (pinch on a trackpad)" },
  { keys: ["Click"], label: "A waypoint dot: select it (again: the next one at the same place) · the gripper: its next state" },
];

function typingIn(target: EventTarget | null): boolean {
  if (!(target instanceof HTMLElement)) return false;
  if (target.isContentEditable) return true;
  if (target instanceof HTMLInputElement) return target.type !== "button" && target.type !== "checkbox";
  return target instanceof HTMLTextAreaElement || target instanceof HTMLSelectElement;
}

/** Listen on `doc`; returns the function that stops listening. */
export function bindShortcuts(doc: Document, handle: (action: ShortcutAction) => boolean): () => void {
  const onKey = (e: KeyboardEvent): void => {
    if (e.defaultPrevented || typingIn(e.target) || doc.querySelector(".intro-overlay, [data-modal]")) return;
    const shortcut = SHORTCUTS.find((s) => s.match(e));
    if (!shortcut) return;
    // Space and Enter on a focused button press it; leave those to the button.
    if (shortcut.action === "play" && e.target instanceof HTMLButtonElement) return;
    if (handle(shortcut.action)) e.preventDefault();
  };
  doc.addEventListener("keydown", onKey);
  return () => doc.removeEventListener("keydown", onKey);
}
