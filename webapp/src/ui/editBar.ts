/**
 * The edit bar, a video editor's timeline: waypoints coloured by gripper state and evenly
 * spaced (they hold still while the worker edits), the interpolated points between them in
 * gray, a playhead to drag or hover, and the editing buttons above it: among them the
 * selected waypoint's gripper state, all three offered with what each is for.
 */
import type { TimelineSample } from "../model/timeline";
import type { Gripper } from "../model/trajectory";
import { GRIPPER_COLOURS, cssColour } from "../view/palette";
import { h, icon, setPressed } from "./dom";
import { GRIPPER_STATES, gripperText } from "./gripperStates";

export interface EditBarActions {
  play(): void;
  scrub(time: number, sample: TimelineSample | null, phase: "start" | "move" | "end"): void;
  hover(time: number | null): void;
  select(index: number): void;
  add(): void;
  remove(): void;
  setGripper(state: Gripper): void;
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
  /** why "−" is off, when it is */
  removeHint: string;
  /** the interpolated point the worker clicked: "+" shows there (only when asked) */
  addHere: TimelineSample | null;
  /** a waypoint the server refused: marked until it is edited */
  flagged: number | null;
  mode: "translate" | "rotate";
  readOnly: boolean;
  submit: { enabled: boolean; label: string; hint: string };
  /** gripper state of the selected waypoint, if any */
  selectedGripper: Gripper | null;
}

