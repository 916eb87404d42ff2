/**
 * The edit bar, a video editor's timeline: waypoints coloured by gripper state, interpolated
 * samples in gray, a playhead to drag or hover, and the editing buttons above it.
 */
import type { TimelineSample } from "../model/interpolation";
import type { Gripper } from "../model/trajectory";
import { GRIPPER_COLOURS, cssColour } from "../view/palette";
import { h, icon, setPressed } from "./dom";

export interface EditBarActions {
  play(): void;
  scrub(time: number, sample: TimelineSample | null, phase: "start" | "move" | "end"): void;
  hover(time: number | null): void;
  select(index: number): void;
  add(): void;
  remove(): void;
  toggleGripper(): void;
  undo(): void;
  redo(): void;
  toggleMode(): void;
  submit(): void;
}

export interface EditBarState {
  samples: readonly TimelineSample[];
  selected: number | null;
  playhead: number;
  playing: boolean;
  canUndo: boolean;
  canRedo: boolean;
  canAdd: boolean;
  canRemove: boolean;
  mode: "translate" | "rotate";
  readOnly: boolean;
  submit: { enabled: boolean; label: string; hint: string };
  /** gripper state of the selected waypoint, if any */
  selectedGripper: Gripper | null;
}

const keepFocus = (e: Event): void => e.preventDefault();

function toolButton(testid: string, label: string, iconName: string, text: string | null, onclick: () => void): HTMLButtonElement {
  return h(
    "button",
    // A click does not take the focus, so Space keeps playing instead of pressing it again.
    { type: "button", class: "tool", "data-testid": testid, "aria-label": label, title: label, onclick, onmousedown: keepFocus },
    icon(iconName),
    text ? h("span", { class: "tool-text" }, text) : null,
  );
}

export class EditBar {
  readonly el: HTMLElement;
  private readonly track: HTMLElement;
  private readonly dots: HTMLElement;
  private readonly playhead: HTMLElement;
  private readonly hoverLine: HTMLElement;
  private readonly addChip: HTMLButtonElement;
  private readonly position: HTMLElement;
  private readonly buttons: Record<string, HTMLButtonElement>;
  private readonly submitButton: HTMLButtonElement;
  private readonly submitHint: HTMLElement;
  private samples: readonly TimelineSample[] = [];
  private state: EditBarState | null = null;
  private scrubbing = false;

  constructor(private readonly actions: EditBarActions) {
    this.buttons = {
      play: toolButton("play", "Play / pause (Space)", "play", null, () => actions.play()),
      remove: toolButton("remove-waypoint", "Remove the selected waypoint (Delete)", "minus", null, () => actions.remove()),
      add: toolButton("add-waypoint", "Add a waypoint at the playhead (+)", "plus", null, () => actions.add()),
      toggle: toolButton("toggle-gripper", "Open / close the gripper (G)", "gripper", "Close", () => actions.toggleGripper()),
      undo: toolButton("undo", "Undo (Ctrl+Z)", "undo", null, () => actions.undo()),
      redo: toolButton("redo", "Redo (Ctrl+Shift+Z)", "redo", null, () => actions.redo()),
      mode: toolButton("gizmo-mode", "Switch between moving and turning (W / E)", "move", "Move", () => actions.toggleMode()),
    };
    this.buttons.play!.classList.add("tool-primary");
    this.position = h("span", { class: "position", "aria-live": "polite" });
    this.submitHint = h("span", { class: "submit-hint" });
    this.submitButton = h(
      "button",
      { type: "button", class: "submit", "data-testid": "submit", onclick: () => actions.submit(), onmousedown: keepFocus },
      "Submit",
    );

    this.dots = h("div", { class: "dots" });
    this.playhead = h("div", { class: "playhead", "aria-hidden": "true" });
    this.hoverLine = h("div", { class: "hover-line", "aria-hidden": "true" });
    this.addChip = h(
      "button",
      { type: "button", class: "add-chip", "aria-label": "Add a waypoint here", title: "Add a waypoint here", onclick: () => actions.add(), onmousedown: keepFocus },
      icon("plus"),
    );
    this.track = h(
      "div",
      {
        class: "track",
        "data-testid": "timeline",
        role: "slider",
        tabindex: 0,
        "aria-label": "Timeline: drag to scrub, hover to preview",
        "aria-valuemin": 0,
        "aria-valuemax": 100,
      },
      h("div", { class: "lane" }, h("div", { class: "rail" }), this.dots, this.hoverLine, this.playhead, this.addChip),
    );
    this.bindTrack();

    this.el = h(
      "section",
      { class: "edit-bar", "data-testid": "edit-bar", "aria-label": "Trajectory edit bar" },
      h(
        "div",
        { class: "toolbar" },
        h("div", { class: "group" }, this.buttons.play, this.position),
        h("div", { class: "group" }, this.buttons.remove, this.buttons.add, this.buttons.toggle),
        h("div", { class: "group" }, this.buttons.undo, this.buttons.redo),
        h("div", { class: "group" }, this.buttons.mode),
        h("div", { class: "legend", "aria-hidden": "true" }, ...this.legend()),
        h("div", { class: "spacer" }),
        this.submitHint,
        this.submitButton,
      ),
      this.track,
    );
  }

