/**
 * The worker's flow: entry link → session (resumed on reload) → intro → the tutorial and
 * the tasks in order (each: load, edit, submit through the outbox) → completion.
 * MTurk preview shows a built-in example, read-only.
 */
import { ApiClient, ApiError, type AssignmentPayload, type EntryCreate, type SessionPublic } from "../api/client";
import { DraftStore, MemoryStorage, Outbox, flushOutbox, isPermanentFailure, submitThroughOutbox, type StorageLike } from "../model/drafts";
import { EditBarModel, EditError, limitsFromPayload } from "../model/editbar";
import { isPreview, readEntry } from "../model/entry";
import { LeaseKeeper } from "../model/lease";
import type { Waypoint } from "../model/trajectory";
import { TutorialChecklist, type TutorialMove } from "../model/tutorial";
import { Viewer } from "../view/viewer";
import { DEFAULT_POINT_SIZE_MM } from "../view/pointcloud";
import { previewBanner } from "./banners";
import { completionPage } from "./completion";
import { h } from "./dom";
import { Editor, type SubmitState } from "./editor";
import { showIntro } from "./intro";
import { ManualPanel } from "./manualPanel";
import { previewAssignment } from "./previewDemo";
import { Shell } from "./shell";
import { TutorialPanel } from "./tutorialPanel";
import { exposeHooks, hooks } from "./testHooks";
import { chooseLod, maxSceneBytes } from "./sceneLod";

const NS = "robobarista";
const INTRO_KEY = `${NS}:intro-seen`;
const AUTO_RETRY_MS = 8000;
const ACTIVITY_EVENTS = ["pointerdown", "pointermove", "keydown", "wheel"] as const;

function storage(kind: "localStorage" | "sessionStorage"): Storage | null {
  try {
    const s = window[kind];
    s.setItem(`${NS}:probe`, "1");
    s.removeItem(`${NS}:probe`);
    return s;
  } catch {
    return null;
  }
}

function readJson<T>(s: Storage | null, key: string): T | null {
  try {
    const text = s?.getItem(key);
    return text ? (JSON.parse(text) as T) : null;
  } catch {
    return null;
  }
}

export class App {
  private readonly shell = new Shell();
  private readonly local: StorageLike;
  private readonly drafts: DraftStore;
  private readonly outbox: Outbox;
  private readonly session = storage("sessionStorage");
  private readonly api: ApiClient;
  private viewer: Viewer | null = null;
  private editor: Editor | null = null;
  private pointSizeMm = DEFAULT_POINT_SIZE_MM;
  private introOpen = false;
  /** The current editor's scene has been rendered. */
  private shown = false;
  /** The open task's reservation, renewed while the worker is active. */
  private lease: LeaseKeeper | null = null;

  constructor(private readonly root: HTMLElement) {
    const local = storage("localStorage");
    this.local = local ?? new MemoryStorage();
    this.drafts = new DraftStore(this.local, NS);
    this.outbox = new Outbox(this.local, NS);
    this.api = new ApiClient({
      onRetry: (attempt, error) =>
        this.shell.error.show(`Connection problem (${describe(error)}). Retrying… (attempt ${attempt + 1}). Your work is saved.`),
    });
    exposeHooks();
    for (const name of ACTIVITY_EVENTS) {
      window.addEventListener(name, () => this.lease?.noteActivity(Date.now()), { passive: true, capture: true });
    }
  }

  async start(): Promise<void> {
    const read = readEntry(window.location.search);
    if (!read.ok) {
      this.page("This link is incomplete", read.problem);
      return;
    }
    const entry = read.entry;
    this.mountShell();
    this.shell.setLoading("Opening your session…");
    if (isPreview(entry)) {
      await this.runPreview();
      return;
    }
    let session = await this.resume(entry);
    if (!session) return;
    if (session.status !== "completed" && session.assignments.some((a) => a.kind === "tutorial" && a.status === "open")) {
      if (!this.session?.getItem(INTRO_KEY)) {
        // The tutorial loads and renders behind the intro, ready when the worker starts.
        this.introOpen = true;
        void showIntro(this.root).then(() => {
          this.introOpen = false;
          this.session?.setItem(INTRO_KEY, "1");
          this.updateReady();
        });
      }
    }
    const flushed = await flushOutbox(this.outbox, this.api);
    if (flushed.delivered.length > 0) session = await this.persist("Loading your session", () => this.api.session(session!.id));
    for (;;) {
      const next = session.assignments.find((a) => a.status === "open");
      if (!next || session.status === "completed") break;
      await this.runAssignment(session, next.id);
      session = await this.persist("Loading your session", () => this.api.session(session!.id));
    }
    await this.finish(session.id);
  }

