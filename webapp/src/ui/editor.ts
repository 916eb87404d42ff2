/**
 * The editor of one assignment: binds the EditBarModel to the 3D task scene and the edit
 * bar, and turns pointer and keyboard input into model commands. The model holds the rules.
 */
import type { AssignmentPayload } from "../api/client";
import { smooth } from "../model/interpolation";
import { EditError, MIN_WAYPOINTS, type EditBarModel } from "../model/editbar";
import { locate, type TimelineSample } from "../model/timeline";
import type { TutorialChecklist, TutorialMove } from "../model/tutorial";
import type { Gripper, Quat, Vec3, Waypoint } from "../model/trajectory";
import { parseJoint } from "../view/jointDrive";
import { TaskScene } from "../view/taskScene";
import type { GizmoAxis, GizmoMode } from "../view/gizmo";
import type { ScreenPoint, Viewer } from "../view/viewer";
import * as THREE from "three";
import { EditBar, type EditBarState } from "./editBar";
import type { Toast } from "./banners";
import { gripperText } from "./gripperStates";
import { bindShortcuts, type ShortcutAction } from "./shortcuts";

export interface SubmitState {
  enabled: boolean;
  label: string;
  hint: string;
}

export interface EditorOptions {
  viewer: Viewer;
  payload: Pick<AssignmentPayload, "part">;
  ply: ArrayBuffer;
  model: EditBarModel;
  readOnly: boolean;
  tutorial: TutorialChecklist | null;
  toast: Toast;
  pointSizeMm: number;
  submitState(): SubmitState;
  onSubmit(): void;
  onHelp(): boolean; // toggles help; true if handled
  onEscape(): boolean; // closes an overlay; true if handled
}

const EPS = 1e-6;

export class Editor {
  readonly scene: TaskScene;
  readonly bar: EditBar;
  private readonly model: EditBarModel;
  private samples: TimelineSample[] = [];
  private smoothPoses: Waypoint[] = [];
  private drawn: { waypoints: readonly Waypoint[] | null; selected: number | null; flagged: number | null } = {
    waypoints: null,
    selected: null,
    flagged: null,
  };
  /** The interpolated point the worker clicked on the timeline: "+" adds there. */
  private addHere: TimelineSample | null = null;
  /** A waypoint the server refused, marked until it changes. */
  private flagged: { index: number; waypoint: Waypoint } | null = null;
  /** The last workspace-limit notice (not repeated on every pointer move). */
  private limitNotice = "";
  private playing = false;
  private lastFrame = 0;
  private hoverTime: number | null = null;
  private gestureStart: readonly Waypoint[] | null = null;
  private readonly cleanups: (() => void)[] = [];
  private readonly playStep = (now: number): boolean => this.advance(now);
  private editBarOpen = true;

  constructor(private readonly o: EditorOptions) {
    this.model = o.model;
    const p = o.payload;
    this.scene = new TaskScene(o.viewer, o.ply, p.part.frame, p.part.points, parseJoint(p.part.joint), {
      begin: () => {
        this.gestureStart = this.model.waypoints;
        this.model.beginGesture();
      },
      change: (position, quaternion) => this.setPose(position, quaternion),
      end: () => {
        this.model.endGesture();
        if (this.gestureStart !== this.model.waypoints) this.mark("drag");
        this.gestureStart = null;
        this.limitNotice = "";
        this.sync(); // the gizmo back on the waypoint
      },
    });
    this.scene.setPointSize(o.pointSizeMm);
    if (o.readOnly) this.scene.gizmo.setEnabled(false);

    this.bar = new EditBar({
      play: () => this.togglePlay(),
      scrub: (time, sample, phase) => this.scrub(time, sample, phase),
      hover: (time) => {
        this.hoverTime = time;
        this.sync();
      },
      select: (i) => this.selectWaypoint(i),
      add: () => this.add(),
      remove: () => this.remove(),
      setGripper: (state) => this.setGripper(state),
      undo: () => this.undo(),
      redo: () => this.redo(),
      toggleMode: () => this.setMode(this.scene.gizmo.mode === "translate" ? "rotate" : "translate"),
      submit: () => o.onSubmit(),
    });

    this.cleanups.push(this.model.subscribe(() => this.sync()));
    this.cleanups.push(bindShortcuts(document, (a) => this.shortcut(a)));
    this.bindPointer();
    this.bindOrbit();
    this.sync();
  }

