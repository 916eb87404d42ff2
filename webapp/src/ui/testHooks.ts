/** window.__robobarista: what the end-to-end test and the load benchmark look at. */
import type { EditBarModel } from "../model/editbar";
import type { ScreenPoint } from "../view/viewer";

export type ScreenKind = "waypoint" | "gizmo-x" | "gizmo-y" | "gizmo-z" | "gripper";

export interface Hooks {
  ready: boolean;
  model(): EditBarModel | null;
  assignmentId(): number | null;
  screenOf(kind: ScreenKind, i?: number): ScreenPoint | null;
  framesRendered: number;
}

export const hooks: Omit<Hooks, "framesRendered"> & { frames: () => number } = {
  ready: false,
  model: () => null,
  assignmentId: () => null,
  screenOf: () => null,
  frames: () => 0,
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
    framesRendered: { get: () => hooks.frames(), enumerable: true },
    model: { value: () => hooks.model(), enumerable: true },
    assignmentId: { value: () => hooks.assignmentId(), enumerable: true },
    screenOf: { value: (kind: ScreenKind, i?: number) => hooks.screenOf(kind, i), enumerable: true },
  });
  window.__robobarista = api;
}
