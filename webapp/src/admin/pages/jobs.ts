/**
 * Background jobs (``#/jobs``) and one job (``#/jobs/N``): kind, state, progress (bar,
 * phase, message), the worker that holds it and its lease, attempts, the error, and for
 * retrains the demonstrations skipped with why (each linked to its task's review). Both
 * pages ask again every few seconds while a job is queued or running, and stop when
 * left. Owners retrain now, cancel and retry (a retry is a new job); labellers read.
 */
import type { JobPublic, JobStatus, SkippedRow } from "../../api/admin";
import { canReview } from "../../model/roles";
import { POLL_MS, holderOf, isActive, mayCancel, mayRetry, progressOf, statusKind } from "../../model/learning";
import { append, h } from "../../ui/dom";
import { describe, type Page, type PageContext } from "../page";
import { Poller, ProgressBar, SortableTable, badge, confirmButton, panel, when } from "../widgets";

const STATUSES: readonly JobStatus[] = ["queued", "running", "succeeded", "failed", "cancelled"];
const OWNERS_ONLY = "Owners only";

function stateBadge(job: JobPublic): HTMLElement {
  return h("span", {}, badge(job.status, statusKind(job.status), `job-status-${job.id}`), job.cancel_requested && isActive(job.status) ? badge("stop asked", "warn") : null);
}

function progressCell(job: JobPublic, testId: string): HTMLElement {
  const { fraction, label } = progressOf(job);
  const bar = new ProgressBar(testId);
  bar.set(fraction ?? 0);
  return h("div", { class: "job-progress" }, bar.el, h("span", { class: "muted small", "data-testid": `${testId}-label` }, label));
}

/** Cancel and retry, for owners (labellers see them disabled); ``done`` gets the job the
 * server answered (a retry's is the new one). */
function jobActions(ctx: PageContext, job: JobPublic, done: (job: JobPublic) => void): HTMLElement {
  const owner = canReview(ctx.me.role);
  const run = (what: () => Promise<JobPublic>, message: (j: JobPublic) => string): void => {
    what().then(
      (j) => {
        ctx.toast.show(message(j), 5000);
        done(j);
      },
      (error: unknown) => ctx.toast.show(describe(error), 6000),
    );
  };
  const cancel = confirmButton("Cancel", "Really cancel?", () => run(() => ctx.api.cancelJob(job.id), (j) => (j.status === "cancelled" ? `Job ${j.id} cancelled.` : `Job ${j.id} stops at its worker's next heartbeat.`)), {
    "data-testid": `job-cancel-${job.id}`,
    class: "secondary danger small-button",
  });
  const retry = h("button", { type: "button", class: "secondary small-button", "data-testid": `job-retry-${job.id}` }, "Retry");
  retry.addEventListener("click", () => run(() => ctx.api.retryJob(job.id), (j) => `Job ${j.id} queued (a retry of job ${job.id}).`));
  for (const b of [cancel, retry]) {
    b.disabled = !owner;
    if (!owner) b.title = OWNERS_ONLY;
  }
  return h("span", { class: "review-cell" }, mayCancel(job) ? cancel : null, mayRetry(job.status) ? retry : null);
}

export function jobsPage(ctx: PageContext): Page {
  const owner = canReview(ctx.me.role);
  let rows: JobPublic[] = [];
  const filter = h("select", { "data-testid": "jobs-status", "aria-label": "State" }, h("option", { value: "" }, "every state"), ...STATUSES.map((s) => h("option", { value: s }, s)));
  const count = h("span", { class: "muted small", "data-testid": "jobs-count" });
  const retrain = h("button", { type: "button", class: "primary", "data-testid": "retrain-now", disabled: !owner, title: owner ? "Train a new model version now with the settings' recipe" : OWNERS_ONLY }, "Retrain now");
  const table = new SortableTable<JobPublic>(
    [
      { key: "id", label: "Job", value: (j) => j.id, numeric: true, render: (j) => h("a", { href: `#/jobs/${j.id}` }, `#${j.id}`) },
      { key: "kind", label: "Kind", value: (j) => j.kind, render: (j) => h("code", {}, j.kind) },
      { key: "status", label: "State", value: (j) => j.status, render: stateBadge },
      { key: "progress", label: "Progress", value: (j) => j.progress.percent, render: (j) => progressCell(j, `job-progress-${j.id}`) },
      { key: "worker", label: "Held by", value: (j) => j.claimed_by, render: (j) => h("span", { class: "small" }, holderOf(j) || "—") },
      { key: "attempts", label: "Attempts", value: (j) => j.attempts, numeric: true, render: (j) => `${j.attempts}/${j.max_attempts}` },
      { key: "created", label: "Created", value: (j) => j.created_at, render: (j) => h("span", { class: "small" }, when(j.created_at)) },
      {
        key: "error",
        label: "Error / skipped",
        value: (j) => j.error ?? (j.skipped.length ? `${j.skipped.length} skipped` : null),
        render: (j) =>
          h("span", { class: "error-cell", title: j.error ?? "" }, j.error ?? "", j.skipped.length ? badge(`${j.skipped.length} skipped`, "warn", `job-skipped-count-${j.id}`) : null),
      },
      { key: "actions", label: "", value: () => null, render: (j) => jobActions(ctx, j, () => void load()) },
    ],
    { testId: "jobs", rowId: (j) => j.id, onRow: (j) => ctx.navigate({ page: "job", id: j.id }), sort: ["id", "desc"] },
  );
  const load = async (): Promise<void> => {
    const status = filter.value ? (filter.value as JobStatus) : undefined;
    const page = await ctx.api.jobs({ status });
    rows = page.data;
    table.setRows(rows);
    const active = rows.filter((j) => isActive(j.status)).length;
    count.textContent = `${page.count} job(s)${page.count > rows.length ? `, the newest ${rows.length} shown` : ""}; ${active} queued or running${active ? " (refreshed every few seconds)" : ""}.`;
    poller.poke();
  };
  const poller = new Poller(load, () => rows.some((j) => isActive(j.status)), POLL_MS);
  filter.addEventListener("change", () => void load().catch((error: unknown) => ctx.fail(error)));
  retrain.addEventListener("click", () => {
    retrain.disabled = true;
    ctx.api.retrainNow().then(
      async (job) => {
        ctx.toast.show(`Retrain job ${job.id} queued.`, 5000);
        retrain.disabled = false;
        await load();
      },
      (error: unknown) => {
        ctx.toast.show(describe(error), 6000);
        retrain.disabled = false;
      },
    );
  });
  const el = h(
    "div",
    { class: "admin-page", "data-testid": "page-jobs" },
    h("div", { class: "page-head" }, h("h1", {}, "Jobs"), h("span", { class: "spacer" }), retrain),
    h(
      "section",
      { class: "panel" },
      h("p", { class: "muted small" }, "Segmentations, retrains and evaluations that the workers run. A retrain also starts by itself when enough new demonstrations are accepted."),
      h("div", { class: "button-row" }, h("label", { class: "field inline" }, h("span", { class: "field-label" }, "State"), filter), count),
      table.el,
    ),
  );
  return { el, ready: load(), dispose: () => poller.stop() };
}

