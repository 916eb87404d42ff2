/**
 * Studies (owners): every study with its status, demonstrations against target and
 * sessions; a form for a new one — its name, the tasks it collects (picked from every
 * served (part, instruction), filtered by object, part or words), the target per task,
 * the session size, the tutorial task and the share of a session's tasks that need a
 * demonstration before it completes.
 */
import type { StudyPublic, TaskQuality } from "../../api/admin";
import { h } from "../../ui/dom";
import { describe, type Page, type PageContext } from "../page";
import { SortableTable, badge, field, when } from "../widgets";

const NAME = /^[A-Za-z0-9_.:-]{1,100}$/;

export function studiesPage(ctx: PageContext): Page {
  const { api } = ctx;
  const table = new SortableTable<StudyPublic>(
    [
      { key: "name", label: "Study", value: (s) => s.name, render: (s) => h("a", { href: `#/studies/${s.id}` }, s.title ? `${s.title} (${s.name})` : s.name) },
      { key: "status", label: "Status", value: (s) => s.status, render: (s) => badge(s.status, s.status === "active" ? "ok" : "warn", `study-status-${s.id}`) },
      { key: "tasks", label: "Tasks", value: (s) => (s.every_task ? null : s.tasks), numeric: true, render: (s) => (s.every_task ? "every task" : String(s.tasks)) },
      { key: "demonstrations", label: "Demonstrations", value: (s) => s.demonstrations, numeric: true, render: (s) => (s.every_task ? String(s.demonstrations) : `${s.demonstrations} / ${s.target}`) },
      { key: "needs", label: "Completes with", value: (s) => s.min_demonstrated_share, numeric: true, render: (s) => h("span", { "data-testid": `study-needs-${s.id}` }, `${s.min_demonstrations} of ${s.session_size} tasks`) },
      { key: "sessions", label: "Sessions (completed)", value: (s) => s.sessions_started, numeric: true, render: (s) => `${s.sessions_started} (${s.sessions_completed})` },
      { key: "created", label: "Created", value: (s) => s.created_at, render: (s) => when(s.created_at) },
    ],
    { testId: "studies", rowId: (s) => s.id, onRow: (s) => ctx.navigate({ page: "study", id: s.id }), sort: ["created", "desc"] },
  );

  // -- the new study's form ------------------------------------------------------------------
  let tasks: TaskQuality[] = [];
  const chosen = new Set<number>();
  const name = h("input", { type: "text", "data-testid": "study-name", placeholder: "pilot-2026-01", maxlength: 100 });
  const title = h("input", { type: "text", "data-testid": "study-title", placeholder: "Espresso machines, first wave", maxlength: 200 });
  const target = h("input", { type: "number", "data-testid": "study-target", min: 1, max: 100000, value: 5 });
  const size = h("input", { type: "number", "data-testid": "study-session-size", min: 1, max: 100, value: 10 });
  const share = h("input", { type: "number", "data-testid": "study-share", min: 0, max: 100, step: 5, placeholder: "80", "aria-label": "Tasks that need a demonstration (%)" });
  const tutorial = h("select", { "data-testid": "study-tutorial", "aria-label": "Tutorial task" }, h("option", { value: "" }, "the platform's tutorial"));
  const filter = h("input", { type: "search", "data-testid": "study-task-filter", placeholder: "Filter: object, part, words…", "aria-label": "Filter the tasks" });
  const list = h("div", { class: "task-picker", "data-testid": "study-task-list" });
  const count = h("span", { class: "muted small", "data-testid": "study-task-count" });
  const error = h("p", { class: "form-error", role: "alert", "data-testid": "study-error" });
  const create = h("button", { type: "button", class: "primary", "data-testid": "study-create" }, "Create study");

  const describeTask = (t: TaskQuality): string => `${t.object} · ${t.part} — ${t.instruction}`;
  const shown = (): TaskQuality[] => {
    const words = filter.value.trim().toLowerCase().split(/\s+/).filter(Boolean);
    return tasks.filter((t) => words.every((w) => describeTask(t).toLowerCase().includes(w)));
  };
  const renderList = (): void => {
    const rows = shown().slice(0, 400);
    list.replaceChildren(
      ...rows.map((t) => {
        const box = h("input", { type: "checkbox", "data-testid": `study-task-${t.step_id}`, checked: chosen.has(t.step_id) });
        box.addEventListener("change", () => {
          if (box.checked) chosen.add(t.step_id);
          else chosen.delete(t.step_id);
          renderCount();
        });
        return h("label", { class: "check-inline task-choice" }, box, h("span", {}, describeTask(t), h("span", { class: "muted" }, ` · fold ${t.fold ?? "none"} · ${t.demonstrations} demos`)));
      }),
    );
    if (rows.length === 0) list.append(h("p", { class: "muted small" }, "No task matches."));
  };
  const renderCount = (): void => {
    count.textContent = `${chosen.size} task(s) chosen`;
  };
  filter.addEventListener("input", renderList);
  const all = h("button", { type: "button", class: "secondary small-button", "data-testid": "study-choose-shown" }, "Choose all shown");
  all.addEventListener("click", () => {
    for (const t of shown()) chosen.add(t.step_id);
    renderList();
    renderCount();
  });
  const none = h("button", { type: "button", class: "secondary small-button" }, "Clear");
  none.addEventListener("click", () => {
    chosen.clear();
    renderList();
    renderCount();
  });

  create.addEventListener("click", async () => {
    error.textContent = "";
    const problems: string[] = [];
    if (!NAME.test(name.value.trim())) problems.push("the name is 1–100 letters, digits, '_', '.', ':' or '-'");
    if (chosen.size === 0) problems.push("choose at least one task");
    const tutorialId = tutorial.value ? Number(tutorial.value) : null;
    if (tutorialId !== null && chosen.has(tutorialId)) problems.push("the tutorial is practice: it cannot also be one of the tasks");
    const percent = share.value === "" ? null : Number(share.value);
    if (percent !== null && !(percent >= 0 && percent <= 100)) problems.push("the share of tasks that need a demonstration is a percentage from 0 to 100");
    if (problems.length) {
      error.textContent = `Cannot create the study: ${problems.join("; ")}.`;
      return;
    }
    create.disabled = true;
    try {
      const order = tasks.filter((t) => chosen.has(t.step_id)).map((t) => ({ step_id: t.step_id }));
      const study = await api.createStudy({
        name: name.value.trim(),
        title: title.value.trim(),
        tasks: order,
        target_per_task: Number(target.value) || null,
        session_size: Number(size.value) || null,
        tutorial_step_id: tutorialId,
        min_demonstrated_share: percent === null ? null : percent / 100,
      });
      ctx.toast.show(`Study ${study.name} created: make its entry links next.`);
      ctx.navigate({ page: "study", id: study.id });
    } catch (e) {
      error.textContent = describe(e);
    } finally {
      create.disabled = false;
    }
  });

  const load = async (): Promise<void> => {
    const [studies, quality] = await Promise.all([api.studies(), api.tasks()]);
    table.setRows(studies.data);
    tasks = quality.data;
    tutorial.append(...tasks.map((t) => h("option", { value: t.step_id }, describeTask(t).slice(0, 90))));
    renderList();
    renderCount();
  };

  const el = h(
    "div",
    { class: "admin-page", "data-testid": "page-studies" },
    h("h1", {}, "Studies"),
    h("p", { class: "muted" }, "A study collects demonstrations of the tasks you choose, up to a target each, in sessions of a given size after a tutorial. Its entry links (plain invite, MTurk, Prolific) are made, copied and revoked on its page; pausing it stops new sessions."),
    h("section", { class: "panel" }, h("h2", {}, "Every study"), table.el),
    h(
      "section",
      { class: "panel study-form", "data-testid": "study-form" },
      h("h2", {}, "New study"),
      h("div", { class: "form-grid" }, field("Name (in links and exports)", name), field("Title", title), field("Target per task", target, "demonstrations wanted of each task"), field("Session size", size, "assignments after the tutorial"), field("Tutorial task", tutorial), field("Tasks that need a demonstration (%)", share, "before a session completes; the rest may be skipped (empty: the platform's default)")),
      h("div", { class: "picker-head" }, h("h3", {}, "Tasks"), filter, all, none, count),
      list,
      error,
      h("div", { class: "button-row" }, create),
    ),
  );
  return { el, ready: load(), dispose: () => undefined };
}