  render(state: EditBarState): void {
    const prev = this.state;
    this.state = state;
    if (state.samples !== this.samples || prev?.selected !== state.selected) this.drawDots(state);
    const b = this.buttons;
    setPressed(b.play!, state.playing);
    b.play!.replaceChildren(icon(state.playing ? "pause" : "play"));
    b.remove!.disabled = state.readOnly || !state.canRemove;
    b.add!.disabled = state.readOnly || !state.canAdd;
    b.toggle!.disabled = state.readOnly || state.selectedGripper === null;
    b.toggle!.querySelector(".tool-text")!.textContent = state.selectedGripper === "open" || state.selectedGripper === null ? "Close" : "Open";
    b.toggle!.dataset.gripper = state.selectedGripper ?? "";
    b.undo!.disabled = state.readOnly || !state.canUndo;
    b.redo!.disabled = state.readOnly || !state.canRedo;
    b.mode!.disabled = state.readOnly;
    b.mode!.dataset.mode = state.mode;
    b.mode!.replaceChildren(icon(state.mode === "translate" ? "move" : "rotate"), h("span", { class: "tool-text" }, state.mode === "translate" ? "Move" : "Turn"));
    this.submitButton.disabled = !state.submit.enabled;
    this.submitButton.textContent = state.submit.label;
    this.submitHint.textContent = state.submit.hint;
    this.placePlayhead(state);
  }

  private legend(): HTMLElement[] {
    return (["open", "closed", "holding"] as const).map((g) =>
      h("span", { class: "legend-item" }, h("i", { style: `background:${cssColour(GRIPPER_COLOURS[g])}` }), g),
    );
  }

  private drawDots(state: EditBarState): void {
    this.samples = state.samples;
    const nodes: HTMLElement[] = [];
    let j = 0;
    state.samples.forEach((s, index) => {
      const left = `${(s.time * 100).toFixed(4)}%`;
      if (s.key === null) {
        const dot = h("div", {
          class: "sample",
          "data-testid": `timeline-sample-${j}`,
          "data-index": index,
          "data-segment": s.segment,
          "data-u": s.u.toFixed(4),
          style: `left:${left}`,
        });
        nodes.push(dot);
        j += 1;
        return;
      }
      const i = s.key;
      const g = s.waypoint.gripper;
      nodes.push(
        h("button", {
          type: "button",
          class: `waypoint${state.selected === i ? " selected" : ""}`,
          "data-testid": `timeline-waypoint-${i}`,
          "data-gripper": g,
          "data-index": index,
          "aria-label": `Waypoint ${i + 1}, gripper ${g}`,
          "aria-pressed": String(state.selected === i),
          style: `left:${left};--c:${cssColour(GRIPPER_COLOURS[g])}`,
          disabled: false,
          onpointerdown: (e: Event) => e.stopPropagation(),
          onmousedown: keepFocus,
          onclick: () => this.actions.select(i),
        }),
      );
    });
    // Gray samples first so that waypoints sit on top of them.
    nodes.sort((a, b) => Number(a.classList.contains("waypoint")) - Number(b.classList.contains("waypoint")));
    this.dots.replaceChildren(...nodes);
  }

