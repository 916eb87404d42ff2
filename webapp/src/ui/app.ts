/**
 * The worker's flow: entry link → session (resumed on reload) → intro → the tutorial and
 * the tasks in order (each: load, edit, submit through the outbox) → completion.
 * MTurk preview shows a built-in example, read-only.
 */
import { ApiClient, ApiError, type AssignmentPayload, type EntryCreate, type ReportReason, type SessionPublic } from "../api/client";
import { submitChecks } from "../model/checks";
import { DraftStore, MemoryStorage, Outbox, flushOutbox, isPermanentFailure, submitThroughOutbox, type StorageLike } from "../model/drafts";
import { EditBarModel, EditError, limitsFromPayload, type SubmitWarning } from "../model/editbar";
import { isPreview, readEntry } from "../model/entry";
import { LeaseKeeper } from "../model/lease";
import type { Waypoint } from "../model/trajectory";
import { TutorialChecklist, type TutorialMove } from "../model/tutorial";
import { Viewer } from "../view/viewer";
import { DEFAULT_POINT_SIZE_MM } from "../view/pointcloud";
import { previewBanner } from "./banners";
import { completionPage } from "./completion";
import { ask, askReason, type Reason } from "./dialog";
import { h } from "./dom";
import { Editor, type SubmitState } from "./editor";
import { showIntro } from "./intro";
import { ManualPanel } from "./manualPanel";
import { previewAssignment } from "./previewDemo";
import { Shell } from "./shell";
import { TutorialPanel } from "./tutorialPanel";
import { exposeHooks, hooks } from "./testHooks";
import { loadPlan, maxSceneBytes } from "./sceneLod";
import { inWorkerWords } from "./serverErrors";

const NS = "robobarista";
const INTRO_KEY = `${NS}:intro-seen`;
const AUTO_RETRY_MS = 8000;
/** Marked once the first task's scene is drawn at the finest level the editor fetches. */
const SCENE_COMPLETE = "robobarista:scene-complete";
const ACTIVITY_EVENTS = ["pointerdown", "pointermove", "keydown", "wheel"] as const;
/** ``TaskReportCreate.comment``'s longest (the server refuses more). */
const MAX_COMMENT = 500;

const SKIP_REASONS: Reason<ReportReason>[] = [
  { value: "part_mismatch", label: "The highlighted part is not the one the instruction is about" },
  { value: "instruction_unclear", label: "I do not understand the instruction" },
  { value: "scene_problem", label: "I cannot see the part or the appliance well enough" },
  { value: "cannot_do", label: "I cannot make the gripper do it" },
  { value: "other", label: "Another reason" },
];
const PROBLEM_REASONS: Reason<ReportReason>[] = [
  { value: "part_mismatch", label: "The highlighted part does not match the instruction" },
  { value: "instruction_unclear", label: "The instruction is unclear or wrong" },
  { value: "scene_problem", label: "The scene looks wrong, or parts of it are missing" },
  { value: "editor_problem", label: "The editor does not work as it should" },
  { value: "other", label: "Something else" },
];