  // -- session ----------------------------------------------------------------------------
  /** Enter (or, with the browser's session cookie, resume) the session of the link. */
  private async resume(entry: EntryCreate): Promise<SessionPublic | null> {
    const answer = await this.persist("Opening your session", () => this.api.enter(entry), false);
    if (!answer) return null;
    if (answer.mode === "preview" || !answer.session) {
      await this.runPreview();
      return null;
    }
    return answer.session;
  }

  private async finish(sessionId: number): Promise<void> {
    this.shell.setLoading("Finishing…");
    const done = await this.persist("Finishing the session", () => this.api.complete(sessionId));
    this.disposeEditor();
    this.viewer?.dispose();
    this.viewer = null;
    hooks.ready = false;
    this.root.replaceChildren(completionPage(done));
  }

  // -- one assignment ---------------------------------------------------------------------
  private async runAssignment(session: SessionPublic, id: number): Promise<void> {
    hooks.ready = false;
    this.disposeEditor();
    this.showProgress(session, id);
    this.shell.setLoading("Loading the task…");
    const payload = await this.persist("Loading the task", () => this.api.assignment(id));
    const lease = new LeaseKeeper(payload.lease_s, Date.now());
    this.lease = lease;
    const heartbeat = window.setInterval(() => {
      if (this.lease !== lease || !lease.due()) return;
      lease.renewed(Date.now());
      this.api.heartbeat(id).catch(() => undefined); // a missed beat only shortens the hold
    }, lease.intervalMs);
    try {
      await this.editAssignment(id, payload);
    } finally {
      window.clearInterval(heartbeat);
      if (this.lease === lease) this.lease = null;
    }
  }

  private async editAssignment(id: number, payload: AssignmentPayload): Promise<void> {
    this.shell.setLoading("Loading the scene…");
    const ply = await this.persist("Loading the scene", () => this.api.scene(id, chooseLod(payload.scene, maxSceneBytes(window.location.search))));
    const limits = limitsFromPayload(payload.limits);
    const seed = seedOf(payload);
    const draft = this.drafts.load(id);
    let model: EditBarModel;
    try {
      model = draft ? EditBarModel.fromDraft(draft, limits) : new EditBarModel(seed, limits);
    } catch (error) {
      if (!(error instanceof EditError)) throw error;
      model = new EditBarModel(seed, limits);
    }
    const startedAt = draft?.startedAt ?? Date.now();
    const tutorialKey = `${NS}:tutorial:${id}`;
    const tutorial =
      payload.kind === "tutorial" ? new TutorialChecklist(readJson<TutorialMove[]>(this.local as Storage, tutorialKey) ?? []) : null;

    await new Promise<void>((resolve) => {
      let busy = false;
      const submitState = (): SubmitState => {
        if (busy) return { enabled: false, label: "Submitting…", hint: "" };
        if (tutorial && !tutorial.allDone) return { enabled: false, label: "Submit", hint: "Finish the checklist first" };
        return { enabled: true, label: payload.kind === "tutorial" ? "Submit & start" : "Submit", hint: "" };
      };
      const submit = async (): Promise<void> => {
        if (busy || !submitState().enabled) return;
        busy = true;
        editor.refresh();
        const duration = (Date.now() - startedAt) / 1000;
        try {
          await this.deliver(id, (key) => model.demonstration(key, duration));
          this.drafts.clear(id);
          this.local.removeItem(tutorialKey);
          resolve();
        } catch (error) {
          this.shell.error.show(`The server refused this demonstration: ${describe(error)}`, () => {
            this.shell.error.hide();
            void submit();
          });
        } finally {
          busy = false;
          if (this.editor === editor) editor.refresh();
        }
      };
      const editor = this.mountEditor(payload, ply, model, tutorial, false, submitState, () => void submit());
      model.subscribe(() => this.drafts.save(id, { ...model.toDraft(), startedAt }));
      tutorial?.subscribe(() => {
        this.local.setItem(tutorialKey, JSON.stringify(tutorial.doneMoves));
        editor.refresh();
      });
      this.drafts.save(id, { ...model.toDraft(), startedAt });
    });
  }

