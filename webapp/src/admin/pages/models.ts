/**
 * The model registry (``#/models``) and one version (``#/models/N``): status, model,
 * when created and promoted, its metrics with their spread over folds (mean ± std),
 * which one serves, the promotion guard's decision and why; a version's page adds both
 * models' figures, the evaluation's table and plots. Owners promote a version or roll
 * back the serving one, giving a reason (kept in the audit log); labellers read.
 */
import type { ModelVersion, ModelVersionDetail } from "../../api/admin";
import { REASON_MAX, foldsOf, reasonOf, spreadOf, spreadText } from "../../model/learning";
import { canReview } from "../../model/roles";
import { append, h } from "../../ui/dom";
import { describe, type Page, type PageContext } from "../page";
import { SortableTable, badge, panel, when } from "../widgets";

const OWNERS_ONLY = "Owners only";

function statusBadge(v: ModelVersion): HTMLElement {
  return badge(v.status, v.status === "serving" ? "ok" : v.status === "candidate" ? "info" : "muted", `model-status-${v.id}`);
}

function decisionBadge(v: ModelVersion): HTMLElement {
  return badge(`guard: ${v.decision}`, v.decision === "promoted" ? "ok" : v.decision === "refused" ? "bad" : "muted");
}

/** Accuracy (%) and per-instruction DTW-MT, mean ± std over folds. */
function metricCells(metrics: ModelVersion["metrics"]): { accuracy: string; dtw: string } {
  return { accuracy: spreadText(spreadOf(metrics, "accuracy"), 1, " %"), dtw: spreadText(spreadOf(metrics, "per_instruction_dtw"), 2) };
}

/** A reason box and the button that sends it: ``act(reason)`` promotes or rolls back. */
function withReason(ctx: PageContext, label: string, testId: string, act: (reason: string | null) => Promise<ModelVersion>, done: (v: ModelVersion) => void, enabled = true): HTMLElement {
  const owner = canReview(ctx.me.role);
  const reason = h("input", { type: "text", class: "reason-wide", maxlength: REASON_MAX, placeholder: "why (kept in the audit log)", "data-testid": `${testId}-reason`, "aria-label": `Reason to ${label.toLowerCase()}`, disabled: !owner || !enabled });
  const button = h("button", { type: "button", class: "secondary", "data-testid": testId, disabled: !owner || !enabled, title: owner ? "" : OWNERS_ONLY }, label);
  button.addEventListener("click", () => {
    const { reason: why, error } = reasonOf(reason.value);
    if (error) {
      ctx.toast.show(`The reason is too long: ${error}.`, 5000);
      return;
    }
    if (!why) {
      ctx.toast.show("Give a reason first: it goes into the audit log.", 5000);
      reason.focus();
      return;
    }
    button.disabled = true;
    act(why).then(
      (v) => {
        ctx.toast.show(`Version ${v.id} serves now.`, 5000);
        reason.value = "";
        button.disabled = false;
        done(v);
      },
      (error: unknown) => {
        ctx.toast.show(describe(error), 7000);
        button.disabled = false;
      },
    );
  });
  return h("div", { class: "reason-row" }, reason, button);
}

export function modelsPage(ctx: PageContext): Page {
  let rows: ModelVersion[] = [];
  const serving = h("div", { class: "serving", "data-testid": "serving" });
  const table = new SortableTable<ModelVersion>(
    [
      { key: "id", label: "Version", value: (v) => v.id, numeric: true, render: (v) => h("a", { href: `#/models/${v.id}` }, `v${v.id}`) },
      { key: "model", label: "Model", value: (v) => v.model_name, render: (v) => h("code", {}, v.model_name) },
      { key: "status", label: "Status", value: (v) => v.status, render: statusBadge },
      { key: "accuracy", label: "Accuracy", value: (v) => spreadOf(v.metrics, "accuracy")?.mean, numeric: true, render: (v) => metricCells(v.metrics).accuracy, title: "Mean ± standard deviation over the guard's folds" },
      { key: "dtw", label: "DTW-MT / instr.", value: (v) => spreadOf(v.metrics, "per_instruction_dtw")?.mean, numeric: true, render: (v) => metricCells(v.metrics).dtw, title: "Per-instruction DTW-MT, mean ± standard deviation over folds (lower is better)" },
      {
        key: "decision",
        label: "The guard's decision",
        value: (v) => v.decision,
        render: (v) => h("span", { class: "decision-cell" }, decisionBadge(v), h("span", { class: "decision-reason", title: v.decision_reason ?? "", "data-testid": `model-reason-${v.id}` }, v.decision_reason ?? "")),
      },
      { key: "created", label: "Created", value: (v) => v.created_at, render: (v) => h("span", { class: "small" }, when(v.created_at)) },
      { key: "promoted", label: "Promoted", value: (v) => v.promoted_at, render: (v) => h("span", { class: "small" }, v.promoted_at ? when(v.promoted_at) : "—") },
    ],
    { testId: "models", rowId: (v) => v.id, onRow: (v) => ctx.navigate({ page: "model", id: v.id }), sort: ["id", "desc"] },
  );
  const load = async (): Promise<void> => {
    rows = (await ctx.api.models()).data;
    table.setRows(rows);
    const now = rows.find((v) => v.status === "serving");
    serving.replaceChildren();
    append(
      serving,
      now
        ? h("p", {}, "Serving: ", h("a", { href: `#/models/${now.id}`, "data-testid": "serving-version" }, `v${now.id}`), ` (${now.model_name}), since ${now.promoted_at ? when(now.promoted_at) : "?"}; accuracy ${metricCells(now.metrics).accuracy}.`)
        : h("p", { class: "muted" }, "No model serves yet: robots' predictions answer 503 until a retrain's candidate passes the guard."),
      now ? withReason(ctx, "Roll back", "rollback", (reason) => ctx.api.rollback(reason), () => void load(), now.previous_id !== null) : null,
      now && now.previous_id === null ? h("p", { class: "muted small" }, "No earlier serving version to roll back to.") : null,
    );
  };
  const el = h(
    "div",
    { class: "admin-page", "data-testid": "page-models" },
    h("h1", {}, "Models"),
    panel("What serves", serving),
    h("section", { class: "panel" }, h("h2", {}, "Versions ", h("span", { class: "muted" }, "— newest first; open one for its evaluation")), table.el),
  );
  return { el, ready: load(), dispose: () => undefined };
}

