/** The manual: every instruction of it; the assignment's step is the one to demonstrate. */
import { h } from "./dom";

export interface ManualStep {
  part: string;
  instruction: string;
}

export class ManualPanel {
  readonly el: HTMLElement;
  private readonly items: HTMLButtonElement[];
  private selected: number;

  /** ``appliance``: what the heading names (the appliance's kind, never an id). */
  constructor(
    appliance: string,
    steps: readonly ManualStep[],
    private readonly editable: number,
    onSelect: (index: number) => void,
  ) {
    this.selected = editable;
    this.items = steps.map((s, i) =>
      h(
        "button",
        {
          type: "button",
          class: `step${i === editable ? " editable" : ""}`,
          "data-testid": `manual-step-${i}`,
          "aria-label": `Step ${i + 1}${i === editable ? " (your task)" : ""}: ${s.instruction}`,
          onclick: () => onSelect(i),
        },
        h("span", { class: "step-number" }, String(i + 1)),
        h(
          "span",
          { class: "step-body" },
          h("span", { class: "step-text" }, s.instruction),
          i === editable ? h("span", { class: "badge" }, "Your task") : h("span", { class: "step-part" }, s.part.replaceAll("_", " ")),
        ),
      ),
    );
    this.el = h(
      "section",
      { class: "panel manual", "aria-label": "Manual" },
      h("h2", { "data-testid": "manual-heading" }, "Manual ", h("span", { class: "appliance" }, appliance)),
      h("ol", { class: "steps" }, ...this.items.map((b) => h("li", {}, b))),
    );
    this.select(editable);
  }

  get current(): number {
    return this.selected;
  }

  get isEditable(): boolean {
    return this.selected === this.editable;
  }

  select(index: number): void {
    this.selected = index;
    this.items.forEach((b, i) => {
      b.classList.toggle("selected", i === index);
      if (i === index) b.setAttribute("aria-current", "step");
      else b.removeAttribute("aria-current");
    });
    this.items[index]?.scrollIntoView({ block: "nearest" });
  }
}
