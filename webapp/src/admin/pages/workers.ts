/**
 * Quality per worker: demonstrations, median DTW-MT to each task's consensus, the share of
 * seeds submitted unchanged, time per assignment, gold scores — a sortable table and a
 * histogram. Owners flag a worker, or accept/reject all of a worker's demonstrations.
 */
import type { WorkerQuality } from "../../api/admin";
import { canReview } from "../../model/roles";
import { h } from "../../ui/dom";
import { describe, type Page, type PageContext } from "../page";
import { SortableTable, badge, drawHistogram } from "../widgets";

export function workersPage(ctx: PageContext): Page {
  const { api } = ctx;
  const reviewer = canReview(ctx.me.role);
  let rows: WorkerQuality[] = [];

  const actions = (w: WorkerQuality): HTMLElement => {
    if (!reviewer) return h("span", { class: "muted" }, w.flagged ? `flagged: ${w.flag_reason ?? ""}` : "");
    const reason = h("input", { type: "text", class: "reason", placeholder: "reason", value: w.flag_reason ?? "", "data-testid": `worker-reason-${w.id}`, "aria-label": `Reason for ${w.name}` });
    const run = (what: () => Promise<{ message?: string; changed?: number }>, done: (r: { message?: string; changed?: number }) => string): void => {
      what().then(
        async (r) => {
          ctx.toast.show(done(r), 5000);
          await load();
        },
        (error: unknown) => ctx.toast.show(describe(error), 6000),
      );
    };
    return h(
      "span",
      { class: "review-cell" },
      reason,
      h("button", { type: "button", class: "secondary small-button", "data-testid": `flag-${w.id}`, onclick: () => run(() => api.flagWorker(w.id, !w.flagged, reason.value.trim() || null), (r) => r.message ?? "") }, w.flagged ? "Unflag" : "Flag"),
      h("button", { type: "button", class: "secondary danger small-button", "data-testid": `reject-worker-${w.id}`, onclick: () => run(() => api.reviewWorker(w.id, { review: "rejected", reason: reason.value.trim() || null }), (r) => `${r.changed} demonstration(s) rejected.`) }, "Reject all"),
      w.rejected ? h("button", { type: "button", class: "secondary small-button", "data-testid": `accept-worker-${w.id}`, onclick: () => run(() => api.reviewWorker(w.id, { review: "accepted", reason: null }), (r) => `${r.changed} demonstration(s) accepted again.`) }, "Accept all") : null,
    );
  };

  const table = new SortableTable<WorkerQuality>(
    [
      { key: "name", label: "Worker", value: (w) => w.name, render: (w) => h("span", {}, w.name, w.flagged ? badge("flagged", "warn") : "") },
      { key: "marketplace", label: "From", value: (w) => w.marketplace },
      { key: "demonstrations", label: "Demos", value: (w) => w.demonstrations, numeric: true },
      { key: "rejected", label: "Rejected", value: (w) => w.rejected, numeric: true },
      { key: "median", label: "Median DTW-MT", value: (w) => w.median_dtw_mt, numeric: true, title: "Median DTW-MT of the worker's demonstrations to each task's consensus" },
      { key: "unchanged", label: "Seeds as is", value: (w) => w.unchanged_seed_share, numeric: true, render: (w) => (w.unchanged_seed_share === null ? "—" : `${Math.round(w.unchanged_seed_share * 100)} %`) },
      { key: "time", label: "Time / task (s)", value: (w) => w.median_duration_s, numeric: true },
      { key: "gold", label: "Gold demos", value: (w) => w.gold_demonstrations, numeric: true },
      { key: "expert", label: "To expert", value: (w) => w.median_dtw_mt_to_expert, numeric: true },
      { key: "actions", label: reviewer ? "Flag / review" : "Flag", value: (w) => (w.flagged ? 1 : 0), render: actions },
    ],
    { testId: "workers", rowId: (w) => w.id, sort: ["median", "desc"] },
  );
  const canvas = h("canvas", { class: "histogram", "data-testid": "workers-histogram", "aria-label": "Histogram of the workers' median DTW-MT to the consensus" });
  const summary = h("p", { class: "muted small", "data-testid": "workers-summary" });
  const load = async (): Promise<void> => {
    rows = (await api.workers()).data;
    table.setRows(rows);
    const medians = rows.map((w) => w.median_dtw_mt).filter((v): v is number => v !== null);
    const far = medians.filter((m) => m >= 10).length;
    summary.textContent = `${rows.length} workers; ${far} with a median DTW-MT of 10 or more to the consensus (red), ${rows.filter((w) => w.flagged).length} flagged.`;
    requestAnimationFrame(() => drawHistogram(canvas, medians, 2, "median DTW-MT to the consensus, per worker", 10));
  };
  const el = h(
    "div",
    { class: "admin-page", "data-testid": "page-workers" },
    h("h1", {}, "Quality by worker"),
    h("section", { class: "panel" }, h("h2", {}, "How far from the consensus"), summary, canvas),
    h("section", { class: "panel" }, h("h2", {}, "Workers"), table.el),
  );
  return { el, ready: load(), dispose: () => undefined };
}