function skippedTable(rows: readonly SkippedRow[]): HTMLElement {
  const table = new SortableTable<SkippedRow>(
    [
      {
        key: "demonstration",
        label: "Demonstration",
        value: (r) => r.demonstration,
        numeric: true,
        render: (r) => (r.step_id === null ? h("span", { title: "no longer stored" }, `#${r.demonstration}`) : h("a", { href: `#/quality/tasks/${r.step_id}`, "data-testid": `skipped-link-${r.demonstration}`, title: "Its task's review" }, `#${r.demonstration}`)),
      },
      { key: "reason", label: "Why it was skipped", value: (r) => r.reason, render: (r) => h("span", { class: "skip-reason" }, r.reason || "—") },
    ],
    { testId: "skipped", rowId: (r) => r.demonstration, sort: ["demonstration", "asc"] },
  );
  table.setRows(rows);
  return table.el;
}

function json(value: unknown): HTMLElement {
  return h("pre", { class: "code json-block" }, JSON.stringify(value, null, 2));
}

export function jobPage(ctx: PageContext, id: number): Page {
  let job: JobPublic | null = null;
  const body = h("div", { class: "job-detail" });
  const title = h("h1", {}, `Job ${id}`);
  const render = (j: JobPublic): void => {
    title.textContent = `Job ${j.id} · ${j.kind}`;
    const retryOf = typeof j.payload["retry_of"] === "number" ? (j.payload["retry_of"] as number) : null;
    const facts: [string, Node | string][] = [
      ["State", stateBadge(j)],
      ["Held by", holderOf(j) || "—"],
      ["Attempts", `${j.attempts} of at most ${j.max_attempts}`],
      ["Created", when(j.created_at)],
      ["Claimed", j.claimed_at ? when(j.claimed_at) : "—"],
      ["Finished", j.finished_at ? when(j.finished_at) : "—"],
    ];
    if (retryOf !== null) facts.push(["A retry of", h("a", { href: `#/jobs/${retryOf}` }, `job ${retryOf}`)]);
    body.replaceChildren();
    append(
      body,
      panel(
        "Progress",
        progressCell(j, "job-progress"),
        h("dl", { class: "facts", "data-testid": "job-facts" }, ...facts.flatMap(([k, v]) => [h("dt", {}, k), h("dd", {}, v)])),
        h("div", { class: "button-row" }, jobActions(ctx, j, (answer) => (answer.id === j.id ? void load() : ctx.navigate({ page: "job", id: answer.id })))),
      ),
      j.error ? panel("Error", h("pre", { class: "code error-block", "data-testid": "job-error" }, j.error)) : null,
      j.skipped.length || j.kind === "retrain"
        ? panel(
            `Skipped demonstrations (${j.skipped.length})`,
            h("p", { class: "muted small" }, j.skipped.length ? "Demonstrations this job could not use; the rest trained. Open one's task to review it." : "None: every accepted demonstration could be used."),
            j.skipped.length ? skippedTable(j.skipped) : null,
          )
        : null,
      h("div", { class: "two-columns" }, panel("Payload", json(j.payload)), panel("Result", j.result ? json(j.result) : h("p", { class: "muted small" }, "None yet."))),
    );
  };
  const load = async (): Promise<void> => {
    job = await ctx.api.job(id);
    render(job);
    poller.poke();
  };
  const poller = new Poller(load, () => job !== null && isActive(job.status), POLL_MS);
  const el = h("div", { class: "admin-page", "data-testid": "page-job" }, h("a", { href: "#/jobs", class: "back-link" }, "← All jobs"), title, body);
  return { el, ready: load(), dispose: () => poller.stop() };
}