  /** Submit through the outbox; network trouble is retried (same key) until it goes through. */
  private async deliver(id: number, build: Parameters<typeof submitThroughOutbox>[3]): Promise<void> {
    for (;;) {
      try {
        await submitThroughOutbox(this.outbox, this.api, id, build);
        this.shell.error.hide();
        return;
      } catch (error) {
        if (isPermanentFailure(error)) throw error;
        await this.waitForRetry(`Could not send your demonstration (${describe(error)}). It is saved and will be sent again`);
      }
    }
  }

  // -- preview ----------------------------------------------------------------------------
  private async runPreview(): Promise<void> {
    this.shell.banners.prepend(previewBanner());
    this.shell.kindBadge.hidden = false;
    this.shell.kindBadge.textContent = "Preview";
    this.shell.progress.textContent = "0 of 10";
    const { payload, ply } = previewAssignment();
    const model = new EditBarModel(seedOf(payload), limitsFromPayload(payload.limits));
    this.mountEditor(payload, ply, model, null, true, () => ({ enabled: false, label: "Submit", hint: "Accept the HIT to start" }), () => undefined);
  }

  // -- mounting ---------------------------------------------------------------------------
  private mountShell(): void {
    this.root.replaceChildren(this.shell.el);
    const viewer = new Viewer(this.shell.viewerBox);
    this.viewer = viewer;
    hooks.frames = () => viewer.framesRendered;
    hooks.frameLog = () => viewer.detail.log;
    hooks.scenePoints = () => viewer.detail.pointTotal;
    hooks.getAdaptive = () => viewer.detail.enabled;
    hooks.setAdaptive = (on) => {
      viewer.detail.enabled = on;
      viewer.requestRender();
    };
    this.shell.resetView.addEventListener("click", () => this.viewer?.resetView());
    this.shell.pointSize.addEventListener("input", () => {
      this.pointSizeMm = Number(this.shell.pointSize.value);
      this.editor?.setPointSize(this.pointSizeMm);
    });
    hooks.model = () => null;
  }

  private mountEditor(
    payload: AssignmentPayload,
    ply: ArrayBuffer,
    model: EditBarModel,
    tutorial: TutorialChecklist | null,
    readOnly: boolean,
    submitState: () => SubmitState,
    onSubmit: () => void,
  ): Editor {
    const viewer = this.viewer!;
    const editor = new Editor({
      viewer,
      payload,
      ply,
      model,
      readOnly,
      tutorial,
      toast: this.shell.toast,
      pointSizeMm: this.pointSizeMm,
      submitState,
      onSubmit,
      onHelp: () => {
        this.shell.help.toggle();
        return true;
      },
      onEscape: () => {
        if (!this.shell.help.visible) return false;
        this.shell.help.hide();
        return true;
      },
    });
    this.editor = editor;
    const manual = new ManualPanel(payload.manual.name, payload.manual.steps, payload.manual.step, (i) => {
      manual.select(i);
      this.showStep(payload, manual, editor);
    });
    const panels: HTMLElement[] = [manual.el];
    if (tutorial) panels.push(new TutorialPanel(tutorial).el);
    panels.push(this.seedNote(payload));
    this.shell.side.replaceChildren(...panels);
    this.shell.barSlot.replaceChildren(editor.bar.el);
    this.showStep(payload, manual, editor);
    this.shell.setLoading(null);

    hooks.model = () => (this.editor === editor ? model : null);
    hooks.assignmentId = () => (this.editor === editor ? payload.id : null);
    hooks.screenOf = (kind, i) => (this.editor === editor ? editor.screenOf(kind, i) : null);
    const stop = viewer.onAfterRender(() => {
      stop();
      if (this.editor !== editor) return;
      if (performance.getEntriesByName("robobarista:first-render").length === 0) performance.mark("robobarista:first-render");
      this.shown = true;
      this.updateReady();
    });
    viewer.requestRender();
    return editor;
  }

