/** What every dashboard page gets, and what it gives back. */
import type { AdminClient, AdminPublic } from "../api/admin";
import type { Viewer } from "../view/viewer";
import type { Toast } from "../ui/banners";
import type { Route } from "./router";

export interface PageContext {
  api: AdminClient;
  me: AdminPublic;
  toast: Toast;
  navigate(route: Route): void;
  /** Show an error (a failed call) in the banner; with ``retry``, a button that runs it. */
  fail(error: unknown, retry?: () => void): void;
  /** A 3D viewer in ``container`` on the dashboard's one renderer (its compiled shaders
   * stay from page to page); call ``shown`` after the page's first frame. */
  viewer(container: HTMLElement): { viewer: Viewer; shown: () => void };
}

export interface Page {
  el: HTMLElement;
  /** Resolves once the page has its data and has drawn. */
  ready: Promise<void>;
  dispose(): void;
}

/** Resolves after the viewer's next frame (one is requested). */
export function nextFrame(viewer: Viewer): Promise<void> {
  return new Promise((resolve) => {
    const off = viewer.onAfterRender(() => {
      off();
      resolve();
    });
    viewer.requestRender();
  });
}

export function describe(error: unknown): string {
  return error instanceof Error ? error.message : String(error);
}
