/** window.__robobarista: what the end-to-end test and the load benchmark look at. */
import type { EditBarModel } from "../model/editbar";
import type { FrameRecord } from "../view/adaptiveDetail";
import type { CloudColours, Framing } from "../view/taskScene";
import type { ScreenPoint } from "../view/viewer";

export type ScreenKind = "waypoint" | "gizmo-x" | "gizmo-y" | "gizmo-z" | "gizmo" | "gripper";

export interface Hooks {
  ready: boolean;
  /** The open task's scene is drawn at the finest level of detail the editor fetches. */
  sceneComplete: boolean;
  model(): EditBarModel | null;
  assignmentId(): number | null;
  screenOf(kind: ScreenKind, i?: number): ScreenPoint | null;
  /** What the 3D view shows: the part, the gripper, the appliance around them. */
  framing(): Framing | null;
  /** How the scene cloud is coloured: neutral tones, the target part highlighted. */
  colours(): CloudColours | null;
  framesRendered: number;
  /** Points of the scene cloud loaded (all levels of detail drawn at rest). */
  scenePoints(): number;
  /** The viewer's last rendered frames, oldest first. */
  frameLog(): FrameRecord[];
  /** Thin the cloud while the view moves (default); false draws every point every frame. */
  adaptive: boolean;
}

type Internal = Omit<Hooks, "framesRendered" | "adaptive"> & {
  frames: () => number;
  getAdaptive: () => boolean;
  setAdaptive: (on: boolean) => void;
};

export const hooks: Internal = {
  ready: false,
  sceneComplete: false,
  model: () => null,
  assignmentId: () => null,
  screenOf: () => null,
  framing: () => null,
  colours: () => null,
  frames: () => 0,
  scenePoints: () => 0,
  frameLog: () => [],
  getAdaptive: () => true,
  setAdaptive: () => undefined,
};

declare global {
  interface Window {
    __robobarista: Hooks;
  }
}

export function exposeHooks(frames?: () => number): void {
  if (frames) hooks.frames = frames;
  const api = {} as Hooks;
  Object.defineProperties(api, {
    ready: { get: () => hooks.ready, enumerable: true },
    sceneComplete: { get: () => hooks.sceneComplete, enumerable: true },
    framesRendered: { get: () => hooks.frames(), enumerable: true },
    model: { value: () => hooks.model(), enumerable: true },
    assignmentId: { value: () => hooks.assignmentId(), enumerable: true },
    screenOf: { value: (kind: ScreenKind, i?: number) => hooks.screenOf(kind, i), enumerable: true },
    framing: { value: () => hooks.framing(), enumerable: true },
    colours: { value: () => hooks.colours(), enumerable: true },
    scenePoints: { value: () => hooks.scenePoints(), enumerable: true },
    frameLog: { value: () => hooks.frameLog().map((f) => ({ ...f })), enumerable: true },
    adaptive: { get: () => hooks.getAdaptive(), set: (on: boolean) => hooks.setAdaptive(on), enumerable: true },
  });
  window.__robobarista = api;
}