  // -- commands ---------------------------------------------------------------------------
  selectWaypoint(i: number | null): void {
    this.stop();
    this.addHere = null;
    this.model.select(i);
    if (i !== null) this.mark("select");
  }

  /**
   * "+": at the interpolated point the worker clicked; else in the middle of the move after
   * the selected waypoint (before it, for the last) or of the move under the playhead; with a
   * single waypoint, a second one above it.
   */
  add(): void {
    if (this.o.readOnly) return;
    const m = this.model;
    const n = m.waypoints.length;
    const asked = this.addHere;
    this.attempt(() => {
      if (n === 1) {
        m.extend();
      } else if (asked) {
        m.insertAt(asked.segment, asked.u);
      } else if (m.selected !== null) {
        m.insertAt(Math.min(m.selected, n - 2), 0.5);
      } else {
        const { segment, u } = locate(m.playhead, n);
        m.insertAt(segment, u > 0 && u < 1 ? u : 0.5);
      }
      this.addHere = null;
      this.mark("add");
    });
  }

  remove(): void {
    if (this.o.readOnly) return;
    const i = this.model.selected;
    if (i === null) {
      this.o.toast.show("Select a waypoint to remove first.");
      return;
    }
    this.attempt(() => {
      this.model.remove(i);
      this.addHere = null;
      this.mark("remove");
    });
  }

  /** The selected waypoint's gripper state (the edit bar offers all three). */
  setGripper(state: Gripper): void {
    const i = this.model.selected;
    if (this.o.readOnly || i === null) return;
    this.attempt(() => {
      this.model.setGripper(i, state);
      this.mark("toggle");
    });
  }

  /** G, or a click on the gripper: the next state of the selected waypoint (open → closed → holding). */
  cycleGripper(): void {
    if (this.o.readOnly) return;
    let i = this.model.selected;
    if (i === null) {
      i = this.nearestKey(this.model.playhead);
      this.model.select(i);
    }
    const target = i;
    this.attempt(() => {
      const state = this.model.cycleGripper(target);
      this.o.toast.show(`Waypoint ${target + 1}: ${gripperText(state).label.toLowerCase()} — ${gripperText(state).explanation}.`);
      this.mark("toggle");
    });
  }

  undo(): void {
    if (this.o.readOnly) return;
    this.stop();
    this.addHere = null;
    this.model.undo();
  }

  redo(): void {
    if (this.o.readOnly) return;
    this.stop();
    this.addHere = null;
    this.model.redo();
  }

  /** Mark waypoint ``i`` as refused by the server: select it, ring it, until it changes. */
  flag(i: number | null): void {
    const w = i === null ? undefined : this.model.waypoints[i];
    this.flagged = i === null || !w ? null : { index: i, waypoint: w };
    if (i !== null && w) this.selectWaypoint(i);
    this.sync();
  }

  setMode(mode: GizmoMode): void {
    if (this.o.readOnly) return;
    this.scene.gizmo.setMode(mode);
    this.sync();
  }

  togglePlay(): void {
    if (this.playing) {
      this.stop();
      return;
    }
    this.playing = true;
    this.addHere = null;
    this.mark("play");
    this.model.select(null);
    if (this.model.playhead >= 1 - EPS) this.model.setPlayhead(0);
    this.lastFrame = 0;
    this.o.viewer.playing = true;
    this.o.viewer.animate(this.playStep);
    this.sync();
  }

