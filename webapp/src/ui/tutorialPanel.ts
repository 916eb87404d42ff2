/** The tutorial's checklist: each basic move, ticked once the worker has made it. */
import type { TutorialChecklist, TutorialMove } from "../model/tutorial";
import { h, icon } from "./dom";
import { GRIPPER_STATES } from "./gripperStates";

/** "Turn the view: drag the background" → ["Turn the view", "drag the background"]. */
function split(label: string): [string, string] {
  const at = label.indexOf(": ");
  return at < 0 ? [label, ""] : [label.slice(0, at), label.slice(at + 2)];
}

export class TutorialPanel {
  readonly el: HTMLElement;
  private readonly items = new Map<TutorialMove, HTMLElement>();
  private readonly titles = new Map<TutorialMove, string>();
  private readonly summary: HTMLElement;
  private readonly unsubscribe: () => void;

  constructor(private readonly checklist: TutorialChecklist) {
    for (const { move, label } of checklist.moves) {
      const [title, how] = split(label);
      this.titles.set(move, title);
      this.items.set(
        move,
        h(
          "li",
          { class: "check", "data-testid": `tutorial-item-${move}`, "data-done": "false" },
          h("span", { class: "tick", "aria-hidden": "true" }, icon("check")),
          h("span", {}, h("strong", {}, title), " ", h("span", { class: "muted" }, how)),
        ),
      );
    }
    this.summary = h("p", { class: "check-summary", "aria-live": "polite" });
    this.el = h(
      "section",
      { class: "panel tutorial", "data-testid": "tutorial-checklist", "aria-label": "Tutorial checklist" },
      h("h2", {}, "Tutorial ", h("span", { class: "muted" }, "try each move once: only practice")),
      h("ul", { class: "checks" }, ...this.items.values()),
      h(
        "ul",
        { class: "gripper-states", "data-testid": "tutorial-gripper-states", "aria-label": "The gripper's states" },
        ...GRIPPER_STATES.map((g) =>
          h("li", {}, h("i", { class: `state-dot ${g.state}`, "aria-hidden": "true" }), h("strong", {}, g.label), ` ${g.explanation}`),
        ),
      ),
      this.summary,
    );
    this.unsubscribe = checklist.subscribe(() => this.render());
    this.render();
  }

  render(): void {
    let done = 0;
    for (const [move, el] of this.items) {
      const ok = this.checklist.isDone(move);
      el.dataset.done = String(ok);
      el.classList.toggle("done", ok);
      el.setAttribute("aria-label", `${this.titles.get(move) ?? move}: ${ok ? "done" : "to do"}`);
      if (ok) done += 1;
    }
    this.summary.textContent = this.checklist.allDone
      ? "All done — submit the tutorial to start."
      : `${done} of ${this.items.size} done`;
  }

  dispose(): void {
    this.unsubscribe();
  }
}