/** How an assignment ended: submitted, or skipped by the worker. */
type Outcome = "submitted" | "skipped";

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
      // Seen once per browser: a new tab or a reopened browser does not show it again.
      if (!this.local.getItem(INTRO_KEY)) {
        // The tutorial loads and renders behind the intro, ready when the worker starts.
        this.introOpen = true;
        void showIntro(this.root).then(() => {
          this.introOpen = false;
          this.local.setItem(INTRO_KEY, "1");
          this.updateReady();
        });
      }
    }
    const flushed = await flushOutbox(this.outbox, this.api);
    if (flushed.delivered.length > 0) session = await this.persist("Loading your session", () => this.api.session(session!.id));
    for (;;) {
      for (;;) {
        const next = session.assignments.find((a) => a.status === "open");
        if (!next || session.status === "completed") break;
        const outcome = await this.runAssignment(session, next.id);
        session = await this.persist("Loading your session", () => this.api.session(session!.id));
        this.confirm(session, next.id, outcome);
      }
      if (await this.finish(session)) return;
      // Completion was refused (too few demonstrations): back to the tasks still open.
      session = await this.persist("Loading your session", () => this.api.session(session!.id));
    }
  }

  // -- session ----------------------------------------------------------------------------
  /**
   * Enter (or, with the browser's session cookie, resume) the session of the link. Network
   * trouble is retried; a link the server refuses ends on a page that says what to do.
   */
  private async resume(entry: EntryCreate): Promise<SessionPublic | null> {
    for (;;) {
      try {
        const answer = await this.api.enter(entry);
        this.shell.error.hide();
        if (answer.mode === "preview" || !answer.session) {
          await this.runPreview();
          return null;
        }
        return answer.session;
      } catch (error) {
        if (error instanceof ApiError && !error.retryable) {
          this.refused(error);
          return null;
        }
        await this.waitForRetry(`Opening your session failed (${describe(error)})`);
      }
    }
  }

  /** The entry link was refused: one page with what happened and what to do, nothing else. */
  private refused(error: ApiError): void {
    this.viewer?.dispose();
    this.viewer = null;
    const invite = error.fields.find((f) => f.path[0] === "invite");
    if (error.status === 409 && /no task is left/.test(error.message)) {
      this.page("No task for you right now", `${capital(error.message)}.`, "If you think this is wrong, write to the study's organisers.");
    } else if (error.status === 409) {
      this.page("This link cannot be opened", `${capital(error.message)}.`, "Open the task again from the marketplace's page, with your own account.");
    } else if (invite && /expired/.test(invite.message)) {
      this.page("This link has expired", `${capital(invite.message)}.`, "Your earlier work is saved.");
    } else if (invite) {
      this.page(
        "This link does not work",
        "The invite code in this link is not one the study gave out: part of the link may be missing, or it was changed.",
        "Open the link again exactly as you received it (copy all of it), or ask the study's organisers for a new one.",
      );
    } else {
      this.page("This link cannot be opened", `The server refused it: ${error.message}.`, "Open the link again exactly as you received it, or ask the study's organisers for help.");
    }
  }

  /**
   * Complete the session and show its code; false when the server refuses (409: more
   * tasks need a demonstration), after telling the worker how many and why.
   */
  private async finish(session: SessionPublic): Promise<boolean> {
    this.shell.setLoading("Finishing…");
    let done: Awaited<ReturnType<ApiClient["complete"]>>;
    try {
      done = await this.persist("Finishing the session", () => this.api.complete(session.id), true, [409]);
    } catch (error) {
      if (!(error instanceof ApiError)) throw error;
      this.shell.setLoading(null);
      const open = session.assignments.some((a) => a.status === "open");
      await ask<null>(this.root, {
        testid: "completion-refused",
        title: "Not finished yet",
        body: [
          h("p", {}, `${capital(error.message)}.`),
          h("p", { class: "muted small" }, open ? "Your work so far is saved. The tasks still open come next." : "Your work so far is saved. Try again in a moment; if this stays, write to the study's organisers."),
        ],
        answers: [{ value: null, label: open ? "Back to the tasks" : "Try again", testid: "completion-refused-ok", primary: true }],
        cancel: null,
      });
      return false;
    }
    this.disposeEditor();
    this.viewer?.dispose();
    this.viewer = null;
    hooks.ready = false;
    this.root.replaceChildren(completionPage(done));
    return true;
  }

  // -- one assignment ---------------------------------------------------------------------
  /** The skip was refused: say why; the worker goes back to the task. */
  private async cannotSkip(text: string): Promise<void> {
    await ask<null>(this.root, {
      testid: "skip-refused",
      title: "This task cannot be skipped",
      body: [h("p", {}, text), h("p", { class: "muted small" }, "Do what you can and submit it. If something is wrong with the task, use “Report a problem” as well: the organisers read every report.")],
      answers: [{ value: null, label: "Back to the task", testid: "skip-refused-ok", primary: true }],
      cancel: null,
    });
  }

  private async runAssignment(session: SessionPublic, id: number): Promise<Outcome> {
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
      return await this.editAssignment(id, payload, session.skips_left, session.demonstrations_needed);
    } finally {
      window.clearInterval(heartbeat);
      if (this.lease === lease) this.lease = null;
    }
  }

  private async editAssignment(id: number, payload: AssignmentPayload, skipsLeft: number, demonstrationsNeeded: number): Promise<Outcome> {
    this.shell.setLoading("Loading the scene…");
    // The coarsest level first: the appliance is on the screen at once; the finer one follows.
    const [coarse = 0, finer] = loadPlan(payload.scene, maxSceneBytes(window.location.search));
    hooks.sceneComplete = false;
    const ply = await this.persist("Loading the scene", () => this.api.scene(id, coarse));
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

    return new Promise<Outcome>((resolve) => {
      let busy = false;
      const submitState = (): SubmitState => {
        if (busy) return { enabled: false, label: "Submitting…", hint: "" };
        if (tutorial && !tutorial.allDone) return { enabled: false, label: "Submit", hint: "Finish the checklist first" };
        return { enabled: true, label: payload.kind === "tutorial" ? "Submit & start" : "Submit", hint: "" };
      };
      const finished = (outcome: Outcome): void => {
        this.drafts.clear(id);
        this.local.removeItem(tutorialKey);
        resolve(outcome);
      };
      const submit = async (): Promise<void> => {
        if (busy || !submitState().enabled) return;
        busy = true;
        editor.refresh();
        try {
          const overridden = await this.checkBeforeSubmit(payload, model, tutorial !== null);
          if (overridden === null) return;
          const duration = (Date.now() - startedAt) / 1000;
          await this.deliver(id, (key) => model.demonstration(key, duration, overridden));
          finished("submitted");
        } catch (error) {
          const words = inWorkerWords(error);
          editor.flag(words.waypoint);
          this.shell.error.show(`The server did not accept this demonstration. ${words.text}. Fix it, then submit again.`);
        } finally {
          busy = false;
          if (this.editor === editor) editor.refresh();
        }
      };
      const skip = async (): Promise<void> => {
        if (skipsLeft === 0) {
          await this.cannotSkip(`This session needs a demonstration of at least ${demonstrationsNeeded} of its tasks, so you cannot skip more of them.`);
          return;
        }
        const why = await askReason(this.root, {
          testid: "skip-dialog",
          title: "Skip this task?",
          intro: `You will go on to the next task; this one will not come back. You may skip ${skipsLeft} more task${skipsLeft === 1 ? "" : "s"} of this session. Why do you skip it?`,
          reasons: SKIP_REASONS,
          send: "Skip the task",
          maxComment: MAX_COMMENT,
        });
        if (!why) return;
        try {
          await this.persist("Skipping the task", () => this.api.skip(id, why), true, [409]);
        } catch (error) {
          if (!(error instanceof ApiError)) throw error;
          await this.cannotSkip(`${capital(error.message)}.`);
          return;
        }
        finished("skipped");
      };
      const report = async (): Promise<void> => {
        const why = await askReason(this.root, {
          testid: "report-dialog",
          title: "Report a problem",
          intro: "What is wrong with this task? The study's organisers read every report.",
          reasons: PROBLEM_REASONS,
          send: "Send the report",
          maxComment: MAX_COMMENT,
        });
        if (!why) return;
        await this.persist("Sending the report", () => this.api.reportProblem(id, why));
        this.shell.toast.show(
          payload.kind === "task"
            ? "Thank you: your report is sent. Go on with this task, or skip it."
            : "Thank you: your report is sent. Go on with the tutorial.",
          6000,
        );
      };
      const editor = this.mountEditor(payload, ply, model, tutorial, false, submitState, () => void submit(), {
        skip: payload.kind === "task" ? () => void skip() : null,
        report: () => void report(),
      });
      void this.refineScene(id, finer, editor);
      model.subscribe(() => this.drafts.save(id, { ...model.toDraft(), startedAt }));
      tutorial?.subscribe(() => {
        this.local.setItem(tutorialKey, JSON.stringify(tutorial.doneMoves));
        editor.refresh();
      });
      this.drafts.save(id, { ...model.toDraft(), startedAt });
    });
  }

  /** Resolves once the viewer has drawn a frame and the browser has had a turn to show it. */
  private firstFrame(): Promise<void> {
    const viewer = this.viewer;
    if (!viewer) return Promise.resolve();
    return new Promise((resolve) => {
      const stop = viewer.onAfterRender(() => {
        stop();
        window.setTimeout(resolve, 0);
      });
      viewer.requestRender();
    });
  }

  /**
   * Draw the scene from the finer level of detail ``lod`` once it has come (none: the coarse
   * one is all), fetched after the coarse one is on the screen so that nothing delays that
   * first frame. A failure keeps the coarse level: the task can be done with it.
   */
  private async refineScene(id: number, lod: number | undefined, editor: Editor): Promise<void> {
    try {
      if (lod === undefined) return;
      await this.firstFrame();
      if (this.editor !== editor) return;
      const ply = await this.api.scene(id, lod);
      if (this.editor === editor) editor.scene.refine(ply);
    } catch {
      // the coarse level stays
    } finally {
      if (this.editor === editor) {
        hooks.sceneComplete = true;
        if (performance.getEntriesByName(SCENE_COMPLETE).length === 0) performance.mark(SCENE_COMPLETE);
      }
    }
  }

  /**
   * The checks before submitting (``model/checks.ts``): a refusal sends the worker back to the
   * editor; warnings can be overridden. The overridden warnings, or null to keep editing. The
   * tutorial is practice: only refusals.
   */
  private async checkBeforeSubmit(payload: AssignmentPayload, model: EditBarModel, practice: boolean): Promise<SubmitWarning[] | null> {
    const checks = submitChecks({
      waypoints: model.waypoints,
      seed: model.seeded,
      partPoints: payload.part.points,
      nearPartM: payload.checks.near_part_m,
      unchangedSeedM: payload.checks.unchanged_seed_m,
      unchangedSeedDeg: payload.checks.unchanged_seed_deg,
      partName: partName(payload),
    }).filter((c) => c.blocking || !practice);
    if (checks.length === 0) return [];
    const refusal = checks.find((c) => c.blocking);
    if (refusal) {
      await ask(this.root, {
        testid: "submit-refused",
        title: "Not yet",
        body: [h("p", {}, refusal.message)],
        answers: [{ value: null, label: "Back to editing", testid: "keep-editing", primary: true }],
        cancel: null,
      });
      return null;
    }
    const warnings = checks.map((c) => c.code as SubmitWarning);
    return ask<SubmitWarning[] | null>(this.root, {
      testid: "submit-warnings",
      title: "Before you submit",
      body: [
        h("ul", { class: "warnings" }, ...checks.map((c) => h("li", { "data-testid": `warning-${c.code}` }, c.message))),
        h("p", { class: "muted small" }, "Submit anyway only if you are sure the gripper does what the instruction says."),
      ],
      answers: [
        { value: null, label: "Keep editing", testid: "keep-editing", primary: true },
        { value: warnings, label: "Submit anyway", testid: "submit-anyway" },
      ],
      cancel: null,
    });
  }

  /** The confirmation after an assignment: saved (or skipped), and how far the session is. */
  private confirm(session: SessionPublic, id: number, outcome: Outcome): void {
    const tasks = session.assignments.filter((a) => a.kind === "task");
    const done = tasks.filter((a) => a.status !== "open").length;
    const tutorial = session.assignments.find((a) => a.id === id)?.kind === "tutorial";
    const text =
      outcome === "skipped"
        ? `Skipped. ${done} of ${tasks.length} tasks done.`
        : tutorial
          ? "Saved: the tutorial is done. Now the tasks."
          : `Saved. ${done} of ${tasks.length} tasks done.`;
    this.shell.toast.show(`✓ ${text}`, 4000, "success");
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
    actions: { skip: (() => void) | null; report: (() => void) | null } = { skip: null, report: null },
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
    const manual = new ManualPanel(payload.object.display_name, payload.manual.steps, payload.manual.step, (i) => {
      manual.select(i);
      this.showStep(payload, manual, editor);
    });
    const panels: HTMLElement[] = [manual.el, this.jobPanel(payload, actions)];
    if (tutorial) panels.push(new TutorialPanel(tutorial).el);
    this.shell.side.replaceChildren(...panels);
    this.shell.barSlot.replaceChildren(editor.bar.el);
    this.showStep(payload, manual, editor);
    this.shell.setLoading(null);

    hooks.model = () => (this.editor === editor ? model : null);
    hooks.assignmentId = () => (this.editor === editor ? payload.id : null);
    hooks.screenOf = (kind, i) => (this.editor === editor ? editor.screenOf(kind, i) : null);
    hooks.framing = () => (this.editor === editor ? editor.scene.framing() : null);
    hooks.colours = () => (this.editor === editor ? editor.scene.colours() : null);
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
    this.shell.setInstruction(step?.instruction ?? payload.instruction, steps.length > 1 ? `Step ${manual.current + 1} of ${steps.length}` : null);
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

  /** "Your job": where the path comes from, what to do; skip the task, report a problem. */
  private jobPanel(payload: AssignmentPayload, actions: { skip: (() => void) | null; report: (() => void) | null }): HTMLElement {
    const from: Record<string, string> = {
      other_object_same_fold: "another appliance's similar part",
      expert_same_object: "an expert's demonstration",
      crowd_same_object: "another worker's demonstration",
      default: "a plain approach",
    };
    const buttons = [
      actions.skip ? h("button", { type: "button", class: "link-button", "data-testid": "skip-task", onclick: actions.skip }, "Skip this task") : null,
      actions.report ? h("button", { type: "button", class: "link-button", "data-testid": "report-problem", onclick: actions.report }, "Report a problem") : null,
    ];
    return h(
      "section",
      { class: "panel note", "data-testid": "your-job" },
      h("h2", {}, "Your job"),
      h(
        "p",
        { class: "small" },
        `The path starts from ${from[payload.seed.case] ?? "a suggestion"}. `,
        "Make the gripper do what the instruction says to the ",
        h("strong", { class: "part-name" }, partName(payload)),
        " (in blue); play it to check, then submit.",
      ),
      buttons.some(Boolean) ? h("div", { class: "job-actions" }, ...buttons) : null,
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
    hooks.framing = () => null;
    hooks.colours = () => null;
  }

  // -- errors -----------------------------------------------------------------------------
  /**
   * Run `fn` until it succeeds, showing the error with a retry button in between; an
   * answer with one of the `statuses` given (the caller's to handle) is thrown at once.
   */
  private async persist<T>(what: string, fn: () => Promise<T>, autoRetry = true, statuses: number[] = []): Promise<T> {
    for (;;) {
      try {
        const value = await fn();
        this.shell.error.hide();
        return value;
      } catch (error) {
        if (error instanceof ApiError && statuses.includes(error.status)) throw error;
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

  /** A page instead of the editor: what happened and what to do (no spinner, no retry). */
  private page(title: string, text: string, todo = "Please open the link you were given again."): void {
    hooks.ready = false;
    this.root.replaceChildren(
      h(
        "main",
        { class: "page", "data-testid": "error-page" },
        h("div", { class: "card", role: "alert" }, h("h1", {}, title), h("p", {}, text || todo), text ? h("p", { class: "todo" }, todo) : null),
      ),
    );
  }
}

/** The seeded waypoints; the model checks their shape (3 + 4 numbers) itself. */
function seedOf(payload: AssignmentPayload): Waypoint[] {
  return payload.seed.waypoints as Waypoint[];
}

/** The target part as the worker reads it ("handle", not "part_2"). */
function partName(payload: AssignmentPayload): string {
  return (payload.part.label ?? payload.part.name).replaceAll("_", " ");
}

function capital(text: string): string {
  return text.charAt(0).toUpperCase() + text.slice(1);
}

function describe(error: unknown): string {
  if (error instanceof ApiError) return error.message;
  if (error instanceof Error) return error.message;
  return String(error);
}