  /** Show or hide the edit bar (a manual step other than the assignment's is context only). */
  setEditBarOpen(open: boolean): void {
    this.editBarOpen = open;
    this.bar.el.hidden = !open;
    this.scene.proxy.object.visible = open;
    this.scene.trail.object.visible = open;
    this.scene.gripper.object.visible = open;
    this.sync();
  }

  refresh(): void {
    this.sync();
  }

  setPointSize(mm: number): void {
    this.scene.setPointSize(mm);
  }

  /** Test hook: where to point the mouse, in page CSS pixels. */
  screenOf(kind: string, i?: number): ScreenPoint | null {
    if (kind === "waypoint") {
      const index = i ?? this.model.selected;
      const w = index === null || index === undefined ? undefined : this.model.waypoints[index];
      if (!w) return null;
      const world = new THREE.Vector3(...w.translation).applyMatrix4(this.scene.partGroup.matrixWorld);
      return this.o.viewer.screenOf(world);
    }
    if (kind === "gripper") return this.scene.gripperScreenPoint();
    if (kind === "gizmo") return this.scene.gizmo.index === null ? null : this.o.viewer.screenOf(this.scene.gizmo.worldPosition());
    const axis = kind.replace("gizmo-", "") as GizmoAxis;
    if (axis === "x" || axis === "y" || axis === "z") return this.scene.gizmo.screenOfAxis(axis);
    return null;
  }

  dispose(): void {
    this.stop();
    for (const c of this.cleanups.splice(0)) c();
    this.scene.dispose();
    this.bar.el.remove();
  }

  // -- internals --------------------------------------------------------------------------
  private attempt(fn: () => void): void {
    try {
      fn();
    } catch (error) {
      if (error instanceof EditError) this.o.toast.show(error.message);
      else throw error;
    }
  }

  private mark(move: TutorialMove): void {
    this.o.tutorial?.mark(move);
  }

  /**
   * A gizmo drag: the waypoint follows, up to the workspace's edge; there the gizmo stays on
   * the waypoint (not on the pointer) and a notice says why it stopped.
   */
  private setPose(position: THREE.Vector3, quaternion: THREE.Quaternion): void {
    const i = this.model.selected;
    if (i === null || this.o.readOnly) return;
    const t: Vec3 = [position.x, position.y, position.z];
    const q: Quat = [quaternion.x, quaternion.y, quaternion.z, quaternion.w];
    this.attempt(() => {
      const { clamped } = this.model.setPose(i, t, q);
      if (clamped.length === 0) return;
      this.scene.gizmo.snap(new THREE.Vector3(...this.model.waypoints[i]!.translation));
      const bound = this.model.limits.workspaceHalfExtentM;
      const notice =
        `Waypoint ${i + 1} stopped at the edge of the workspace: at most ${bound} m from the part ` +
        `along ${clamped.join(" and ")}. Move it back towards the part.`;
      if (notice !== this.limitNotice) this.o.toast.show(notice, 5000);
      this.limitNotice = notice;
    });
  }

  private timeline(): TimelineSample[] {
    return this.model.timeline();
  }

  private nearestKey(time: number): number {
    let best = 0;
    let d = Infinity;
    for (const s of this.timeline()) {
      if (s.key !== null && Math.abs(s.time - time) < d) {
        d = Math.abs(s.time - time);
        best = s.key;
      }
    }
    return best;
  }

  /** The timeline under the pointer: on a waypoint, select it; on a gray point, "+" may add
   * there (it shows when the point is clicked, not dragged over). */
  private scrub(time: number, sample: TimelineSample | null, phase: "start" | "move" | "end"): void {
    if (phase === "start") this.stop();
    const key = sample?.key ?? null;
    if (key !== null) {
      this.model.select(key);
      if (phase === "start") this.mark("select");
    } else {
      this.model.setPlayhead(sample?.time ?? time);
    }
    if (phase === "start") this.addHere = sample && sample.key === null ? sample : null;
    else if (this.addHere && sample !== this.addHere) this.addHere = null;
    this.sync();
  }