  private placePlayhead(state: EditBarState): void {
    const pct = `${(state.playhead * 100).toFixed(4)}%`;
    this.playhead.style.left = pct;
    this.track.setAttribute("aria-valuenow", String(Math.round(state.playhead * 100)));
    const near = this.nearest(state.playhead);
    const onSample = near !== null && near.key === null && Math.abs(near.time - state.playhead) < 1e-6;
    this.addChip.hidden = state.readOnly || state.playing || !onSample || !state.canAdd;
    this.addChip.style.left = pct;
    const keyIndex = near?.key ?? null;
    const onKey = keyIndex !== null && near !== null && Math.abs(near.time - state.playhead) < 1e-6;
    this.position.textContent = this.describe(state, onKey ? keyIndex : null);
  }

  private describe(state: EditBarState, key: number | null): string {
    const keys = state.samples.filter((s) => s.key !== null).length;
    if (key !== null) return `Waypoint ${key + 1} of ${keys}`;
    const before = [...state.samples].reverse().find((s) => s.time <= state.playhead && s.key !== null);
    const i = before?.key ?? 0;
    return i + 1 < keys ? `Between ${i + 1} and ${i + 2}` : `Waypoint ${keys} of ${keys}`;
  }

  /** The sample nearest to `time`. */
  nearest(time: number): TimelineSample | null {
    let best: TimelineSample | null = null;
    for (const s of this.samples) if (!best || Math.abs(s.time - time) < Math.abs(best.time - time)) best = s;
    return best;
  }

  private timeAt(clientX: number): number {
    const rect = this.track.getBoundingClientRect();
    const inset = 14; // the rail's padding, matching styles.css
    return Math.min(1, Math.max(0, (clientX - rect.left - inset) / Math.max(1, rect.width - 2 * inset)));
  }

  private sampleFromEvent(e: PointerEvent): TimelineSample | null {
    const target = e.target as HTMLElement | null;
    const index = target?.closest<HTMLElement>(".sample")?.dataset.index;
    if (index !== undefined) return this.samples[Number(index)] ?? null;
    return this.nearest(this.timeAt(e.clientX));
  }

  private bindTrack(): void {
    const t = this.track;
    t.addEventListener("pointerdown", (e) => {
      if (e.button !== 0 || (e.target as HTMLElement).closest(".add-chip")) return;
      this.scrubbing = true;
      t.setPointerCapture(e.pointerId);
      const s = this.sampleFromEvent(e);
      this.actions.scrub(s?.time ?? this.timeAt(e.clientX), s, "start");
    });
    t.addEventListener("pointermove", (e) => {
      if (this.scrubbing) {
        const s = this.nearest(this.timeAt(e.clientX));
        this.actions.scrub(s?.time ?? this.timeAt(e.clientX), s, "move");
        return;
      }
      if ((e.target as HTMLElement).closest(".add-chip")) return;
      const time = this.timeAt(e.clientX);
      this.hoverLine.style.left = `${(time * 100).toFixed(4)}%`;
      this.hoverLine.hidden = false;
      this.actions.hover(time);
    });
    const stop = (e: PointerEvent): void => {
      if (!this.scrubbing) return;
      this.scrubbing = false;
      if (t.hasPointerCapture(e.pointerId)) t.releasePointerCapture(e.pointerId);
      const s = this.nearest(this.timeAt(e.clientX));
      this.actions.scrub(s?.time ?? this.timeAt(e.clientX), s, "end");
    };
    t.addEventListener("pointerup", stop);
    t.addEventListener("pointercancel", stop);
    t.addEventListener("pointerleave", () => {
      this.hoverLine.hidden = true;
      if (!this.scrubbing) this.actions.hover(null);
    });
  }
}