  private showStep(payload: AssignmentPayload, manual: ManualPanel, editor: Editor): void {
    const steps = payload.manual.steps;
    const step = steps[manual.current];
    this.shell.instruction.textContent = step?.instruction ?? payload.instruction;
    editor.setEditBarOpen(manual.isEditable);
    const existing = this.shell.barSlot.querySelector(".context-note");
    existing?.remove();
    if (!manual.isEditable) {
      const back = h("button", { type: "button", class: "secondary" }, `Back to step ${payload.manual.step + 1}`);
      back.addEventListener("click", () => {
        manual.select(payload.manual.step);
        this.showStep(payload, manual, editor);
      });
      this.shell.barSlot.append(
        h(
          "div",
          { class: "context-note", role: "status" },
          h("span", {}, `Step ${manual.current + 1} is shown for context. This task is step ${payload.manual.step + 1}.`),
          back,
        ),
      );
    }
  }

  private seedNote(payload: AssignmentPayload): HTMLElement {
    const from: Record<string, string> = {
      other_object_same_fold: "another appliance's similar part",
      expert_same_object: "an expert's demonstration",
      crowd_same_object: "another worker's demonstration",
      default: "a plain approach",
    };
    return h(
      "section",
      { class: "panel note" },
      h("h2", {}, "Your job"),
      h(
        "p",
        { class: "small" },
        `The gripper path starts from ${from[payload.seed.case] ?? "a suggestion"}. `,
        "Fix it so that the gripper does exactly what the highlighted instruction says to the ",
        h("strong", { class: "part-name" }, (payload.part.label ?? payload.part.name).replaceAll("_", " ")),
        " (highlighted in blue). Then press play to check it and submit.",
      ),
    );
  }

  private showProgress(session: SessionPublic, id: number): void {
    const tasks = session.assignments.filter((a) => a.kind === "task");
    const current = session.assignments.find((a) => a.id === id);
    const n = current?.kind === "task" ? tasks.findIndex((a) => a.id === id) + 1 : 0;
    this.shell.progress.textContent = `${n} of ${tasks.length}`;
    this.shell.kindBadge.hidden = current?.kind !== "tutorial";
    this.shell.kindBadge.textContent = "Tutorial";
  }

  /** Ready for the worker: the scene is on screen and no intro is in the way. */
  private updateReady(): void {
    hooks.ready = this.editor !== null && this.shown && !this.introOpen;
  }

  private disposeEditor(): void {
    this.editor?.dispose();
    this.editor = null;
    this.shown = false;
    hooks.ready = false;
    hooks.model = () => null;
    hooks.assignmentId = () => null;
    hooks.screenOf = () => null;
  }

  // -- errors -----------------------------------------------------------------------------
  /** Run `fn` until it succeeds, showing the error with a retry button in between. */
  private async persist<T>(what: string, fn: () => Promise<T>, autoRetry = true): Promise<T> {
    for (;;) {
      try {
        const value = await fn();
        this.shell.error.hide();
        return value;
      } catch (error) {
        if (error instanceof ApiError && !error.retryable) {
          await this.waitForRetry(`${what} failed: ${describe(error)}`, false);
        } else {
          await this.waitForRetry(`${what} failed (${describe(error)})`, autoRetry);
        }
      }
    }
  }

  /** Show the error banner; resolves on "Retry now" or, if `auto`, after a few seconds. */
  private waitForRetry(message: string, auto = true): Promise<void> {
    return new Promise((resolve) => {
      let timer = 0;
      const go = (): void => {
        window.clearTimeout(timer);
        this.shell.error.show(`${message}. Retrying…`);
        resolve();
      };
      this.shell.error.show(auto ? `${message}. Retrying in ${AUTO_RETRY_MS / 1000} s.` : `${message}.`, go);
      if (auto) timer = window.setTimeout(go, AUTO_RETRY_MS);
    });
  }

  private page(title: string, text: string): void {
    this.root.replaceChildren(
      h("main", { class: "page" }, h("div", { class: "card" }, h("h1", {}, title), h("p", {}, text || "Please open the link you were given again."))),
    );
  }
}

/** The seeded waypoints; the model checks their shape (3 + 4 numbers) itself. */
function seedOf(payload: AssignmentPayload): Waypoint[] {
  return payload.seed.waypoints as Waypoint[];
}

function describe(error: unknown): string {
  if (error instanceof ApiError) return error.message;
  if (error instanceof Error) return error.message;
  return String(error);
}