  private stop(): void {
    if (!this.playing) return;
    this.playing = false;
    this.o.viewer.playing = false;
    this.o.viewer.stopAnimation(this.playStep);
    this.sync();
  }

  private advance(now: number): boolean {
    if (!this.playing) return false;
    const duration = Math.min(10_000, Math.max(2_500, this.samples.length * 45));
    const dt = this.lastFrame === 0 ? 0 : Math.min(100, now - this.lastFrame);
    this.lastFrame = now;
    const t = Math.min(1, this.model.playhead + dt / duration);
    this.model.setPlayhead(t);
    if (t >= 1) {
      this.playing = false;
      this.o.viewer.playing = false;
      this.sync();
      return false;
    }
    return true;
  }

  private shortcut(action: ShortcutAction): boolean {
    const always: Partial<Record<ShortcutAction, () => void>> = {
      escape: () => {
        if (!this.o.onEscape()) this.selectWaypoint(null);
      },
      resetView: () => this.o.viewer.resetView(),
      play: () => this.togglePlay(),
    };
    const editing: Partial<Record<ShortcutAction, () => void>> = {
      prev: () => this.step(-1),
      next: () => this.step(1),
      add: () => this.add(),
      remove: () => this.remove(),
      toggle: () => this.cycleGripper(),
      undo: () => this.undo(),
      redo: () => this.redo(),
      translate: () => this.setMode("translate"),
      rotate: () => this.setMode("rotate"),
    };
    if (action === "help") return this.o.onHelp();
    const run = always[action] ?? (this.editBarOpen ? editing[action] : undefined);
    run?.();
    return run !== undefined;
  }

  /** Select the previous (-1) or next (+1) waypoint from the playhead. */
  private step(direction: -1 | 1): void {
    const t = this.model.playhead;
    const keys = this.timeline().filter((s) => s.key !== null);
    const pick = direction < 0 ? [...keys].reverse().find((s) => s.time < t - EPS) : keys.find((s) => s.time > t + EPS);
    const target = pick ?? (direction < 0 ? keys[0] : keys[keys.length - 1]);
    if (target?.key !== null && target?.key !== undefined) this.selectWaypoint(target.key);
  }

  private bindPointer(): void {
    const canvas = this.o.viewer.renderer.domElement;
    let down: { x: number; y: number; onGizmo: boolean; waypoints: readonly Waypoint[] } | null = null;
    const onDown = (e: PointerEvent): void => {
      if (e.button !== 0) return;
      down = { x: e.clientX, y: e.clientY, onGizmo: this.scene.gizmo.hovered || this.scene.gizmo.dragging, waypoints: this.model.waypoints };
    };
    const onUp = (e: PointerEvent): void => {
      const d = down;
      down = null;
      if (!d || !this.editBarOpen || Math.hypot(e.clientX - d.x, e.clientY - d.y) > 5) return;
      // A click on the gizmo that moved nothing is a click on its waypoint (and on those
      // at the same place: the next of them).
      if (d.onGizmo && this.model.waypoints !== d.waypoints) return;
      const hit = this.scene.pick(e);
      if (hit?.kind === "waypoint") this.pickWaypoint(hit.index, hit.together);
      else if (hit?.kind === "gripper") this.cycleGripper();
    };
    const onMove = (e: PointerEvent): void => {
      if (down || e.buttons !== 0) return;
      const hit = this.scene.pick(e);
      canvas.style.cursor = hit && !this.scene.gizmo.hovered ? "pointer" : "";
    };
    const handlers = { pointerdown: onDown, pointerup: onUp, pointermove: onMove } as const;
    for (const [type, fn] of Object.entries(handlers)) canvas.addEventListener(type, fn as EventListener);
    this.cleanups.push(() => {
      for (const [type, fn] of Object.entries(handlers)) canvas.removeEventListener(type, fn as EventListener);
      canvas.style.cursor = "";
    });
  }