function figuresRow(label: string, figures: unknown): HTMLElement | null {
  if (typeof figures !== "object" || figures === null) return null;
  const metrics = figures as ModelVersion["metrics"];
  const folds = foldsOf(metrics);
  return h(
    "tr",
    {},
    h("td", {}, label),
    h("td", { class: "num" }, spreadText(spreadOf(metrics, "accuracy"), 1, " %")),
    h("td", { class: "num" }, spreadText(spreadOf(metrics, "per_instruction_dtw"), 2)),
    h("td", { class: "num" }, spreadText(spreadOf(metrics, "per_manual_dtw"), 2)),
    h("td", { class: "num" }, folds === null ? "—" : String(folds)),
  );
}

function training(record: Record<string, unknown>): HTMLElement {
  const shown = Object.entries(record).filter(([k, v]) => !k.endsWith("_ids") && (typeof v !== "object" || v === null));
  return h("dl", { class: "facts" }, ...shown.flatMap(([k, v]) => [h("dt", {}, k.replaceAll("_", " ")), h("dd", {}, String(v))]));
}

export function modelPage(ctx: PageContext, id: number): Page {
  const urls: string[] = [];
  const body = h("div", { class: "model-detail" });
  const title = h("h1", {}, `Model version ${id}`);
  const render = (v: ModelVersionDetail): Promise<void> => {
    title.replaceChildren(`Model version ${v.id} · `, h("code", {}, v.model_name), " ", statusBadge(v));
    const evaluation = v.evaluation ?? {};
    const facts: [string, Node | string][] = [
      ["Created", when(v.created_at)],
      ["Promoted", v.promoted_at ? when(v.promoted_at) : "—"],
      ["Retired", v.retired_at ? when(v.retired_at) : "—"],
      ["Trained while serving", v.parent_id === null ? "none" : h("a", { href: `#/models/${v.parent_id}` }, `v${v.parent_id}`)],
      ["Served after", v.previous_id === null ? "—" : h("a", { href: `#/models/${v.previous_id}` }, `v${v.previous_id}`)],
      ["Trained by", v.job_id === null ? "—" : h("a", { href: `#/jobs/${v.job_id}` }, `job ${v.job_id}`)],
    ];
    const change =
      v.status === "serving"
        ? withReason(ctx, "Roll back", "rollback", (reason) => ctx.api.rollback(reason), (after) => ctx.navigate({ page: "model", id: after.id }), v.previous_id !== null)
        : withReason(ctx, `Promote v${v.id}`, "promote", (reason) => ctx.api.promote(v.id, reason), () => void load());
    const plots = h("div", { class: "plots" });
    body.replaceChildren();
    append(
      body,
      panel(
        "The guard's decision",
        h("p", {}, decisionBadge(v), h("span", { "data-testid": "model-decision-reason" }, v.decision_reason ?? "Not decided (promoted by hand, or not evaluated yet).")),
        h(
          "table",
          { class: "table compact", "data-testid": "model-figures" },
          h("thead", {}, h("tr", {}, ...["", "Accuracy", "DTW-MT / instruction", "DTW-MT / manual", "Folds"].map((c, i) => h("th", { class: i ? "num" : "" }, h("span", { class: "th-plain" }, c))))),
          h("tbody", {}, figuresRow("This version", evaluation["candidate"] ?? v.metrics), figuresRow("Serving model, same folds", evaluation["serving"])),
        ),
        h("p", { class: "muted small" }, "Mean ± standard deviation over the folds of the cross-validation by object: a difference smaller than the spread is noise."),
        h("div", { class: "button-row" }, change),
      ),
      h("div", { class: "two-columns" }, panel("Version", h("dl", { class: "facts", "data-testid": "model-facts" }, ...facts.flatMap(([k, x]) => [h("dt", {}, k), h("dd", {}, x)]))), panel("Trained on", training(v.training))),
      Object.keys(v.plots).length ? h("section", { class: "panel" }, h("h2", {}, "Evaluation plots"), plots) : null,
      v.report_markdown ? panel("Evaluation table", h("pre", { class: "code json-block", "data-testid": "model-report" }, v.report_markdown)) : null,
    );
    return Promise.all(
      Object.entries(v.plots).map(async ([name, url]) => {
        const blob = await ctx.api.plot(url);
        const src = URL.createObjectURL(blob);
        urls.push(src);
        plots.append(h("figure", { class: "plot-figure" }, h("img", { src, alt: name, "data-testid": `model-plot-${name}` }), h("figcaption", { class: "muted small" }, name)));
      }),
    ).then(() => undefined);
  };
  const load = async (): Promise<void> => render(await ctx.api.model(id));
  const el = h("div", { class: "admin-page", "data-testid": "page-model" }, h("a", { href: "#/models", class: "back-link" }, "← All versions"), title, body);
  return {
    el,
    ready: load(),
    dispose: () => {
      for (const url of urls) URL.revokeObjectURL(url);
    },
  };
}
