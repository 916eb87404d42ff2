/**
 * Expert mode: the worker's editor (the same Editor, edit bar and model) on one task, with
 * no session and no tutorial. It starts from the task's crowd consensus τ* or a neutral
 * approach; Submit stores an expert demonstration (``POST /admin/expert/tasks/{step}/
 * demonstrations``), which the quality view then shows as the task's gold standard and
 * the export writes under ``objNNN/expert/``. Labellers and owners may record one.
 */
import type { ExpertStart, ExpertTask } from "../../api/admin";
import { EditBarModel, limitsFromPayload } from "../../model/editbar";
import type { Waypoint } from "../../model/trajectory";
import { h } from "../../ui/dom";
import { Editor, type SubmitState } from "../../ui/editor";
import { chooseLod } from "../../ui/sceneLod";
import { DEFAULT_POINT_SIZE_MM } from "../../view/pointcloud";
import { adminHooks } from "../hooks";
import { nextFrame, type Page, type PageContext } from "../page";

function newKey(): string {
  const bytes = new Uint8Array(12);
  crypto.getRandomValues(bytes);
  return `expert-${Array.from(bytes, (b) => b.toString(16).padStart(2, "0")).join("")}`;
}

export function expertPage(ctx: PageContext, stepId: number, start: ExpertStart = "consensus"): Page {
  const { api } = ctx;
  let editor: Editor | null = null;
  let model: EditBarModel | null = null;
  let task: ExpertTask | null = null;
  let busy = false;
  let disposed = false;
  const key = newKey(); // one per opening: a retried submit stores it once
  const startedAt = Date.now();

  const side = h("aside", { class: "side wide", "aria-label": "Expert demonstration" });
  const viewerBox = h("div", { class: "viewer", "data-testid": "viewer" });
  const barSlot = h("div", { class: "bar-slot" });
  const loading = h("div", { class: "loading", role: "status" }, h("div", { class: "spinner", "aria-hidden": "true" }), h("span", {}, "Loading the task…"));
  const el = h(
    "div",
    { class: "page-3d page-expert", "data-testid": "page-expert" },
    side,
    h("div", { class: "expert-stage" }, h("div", { class: "stage" }, viewerBox, loading), barSlot),
  );
  const view = ctx.viewer(viewerBox);
  const viewer = view.viewer;
  adminHooks.framesRendered = () => viewer.framesRendered;

  const submitState = (): SubmitState => (busy ? { enabled: false, label: "Saving…", hint: "" } : { enabled: true, label: "Save as expert", hint: "" });

  const submit = async (): Promise<void> => {
    if (busy || !model || !task) return;
    busy = true;
    editor?.refresh();
    try {
      const waypoints = model.waypoints.map((w) => ({ gripper: w.gripper, translation: [...w.translation], rotation: [...w.rotation] }));
      const saved = await api.recordExpert(stepId, { idempotency_key: key, waypoints, start: task.start, duration_s: (Date.now() - startedAt) / 1000 });
      ctx.toast.show(`Expert demonstration ${saved.uuid.slice(0, 8)} saved: the task is gold now.`, 5000);
      ctx.navigate({ page: "task", id: stepId });
    } catch (error) {
      ctx.fail(error);
    } finally {
      busy = false;
      if (!disposed) editor?.refresh();
    }
  };

  const renderSide = (t: ExpertTask): void => {
    const startSelect = h(
      "select",
      { "data-testid": "expert-start", "aria-label": "Start from" },
      h("option", { value: "consensus", selected: t.start === "consensus" }, "the crowd consensus τ*"),
      h("option", { value: "neutral", selected: t.start === "neutral" }, "a neutral approach"),
    );
    startSelect.addEventListener("change", () => {
      const next = startSelect.value as ExpertStart;
      void reload(next);
    });
    side.replaceChildren(
      h(
        "section",
        { class: "panel" },
        h("p", { class: "small" }, h("a", { href: `#/quality/tasks/${stepId}` }, "← the task's quality view")),
        h("span", { class: "kind-badge" }, "Expert mode"),
        h("h1", { class: "task-title", "data-testid": "expert-instruction" }, t.instruction),
        h("p", { class: "muted small" }, `${t.object} · ${t.manual.name} step ${t.manual.step + 1} · ${t.part.name}${t.part.label ? ` (${t.part.label})` : ""}`),
        h("label", { class: "field" }, h("span", { class: "field-label" }, "Start from"), startSelect),
        h(
          "p",
          { class: "small", "data-testid": "expert-start-note" },
          t.start === "consensus" ? `Starting from the crowd's consensus (demonstration ${t.start_demonstration_id}).` : "Starting from a neutral approach above the part.",
        ),
        h("p", { class: "small muted" }, `${t.experts.length} expert demonstration(s) so far. No session and no tutorial: edit the trajectory, play it, then “Save as expert”.`),
      ),
      h("section", { class: "panel" }, h("h2", {}, "Manual"), h("ol", { class: "manual-steps" }, ...t.manual.steps.map((s, i) => h("li", { class: i === t.manual.step ? "current" : "muted" }, s.instruction)))),
    );
  };

  const mount = async (t: ExpertTask): Promise<void> => {
    const ply = await api.scenePly(t.scene_id, chooseLod(t.scene));
    if (disposed) return;
    editor?.dispose();
    model = new EditBarModel(t.seed.waypoints as Waypoint[], limitsFromPayload(t.limits));
    editor = new Editor({
      viewer,
      payload: t,
      ply,
      model,
      readOnly: false,
      tutorial: null,
      toast: ctx.toast,
      pointSizeMm: DEFAULT_POINT_SIZE_MM,
      submitState,
      onSubmit: () => void submit(),
      onHelp: () => false,
      onEscape: () => false,
    });
    barSlot.replaceChildren(editor.bar.el);
    loading.hidden = true;
    await nextFrame(viewer);
    view.shown();
  };

  const reload = async (from: ExpertStart): Promise<void> => {
    try {
      task = await api.expertTask(stepId, from);
      renderSide(task);
      await mount(task);
    } catch (error) {
      ctx.fail(error, () => void reload(from));
    }
  };

  const ready = (async () => {
    task = await api.expertTask(stepId, start);
    renderSide(task);
    await mount(task);
  })();

  adminHooks.model = () => model;
  adminHooks.screenOf = (kind, i) => editor?.screenOf(kind, i) ?? null;

  return {
    el,
    ready,
    dispose: () => {
      disposed = true;
      editor?.dispose();
      editor = null;
      viewer.dispose();
    },
  };
}