const keepFocus = (e: Event): void => e.preventDefault();
/** The rail's padding (px), matching styles.css's `.lane`. */
const INSET_PX = 14;
/** Gray points closer than this (px) are thinned: each stays clickable. */
const SAMPLE_SPACING_PX = 9;
/** Waypoint markers' diameter (px), smaller when many share the timeline (never overlapping). */
const MARKER_PX = 16;
const MIN_MARKER_PX = 6;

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
  private readonly gripperButtons: Map<Gripper, HTMLButtonElement>;
  private readonly gripperNote: HTMLElement;
  private readonly submitButton: HTMLButtonElement;
  private readonly submitHint: HTMLElement;
  private samples: readonly TimelineSample[] = [];
  private drawn: { samples: readonly TimelineSample[]; selected: number | null; flagged: number | null; width: number } | null = null;
  private scrubbing = false;

  constructor(private readonly actions: EditBarActions) {
    this.buttons = {
      play: toolButton("play", "Play / pause (Space)", "play", null, () => actions.play()),
      remove: toolButton("remove-waypoint", "Remove the selected waypoint (Delete)", "minus", null, () => actions.remove()),
      add: toolButton("add-waypoint", "Add a waypoint (+): at the point you clicked, else after the selected one", "plus", null, () => actions.add()),
      undo: toolButton("undo", "Undo (Ctrl+Z)", "undo", null, () => actions.undo()),
      redo: toolButton("redo", "Redo (Ctrl+Shift+Z)", "redo", null, () => actions.redo()),
      mode: toolButton("gizmo-mode", "Switch between moving and turning (W / E)", "move", "Move", () => actions.toggleMode()),
    };
    this.buttons.play!.classList.add("tool-primary");
    this.gripperButtons = new Map(
      GRIPPER_STATES.map(({ state, label, explanation }) => [
        state,
        h(
          "button",
          {
            type: "button",
            class: "segment",
            "data-testid": `gripper-${state}`,
            "data-gripper": state,
            "aria-pressed": "false",
            title: `${label}: ${explanation} (G: next state)`,
            style: `--c:${cssColour(GRIPPER_COLOURS[state])}`,
            onclick: () => actions.setGripper(state),
            onmousedown: keepFocus,
          },
          h("i", { class: "swatch", "aria-hidden": "true" }),
          label,
        ),
      ]),
    );
    this.gripperNote = h("span", { class: "gripper-note", "data-testid": "gripper-explanation", "aria-live": "polite" });
    this.position = h("span", { class: "position", "data-testid": "position", "aria-live": "polite" });
    this.submitHint = h("span", { class: "submit-hint" });
    this.submitButton = h(
      "button",
      { type: "button", class: "submit", "data-testid": "submit", onclick: () => actions.submit(), onmousedown: keepFocus },
      "Submit",
    );

    this.dots = h("div", { class: "dots" });
    this.playhead = h("div", { class: "playhead", "data-testid": "playhead", "aria-hidden": "true" });
    this.hoverLine = h("div", { class: "hover-line", "aria-hidden": "true" });
    this.addChip = h(
      "button",
      {
        type: "button",
        class: "add-chip",
        "data-testid": "add-chip",
        "aria-label": "Add a waypoint here",
        title: "Add a waypoint here",
        onclick: () => actions.add(),
        onmousedown: keepFocus,
      },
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
        h("div", { class: "group" }, this.buttons.remove, this.buttons.add),
        h(
          "div",
          { class: "group gripper-group", role: "group", "aria-label": "Gripper state of the selected waypoint" },
          h("div", { class: "segmented" }, ...this.gripperButtons.values()),
          this.gripperNote,
        ),
        h("div", { class: "group" }, this.buttons.undo, this.buttons.redo),
        h("div", { class: "group" }, this.buttons.mode),
        this.submitHint,
        this.submitButton,
      ),
      this.track,
    );
  }

  render(state: EditBarState): void {
    const width = this.laneWidth();
    const d = this.drawn;
    if (!d || d.samples !== state.samples || d.selected !== state.selected || d.flagged !== state.flagged || d.width !== width) {
      this.drawDots(state, width);
    }
    const b = this.buttons;
    setPressed(b.play!, state.playing);
    b.play!.replaceChildren(icon(state.playing ? "pause" : "play"));
    b.remove!.disabled = state.readOnly || !state.canRemove;
    b.remove!.title = state.canRemove ? "Remove the selected waypoint (Delete)" : state.removeHint;
    b.add!.disabled = state.readOnly || !state.canAdd;
    for (const [g, button] of this.gripperButtons) {
      button.disabled = state.readOnly || state.selectedGripper === null;
      setPressed(button, state.selectedGripper === g);
    }
    this.gripperNote.textContent =
      state.selectedGripper === null
        ? "Select a waypoint to set its gripper"
        : `${gripperText(state.selectedGripper).label}: ${gripperText(state.selectedGripper).explanation}`;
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

  /** The sample nearest to `time`. */
  nearest(time: number): TimelineSample | null {
    let best: TimelineSample | null = null;
    for (const s of this.samples) if (!best || Math.abs(s.time - time) < Math.abs(best.time - time)) best = s;
    return best;
  }

  private laneWidth(): number {
    return Math.max(1, this.track.clientWidth - 2 * INSET_PX);
  }

  private drawDots(state: EditBarState, width: number): void {
    this.samples = state.samples;
    this.drawn = { samples: state.samples, selected: state.selected, flagged: state.flagged, width };
    const keys = state.samples.filter((s) => s.key !== null).length;
    const gapPx = keys > 1 ? width / (keys - 1) : width;
    this.dots.style.setProperty("--wp-size", `${Math.max(MIN_MARKER_PX, Math.min(MARKER_PX, Math.floor(gapPx - 4)))}px`);
    const nodes: HTMLElement[] = [];
    const shown = new Map<number, number>(); // segment → last shown time
    let j = 0;
    state.samples.forEach((s, index) => {
      const left = `${(s.time * 100).toFixed(4)}%`;
      if (s.key === null) {
        const last = shown.get(s.segment);
        const asked = state.addHere !== null && state.addHere.segment === s.segment && state.addHere.u === s.u;
        if (!asked && last !== undefined && (s.time - last) * width < SAMPLE_SPACING_PX) return;
        if (!asked && (1 - (s.time * (keys - 1) - s.segment)) * gapPx < SAMPLE_SPACING_PX) return; // next key
        shown.set(s.segment, s.time);
        nodes.push(
          h("div", {
            class: "sample",
            "data-testid": `timeline-sample-${j}`,
            "data-index": index,
            "data-segment": s.segment,
            "data-u": s.u.toFixed(4),
            style: `left:${left}`,
          }),
        );
        j += 1;
        return;
      }
      shown.set(s.segment, s.time);
      const i = s.key;
      const g = s.waypoint.gripper;
      const flagged = state.flagged === i;
      nodes.push(
        h("button", {
          type: "button",
          class: `waypoint${state.selected === i ? " selected" : ""}${flagged ? " flagged" : ""}`,
          "data-testid": `timeline-waypoint-${i}`,
          "data-gripper": g,
          "data-index": index,
          "aria-label": `Waypoint ${i + 1}, gripper ${g}${flagged ? " (refused by the server)" : ""}`,
          "aria-pressed": String(state.selected === i),
          "aria-invalid": flagged ? "true" : false,
          style: `left:${left};--c:${cssColour(GRIPPER_COLOURS[g])}`,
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
    const asked = state.addHere;
    this.addChip.hidden = state.readOnly || state.playing || asked === null || !state.canAdd;
    if (asked) this.addChip.style.left = `${(asked.time * 100).toFixed(4)}%`;
    this.position.textContent = this.describe(state);
  }

  private describe(state: EditBarState): string {
    const keys = state.samples.filter((s) => s.key !== null);
    const n = keys.length;
    if (state.selected !== null) return `Waypoint ${state.selected + 1} of ${n}`;
    const on = keys.find((s) => Math.abs(s.time - state.playhead) < 1e-9);
    if (on?.key !== null && on?.key !== undefined) return `At waypoint ${on.key + 1} of ${n}`;
    const before = [...keys].reverse().find((s) => s.time <= state.playhead);
    const i = before?.key ?? 0;
    return i + 1 < n ? `Between ${i + 1} and ${i + 2}` : `At waypoint ${n} of ${n}`;
  }

  private timeAt(clientX: number): number {
    const rect = this.track.getBoundingClientRect();
    return Math.min(1, Math.max(0, (clientX - rect.left - INSET_PX) / Math.max(1, rect.width - 2 * INSET_PX)));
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
