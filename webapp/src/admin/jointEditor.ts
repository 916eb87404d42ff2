/**
 * The joint of a part's moving proxy, in its part frame: none, revolute (about an axis
 * through an origin, over a range in degrees), prismatic or press (along an axis, by a
 * travel in centimetres). Gives the API's JointIn (radians, metres) or null.
 */
import type { JointIn } from "../api/admin";
import { h } from "../ui/dom";

const AXES: Record<string, [number, number, number]> = {
  "+x": [1, 0, 0],
  "-x": [-1, 0, 0],
  "+y": [0, 1, 0],
  "-y": [0, -1, 0],
  "+z": [0, 0, 1],
  "-z": [0, 0, -1],
};

function axisName(axis: readonly number[]): string {
  for (const [name, v] of Object.entries(AXES)) if (v.every((c, i) => Math.abs(c - (axis[i] ?? 0)) < 1e-6)) return name;
  return "+z";
}

function number(value: number, attrs: Record<string, string | number>): HTMLInputElement {
  return h("input", { type: "number", step: "any", value, class: "num-input", ...attrs });
}

export class JointEditor {
  readonly el: HTMLElement;
  private readonly type = h(
    "select",
    { "data-testid": "joint-type", "aria-label": "Joint" },
    ...["none", "revolute", "prismatic", "press"].map((t) => h("option", { value: t }, t)),
  );
  private readonly axis = h("select", { "data-testid": "joint-axis", "aria-label": "Axis (part frame)" }, ...Object.keys(AXES).map((a) => h("option", { value: a }, a)));
  private readonly origin = [0, 1, 2].map((k) => number(0, { "aria-label": `Origin ${"xyz"[k]} (cm)`, "data-testid": `joint-origin-${"xyz"[k]}` }));
  private readonly lo = number(0, { "aria-label": "From (degrees)", "data-testid": "joint-from" });
  private readonly hi = number(30, { "aria-label": "To (degrees)", "data-testid": "joint-to" });
  private readonly travel = number(1, { "aria-label": "Travel (cm)", "data-testid": "joint-travel" });
  private readonly revoluteRow: HTMLElement;
  private readonly travelRow: HTMLElement;
  private readonly details: HTMLElement;

  constructor(value: Record<string, unknown> | null = null) {
    this.revoluteRow = h("div", { class: "joint-row" }, h("span", { class: "field-label" }, "Range (°)"), this.lo, "to", this.hi);
    this.travelRow = h("div", { class: "joint-row" }, h("span", { class: "field-label" }, "Travel (cm)"), this.travel);
    this.details = h(
      "div",
      { class: "joint-details" },
      h("div", { class: "joint-row" }, h("span", { class: "field-label" }, "Axis"), this.axis, h("span", { class: "muted small" }, "part frame")),
      h("div", { class: "joint-row" }, h("span", { class: "field-label" }, "Origin (cm)"), ...this.origin),
      this.revoluteRow,
      this.travelRow,
    );
    this.el = h("div", { class: "joint" }, h("label", { class: "field inline" }, h("span", { class: "field-label" }, "Joint"), this.type), this.details);
    this.type.addEventListener("change", () => this.sync());
    this.set(value);
  }

  set(value: Record<string, unknown> | null): void {
    const type = typeof value?.type === "string" ? value.type : "none";
    this.type.value = ["revolute", "prismatic", "press"].includes(type) ? type : "none";
    const axis = Array.isArray(value?.axis) ? (value.axis as number[]) : [0, 0, 1];
    this.axis.value = axisName(axis);
    const origin = Array.isArray(value?.origin) ? (value.origin as number[]) : [0, 0, 0];
    this.origin.forEach((input, k) => (input.value = String(Math.round((origin[k] ?? 0) * 1000) / 10)));
    const range = Array.isArray(value?.range) ? (value.range as number[]) : [0, 0.5236];
    this.lo.value = String(Math.round(((range[0] ?? 0) * 180) / Math.PI));
    this.hi.value = String(Math.round(((range[1] ?? 0) * 180) / Math.PI));
    this.travel.value = String(typeof value?.travel === "number" ? Math.round(value.travel * 1000) / 10 : 1);
    this.sync();
  }

  /** The joint as the API takes it, or null for none. */
  value(): JointIn | null {
    const type = this.type.value;
    if (type === "none") return null;
    const axis = AXES[this.axis.value] ?? [0, 0, 1];
    const origin = this.origin.map((i) => (Number(i.value) || 0) / 100);
    if (type === "revolute") {
      return { type, axis, origin, range: [(Number(this.lo.value) * Math.PI) / 180, (Number(this.hi.value) * Math.PI) / 180] };
    }
    return { type: type as "prismatic" | "press", axis, origin, travel: Number(this.travel.value) / 100 };
  }

  private sync(): void {
    const type = this.type.value;
    this.details.hidden = type === "none";
    this.revoluteRow.hidden = type !== "revolute";
    this.travelRow.hidden = type === "revolute";
  }
}
