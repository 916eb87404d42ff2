/**
 * The page layout: top bar, side panels, the 3D stage with its view tools, the edit bar slot.
 * Everything fits a 1366×768 laptop screen without scrolling: the instruction wraps onto two
 * lines (smaller type if it needs more; the manual panel always has it whole), and banners
 * and notices lie over the 3D view instead of pushing the layout down.
 */
import { DEFAULT_POINT_SIZE_MM } from "../view/pointcloud";
import { ErrorBanner, Toast } from "./banners";
import { h, icon } from "./dom";
import { HelpOverlay } from "./helpOverlay";

export class Shell {
  readonly el: HTMLElement;
  readonly instruction = h("h1", { class: "instruction", "data-testid": "instruction" });
  readonly stepBadge = h("span", { class: "step-badge", "data-testid": "header-step", hidden: true });
  readonly kindBadge = h("span", { class: "kind-badge", hidden: true }, "Tutorial");
  readonly progress = h("span", { class: "progress", "data-testid": "progress", "aria-label": "Progress" });
  readonly banners = h("div", { class: "banners" });
  readonly error = new ErrorBanner();
  readonly toast = new Toast();
  readonly help = new HelpOverlay();
  readonly side = h("aside", { class: "side", "aria-label": "Manual and tutorial" });
  readonly viewerBox = h("div", { class: "viewer", "data-testid": "viewer" });
  readonly loading = h("div", { class: "loading", role: "status" }, h("div", { class: "spinner", "aria-hidden": "true" }), h("span", {}, "Loading the scene…"));
  readonly barSlot = h("div", { class: "bar-slot" });
  readonly resetView: HTMLButtonElement;
  readonly pointSize: HTMLInputElement;
  readonly helpButton: HTMLButtonElement;

  constructor() {
    this.helpButton = h(
      "button",
      { type: "button", class: "tool", "data-testid": "help", "aria-label": "Keyboard shortcuts and help (?)", title: "Help (?)", onclick: () => this.help.toggle() },
      h("span", { class: "help-q" }, "?"),
    );
    this.resetView = h(
      "button",
      { type: "button", class: "tool", "data-testid": "reset-view", "aria-label": "Reset the view (F)", title: "Reset the view (F)" },
      icon("home"),
    );
    this.pointSize = h("input", {
      type: "range",
      min: 1,
      max: 12,
      step: 0.5,
      value: DEFAULT_POINT_SIZE_MM,
      "data-testid": "point-size",
      "aria-label": "Point size",
      title: "Point size",
    });
    const tools = h(
      "div",
      { class: "view-tools" },
      this.resetView,
      h("label", { class: "point-size" }, icon("dots"), this.pointSize),
    );
    const hint = h("div", { class: "view-hint", "aria-hidden": "true" }, "Drag: orbit · Shift+drag: pan · Scroll: zoom");
    this.el = h(
      "div",
      { class: "shell" },
      h(
        "header",
        { class: "topbar" },
        h("div", { class: "brand" }, h("span", { class: "logo", "aria-hidden": "true" }, icon("gripper")), "Robobarista"),
        h("div", { class: "task" }, this.kindBadge, this.stepBadge, this.instruction),
        h("div", { class: "top-right" }, h("span", { class: "muted small" }, "Task"), this.progress, this.helpButton),
      ),
      h("div", { class: "workspace" }, this.side, h("main", { class: "stage" }, this.viewerBox, tools, hint, this.loading, this.banners)),
      this.barSlot,
      this.toast.el,
      this.help.el,
    );
    this.banners.append(this.error.el);
  }

  /** The instruction in the header, whole: two lines, in smaller type where it needs it. */
  setInstruction(text: string, step: string | null): void {
    this.stepBadge.hidden = step === null;
    this.stepBadge.textContent = step ?? "";
    const el = this.instruction;
    el.textContent = text;
    el.title = text;
    el.classList.remove("long", "longer");
    // Measured after layout: a class per step down, until it fits its two lines.
    requestAnimationFrame(() => {
      for (const size of ["long", "longer"]) {
        if (el.scrollHeight <= el.clientHeight + 1) return;
        el.classList.add(size);
      }
    });
  }

  setLoading(text: string | null): void {
    this.loading.hidden = text === null;
    if (text !== null) this.loading.querySelector("span")!.textContent = text;
  }
}