  /**
   * A click on a waypoint's marker in 3D. Where several waypoints share the place (a change
   * of state in place), repeated clicks go through them in turn, and a notice says so.
   */
  private pickWaypoint(index: number, together: readonly number[]): void {
    if (together.length < 2) {
      this.selectWaypoint(index);
      return;
    }
    const at = this.model.selected === null ? -1 : together.indexOf(this.model.selected);
    const next = together[(at + 1) % together.length]!;
    this.selectWaypoint(next);
    const names = together.map((i) => `${i + 1} (${this.model.waypoints[i]!.gripper})`).join(", ");
    this.o.toast.show(`Waypoints ${names} are at the same place: waypoint ${next + 1} selected. Click again for the next.`);
  }

  private bindOrbit(): void {
    const orbit = this.o.viewer.orbit;
    let active = false;
    const start = (): void => {
      active = true;
    };
    const change = (): void => {
      if (active) this.mark("orbit");
    };
    const end = (): void => {
      active = false;
    };
    orbit.addEventListener("start", start);
    orbit.addEventListener("change", change);
    orbit.addEventListener("end", end);
    this.cleanups.push(() => {
      orbit.removeEventListener("start", start);
      orbit.removeEventListener("change", change);
      orbit.removeEventListener("end", end);
    });
  }

  /** Bring the 3D view and the edit bar up to date with the model. */
  private sync(): void {
    const m = this.model;
    const w = m.waypoints;
    if (this.flagged && w[this.flagged.index] !== this.flagged.waypoint) this.flagged = null; // edited: fixed
    const flagged = this.flagged?.index ?? null;
    if (w !== this.drawn.waypoints) {
      this.samples = this.timeline();
      this.smoothPoses = smooth(w);
      if (this.addHere && !this.samples.includes(this.addHere)) this.addHere = null;
    }
    if (w !== this.drawn.waypoints || m.selected !== this.drawn.selected || flagged !== this.drawn.flagged) {
      const drive = { poses: this.samples.map((x) => x.waypoint), times: this.samples.map((x) => x.time) };
      this.scene.setTrajectory(this.smoothPoses, w, m.selected, flagged, drive);
      this.drawn = { waypoints: w, selected: m.selected, flagged };
    }
    const selected = m.selected;
    const gizmoOn = selected !== null && !this.playing && !this.o.readOnly && this.editBarOpen;
    const sw = selected === null ? undefined : w[selected];
    if (gizmoOn && sw) {
      this.scene.gizmo.show(
        selected,
        new THREE.Vector3(...sw.translation),
        new THREE.Quaternion(sw.rotation[0], sw.rotation[1], sw.rotation[2], sw.rotation[3]),
      );
    } else {
      this.scene.gizmo.show(null);
    }
    const t = this.playing ? m.playhead : (this.hoverTime ?? m.playhead);
    this.scene.showAt(m.poseAt(t), t, true);

    const state: EditBarState = {
      samples: this.samples,
      selected,
      playhead: m.playhead,
      playing: this.playing,
      canUndo: m.canUndo,
      canRedo: m.canRedo,
      canAdd: m.canAdd,
      canRemove: m.canRemove(),
      removeHint:
        selected === null
          ? "Select a waypoint to remove it"
          : `A demonstration needs at least ${MIN_WAYPOINTS} waypoints: add one before removing this one`,
      addHere: this.addHere,
      flagged,
      mode: this.scene.gizmo.mode,
      readOnly: this.o.readOnly,
      submit: this.o.submitState(),
      selectedGripper: sw?.gripper ?? null,
    };
    this.bar.render(state);
  }
}
