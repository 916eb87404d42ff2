/** window.__admin: what the end-to-end tests and the load benchmark look at. */
import type { EditBarModel } from "../model/editbar";
import type { ScreenPoint } from "../view/viewer";

export interface SupervoxelInfo {
  id: number;
  points: number;
  centroid: [number, number, number];
  screen: ScreenPoint | null;
}

export interface AdminHooks {
  /** The current page has loaded its data and drawn (3D pages: a first frame). */
  ready: boolean;
  page: string;
  /** When the current page became ready (performance.now()), and when its route began. */
  readyAt: number;
  routedAt: number;
  framesRendered(): number;
  /** Labelling: the supervoxels of the cloud (visible ones have a screen point). */
  supervoxels(): SupervoxelInfo[];
  /** Labelling: the supervoxels picked now. */
  selection(): number[];
  /** Labelling: the screen position of a point of the cloud. */
  screenOfPoint(index: number): ScreenPoint | null;
  /** Expert mode: the editor's model, and where a waypoint ("waypoint", i) or a gizmo
   * handle ("gizmo-x") is on the screen (as the worker's editor hooks give them). */
  model(): EditBarModel | null;
  screenOf(kind: string, i?: number): ScreenPoint | null;
}

export const adminHooks: AdminHooks = {
  ready: false,
  page: "",
  readyAt: 0,
  routedAt: 0,
  framesRendered: () => 0,
  supervoxels: () => [],
  selection: () => [],
  screenOfPoint: () => null,
  model: () => null,
  screenOf: () => null,
};

declare global {
  interface Window {
    __admin: AdminHooks;
  }
}

export function exposeAdminHooks(): void {
  window.__admin = adminHooks;
}

/** Reset what a page exposes when another one opens. */
export function resetPageHooks(page: string): void {
  adminHooks.ready = false;
  adminHooks.page = page;
  adminHooks.routedAt = performance.now();
  adminHooks.framesRendered = () => 0;
  adminHooks.supervoxels = () => [];
  adminHooks.selection = () => [];
  adminHooks.screenOfPoint = () => null;
  adminHooks.model = () => null;
  adminHooks.screenOf = () => null;
}

export function markReady(): void {
  adminHooks.readyAt = performance.now();
  adminHooks.ready = true;
}
