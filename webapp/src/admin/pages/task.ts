/**
 * One task's demonstrations over its part, in 3D: the consensus τ* bold, every other one
 * coloured by its DTW-MT to it (green near, red far), the selected one drawn with its
 * waypoints and played by the gripper (the worker's task scene: the same cloud, part
 * proxy, gripper and trail). Owners accept or reject each demonstration (with a reason).
 */
import type { DemonstrationQuality, TaskQualityDetail } from "../../api/admin";
import { canReview } from "../../model/roles";
import { poseAt, smooth } from "../../model/interpolation";
import type { Waypoint } from "../../model/trajectory";
import { h } from "../../ui/dom";
import { parseJoint } from "../../view/jointDrive";
import { distanceColour } from "../../view/palette";
import { TaskScene } from "../../view/taskScene";
import { TrajectoryOverlay } from "../../view/trajectoryOverlay";
import { adminHooks } from "../hooks";
import { describe, nextFrame, type Page, type PageContext } from "../page";
import { SortableTable, badge, formatNumber } from "../widgets";

const PLAY_MS = 4000;
const NO_GIZMO = { begin: () => undefined, change: () => undefined, end: () => undefined };

function waypointsOf(d: { waypoints: TaskQualityDetail["demonstrations"][number]["waypoints"] }): Waypoint[] {
  return d.waypoints.map((w) => ({ gripper: w.gripper, translation: [w.translation[0]!, w.translation[1]!, w.translation[2]!], rotation: [w.rotation[0]!, w.rotation[1]!, w.rotation[2]!, w.rotation[3]!] }));
}

