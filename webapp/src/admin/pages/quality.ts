/** Quality per task: accepted demonstrations, consensus, median DTW-MT to it (and to the
 * expert on gold tasks); a row opens the task's overlay. */
import type { TaskQuality } from "../../api/admin";
import { h } from "../../ui/dom";
import type { Page, PageContext } from "../page";
import { SortableTable, badge, drawHistogram, formatNumber } from "../widgets";

export function qualityPage(ctx: PageContext): Page {
  const table = new SortableTable<TaskQuality>(
    [
      { key: "object", label: "Object", value: (t) => t.object },
      { key: "step", label: "Step", value: (t) => `${t.manual} #${t.step + 1}` },
      { key: "part", label: "Part", value: (t) => t.part },
      { key: "instruction", label: "Instruction", value: (t) => t.instruction, render: (t) => h("span", { class: "instruction-cell", title: t.instruction }, t.instruction) },
      { key: "fold", label: "Fold", value: (t) => t.fold, numeric: true },
      { key: "demonstrations", label: "Demos", value: (t) => t.demonstrations, numeric: true },
      { key: "rejected", label: "Rejected", value: (t) => t.rejected, numeric: true },
      { key: "median", label: "Median DTW-MT", value: (t) => t.median_dtw_mt, numeric: true, title: "Median DTW-MT of the accepted demonstrations to the consensus τ*" },
      { key: "gold", label: "Gold", value: (t) => t.gold, render: (t) => (t.gold ? badge("gold", "warn") : "") },
      { key: "expert", label: "To expert", value: (t) => t.median_dtw_mt_to_expert, numeric: true, title: "Median DTW-MT of the accepted demonstrations to the expert's" },
    ],
    { testId: "tasks", rowId: (t) => t.step_id, onRow: (t) => ctx.navigate({ page: "task", id: t.step_id }), sort: ["median", "desc"] },
  );
  const canvas = h("canvas", { class: "histogram", "data-testid": "tasks-histogram", "aria-label": "Histogram of the tasks' median DTW-MT to the consensus" });
  const summary = h("p", { class: "muted small", "data-testid": "tasks-summary" });
  const ready = ctx.api.tasks().then((tasks) => {
    table.setRows(tasks.data);
    const medians = tasks.data.map((t) => t.median_dtw_mt).filter((v): v is number => v !== null);
    const demos = tasks.data.reduce((n, t) => n + t.demonstrations, 0);
    summary.textContent = `${tasks.count} tasks, ${formatNumber(demos)} accepted demonstrations; ${medians.filter((m) => m < 10).length} tasks with a median under 10 (the "accurate" threshold).`;
    requestAnimationFrame(() => drawHistogram(canvas, medians, 2, "median DTW-MT to the consensus, per task", 10));
  });
  const el = h(
    "div",
    { class: "admin-page", "data-testid": "page-quality" },
    h("h1", {}, "Quality by task"),
    h("section", { class: "panel" }, h("h2", {}, "Agreement with the consensus"), summary, canvas),
    h("section", { class: "panel" }, h("h2", {}, "Tasks ", h("span", { class: "muted" }, "— click one to see its demonstrations")), table.el),
  );
  return { el, ready, dispose: () => undefined };
}
