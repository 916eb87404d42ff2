/** The "?" overlay: every shortcut and gesture, from the shortcut table. */
import { h } from "./dom";
import { GRIPPER_STATES } from "./gripperStates";
import { GESTURES, SHORTCUTS } from "./shortcuts";

export class HelpOverlay {
  readonly el: HTMLElement;
  private returnFocus: HTMLElement | null = null;

  constructor() {
    const row = (keys: string[], label: string): HTMLElement =>
      h("tr", {}, h("td", { class: "keys" }, ...keys.flatMap((k, i) => [i > 0 ? " + " : null, h("kbd", {}, k)])), h("td", {}, label));
    const close = h("button", { type: "button", class: "close", "aria-label": "Close help", onclick: () => this.hide() }, "×");
    this.el = h(
      "div",
      { class: "overlay", "data-testid": "help-overlay", role: "dialog", "aria-modal": "true", "aria-labelledby": "help-title", hidden: true },
      h(
        "div",
        { class: "dialog help" },
        close,
        h("h2", { id: "help-title" }, "Keyboard & mouse"),
        h(
          "div",
          { class: "help-columns" },
          h("table", {}, h("tbody", {}, ...SHORTCUTS.map((s) => row(s.keys, s.label)))),
          h(
            "div",
            {},
            h("table", {}, h("tbody", {}, ...GESTURES.map((g) => row(g.keys, g.label)))),
            h(
              "p",
              { class: "help-note" },
              "Select a waypoint, then drag the coloured arrows to move it or the rings to turn it. ",
              "The waypoint stops at the edge of the workspace.",
            ),
            h(
              "ul",
              { class: "help-states" },
              ...GRIPPER_STATES.map((g) =>
                h("li", {}, h("i", { class: `state-dot ${g.state}`, "aria-hidden": "true" }), h("strong", {}, g.label), `: ${g.explanation}`),
              ),
            ),
          ),
        ),
      ),
    );
    this.el.addEventListener("click", (e) => {
      if (e.target === this.el) this.hide();
    });
  }

  get visible(): boolean {
    return !this.el.hidden;
  }

  toggle(): void {
    if (this.visible) this.hide();
    else this.show();
  }

  show(): void {
    this.returnFocus = document.activeElement instanceof HTMLElement ? document.activeElement : null;
    this.el.hidden = false;
    this.el.querySelector<HTMLButtonElement>(".close")?.focus();
  }

  hide(): void {
    if (this.el.hidden) return;
    this.el.hidden = true;
    this.returnFocus?.focus();
  }
}