export function taskPage(ctx: PageContext, stepId: number): Page {
  const { api } = ctx;
  const reviewer = canReview(ctx.me.role);
  let detail: TaskQualityDetail;
  let scene: TaskScene | null = null;
  const overlay = new TrajectoryOverlay();
  let selected: number | null = null;
  let playing = false;
  let started = 0;
  let disposed = false;

  const side = h("aside", { class: "side wide wider", "aria-label": "Demonstrations" });
  const viewerBox = h("div", { class: "viewer", "data-testid": "viewer" });
  const play = h("button", { type: "button", class: "tool tool-text", "data-testid": "play", "aria-pressed": "false" }, "▶ Play");
  const legend = h(
    "div",
    { class: "overlay-legend" },
    h("span", { class: "legend-item" }, h("i", { class: "legend-consensus" }), "consensus τ*"),
    h("span", { class: "legend-item" }, h("i", { class: "legend-near" }), "DTW-MT 0"),
    h("span", { class: "legend-item" }, h("i", { class: "legend-mid" }), "10"),
    h("span", { class: "legend-item" }, h("i", { class: "legend-far" }), "20+"),
  );
  const loading = h("div", { class: "loading", role: "status" }, h("div", { class: "spinner", "aria-hidden": "true" }), h("span", {}, "Loading the demonstrations…"));
  const el = h("div", { class: "page-3d", "data-testid": "page-task" }, side, h("div", { class: "stage" }, viewerBox, h("div", { class: "view-tools" }, play), legend, loading));
  const view = ctx.viewer(viewerBox);
  const viewer = view.viewer;
  adminHooks.framesRendered = () => viewer.framesRendered;

  const table = new SortableTable<DemonstrationQuality>(
    [
      { key: "worker", label: "Worker", value: (d) => d.worker ?? "—" },
      { key: "dtw", label: "DTW-MT to τ*", value: (d) => d.dtw_mt_to_consensus, numeric: true, render: (d) => (d.consensus ? badge("τ*", "info") : h("span", { class: "dtw", "data-dtw": formatNumber(d.dtw_mt_to_consensus) }, formatNumber(d.dtw_mt_to_consensus))) },
      { key: "expert", label: "To expert", value: (d) => d.dtw_mt_to_expert, numeric: true },
      { key: "seed", label: "Seed as is", value: (d) => d.unchanged_seed, render: (d) => (d.unchanged_seed === null ? "—" : d.unchanged_seed ? badge("unchanged", "warn") : "edited") },
      { key: "time", label: "Time (s)", value: (d) => d.duration_s, numeric: true },
      {
        key: "training",
        label: "Training",
        value: (d) => d.training_problem ?? "",
        render: (d) => (d.training_problem ? h("span", { title: d.training_problem, "data-testid": `left-out-${d.id}` }, badge("left out", "bad")) : "learnt from"),
      },
      { key: "review", label: "Review", value: (d) => d.review, render: (d) => reviewCell(d) },
    ],
    { testId: "demonstrations", rowId: (d) => d.id, onRow: (d) => select(d.id), sort: ["dtw", "asc"], selected: () => selected },
  );

  const reviewCell = (d: DemonstrationQuality): HTMLElement => {
    const state = d.review === "rejected" ? badge("rejected", "bad") : badge("accepted", "ok");
    if (!reviewer) return h("span", { title: d.review_reason ?? "" }, state);
    const reason = h("input", { type: "text", placeholder: "reason", class: "reason", "data-testid": `reason-${d.id}`, value: d.review_reason ?? "", "aria-label": "Why it is rejected" });
    const button =
      d.review === "rejected"
        ? h("button", { type: "button", class: "secondary small-button", "data-testid": `accept-${d.id}`, onclick: () => void review(d, "accepted", null) }, "Accept")
        : h("button", { type: "button", class: "secondary danger small-button", "data-testid": `reject-${d.id}`, onclick: () => void review(d, "rejected", reason.value) }, "Reject");
    return h("span", { class: "review-cell", title: d.review_reason ?? "" }, d.review === "accepted" ? reason : state, button);
  };

  const review = async (d: DemonstrationQuality, verdict: "accepted" | "rejected", reason: string | null): Promise<void> => {
    try {
      await api.reviewDemonstration(d.id, { review: verdict, reason: reason?.trim() || null });
      ctx.toast.show(verdict === "rejected" ? "Rejected: left out of training, consensus and export." : "Accepted again.");
      await load();
    } catch (error) {
      ctx.toast.show(describe(error), 6000);
    }
  };

  const select = (id: number | null): void => {
    selected = id;
    draw();
    table.refresh();
  };

  const draw = (): void => {
    if (!scene) return;
    const consensus = detail.task.consensus_id;
    overlay.set(
      detail.demonstrations.map((d) => ({
        id: d.id,
        poses: smooth(waypointsOf(d)),
        colour: d.consensus ? 0xffffff : distanceColour(d.dtw_mt_to_consensus ?? 30),
        bold: d.consensus,
        faint: d.review === "rejected",
      })),
      selected,
    );
    const shown = detail.demonstrations.find((d) => d.id === (selected ?? consensus)) ?? detail.demonstrations[0];
    if (shown) {
      const keys = waypointsOf(shown);
      scene.setTrajectory(smooth(keys), keys, null);
      scene.showAt(poseAt(keys, 0), 0, false);
    }
    viewer.requestRender();
  };

  const step = (now: number): boolean => {
    if (!playing || !scene) return false;
    const shown = detail.demonstrations.find((d) => d.id === (selected ?? detail.task.consensus_id));
    if (!shown) return false;
    const t = Math.min(1, (now - started) / PLAY_MS);
    scene.showAt(poseAt(waypointsOf(shown), t), t);
    if (t >= 1) {
      playing = false;
      viewer.playing = false;
      play.setAttribute("aria-pressed", "false");
      play.textContent = "▶ Play";
      return false;
    }
    return true;
  };
  play.addEventListener("click", () => {
    playing = !playing;
    viewer.playing = playing;
    play.setAttribute("aria-pressed", String(playing));
    play.textContent = playing ? "❚❚ Pause" : "▶ Play";
    if (playing) {
      started = performance.now();
      viewer.animate(step);
    }
  });

  const renderSide = (): void => {
    const t = detail.task;
    side.replaceChildren(
      h(
        "section",
        { class: "panel" },
        h("p", { class: "small" }, h("a", { href: "#/quality" }, "← all tasks")),
        h("h1", { class: "task-title" }, t.instruction),
        h("p", { class: "muted small" }, `${t.object} · ${t.manual} step ${t.step + 1} · ${t.part}${detail.part.label ? ` (${detail.part.label})` : ""} · fold ${t.fold ?? "none"}`),
        h(
          "p",
          { class: "small", "data-testid": "task-summary" },
          `${t.demonstrations} accepted, ${t.rejected} rejected; median DTW-MT to τ* ${formatNumber(t.median_dtw_mt)}`,
          t.gold ? `; gold task: median DTW-MT to the expert ${formatNumber(t.median_dtw_mt_to_expert)}` : "",
          ".",
        ),
      ),
      h(
        "section",
        { class: "panel" },
        h("h2", {}, "Expert demonstrations"),
        h("p", { class: "small", "data-testid": "task-experts" }, detail.experts.length ? detail.experts.map((e) => `${e.expert ?? "expert"} (${e.uuid.slice(0, 8)})`).join(", ") : "None yet."),
        h("div", { class: "button-row" }, h("a", { class: "button secondary", href: `#/expert/${stepId}`, "data-testid": "record-expert" }, "Record an expert demonstration")),
      ),
      h("section", { class: "panel" }, h("h2", {}, "Demonstrations ", h("span", { class: "muted" }, "— click one to draw and play it")), table.el),
    );
  };

  const load = async (): Promise<void> => {
    detail = await api.task(stepId);
    table.setRows(detail.demonstrations);
    renderSide();
    draw();
  };

  const ready = (async () => {
    detail = await api.task(stepId);
    const scenes = await api.scene(detail.scene_id);
    const ply = await api.scenePly(detail.scene_id, Math.max(0, scenes.levels_of_detail.length - 2));
    if (disposed) return;
    scene = new TaskScene(viewer, ply, detail.part.frame, detail.part.points, parseJoint(detail.part.joint), NO_GIZMO);
    scene.gizmo.setEnabled(false);
    scene.gizmo.show(null);
    scene.partGroup.add(overlay.object);
    table.setRows(detail.demonstrations);
    renderSide();
    draw();
    loading.hidden = true;
    await nextFrame(viewer);
    view.shown();
  })();

  return {
    el,
    ready,
    dispose: () => {
      disposed = true;
      playing = false;
      overlay.clear();
      scene?.dispose();
      viewer.dispose();
    },
  };
}
