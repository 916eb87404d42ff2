/**
 * One study (owners): pause and resume; its settings; its entry links — a plain invite
 * (ends with a completion code), an MTurk ExternalQuestion URL (MTurk appends its
 * parameters), a Prolific URL (with the completion code and redirect to set in Prolific)
 * — made, copied and revoked here; its progress as plots (per task against target, per
 * fold, per day) and a table; sessions started and completed, the median time per
 * assignment.
 */
import type { StudyDetail, StudyLink, StudyProgress, StudyTask } from "../../api/admin";
import { h } from "../../ui/dom";
import { describe, type Page, type PageContext } from "../page";
import { SortableTable, badge, confirmButton, drawBars, field, formatNumber, plotPanel, when } from "../widgets";

const KIND_LABEL: Record<StudyLink["kind"], string> = { invite: "Plain invite", mturk: "MTurk (ExternalQuestion)", prolific: "Prolific" };

/** The link as the marketplace or the participant is given it. */
export function absoluteUrl(link: Pick<StudyLink, "url">, origin: string): string {
  return `${origin}${link.url}`;
}

/** The ExternalQuestion XML of an MTurk HIT that opens ``url`` in its frame. */
export function externalQuestion(url: string, frameHeight = 800): string {
  const escaped = url.replaceAll("&", "&amp;").replaceAll("<", "&lt;");
  return [
    '<ExternalQuestion xmlns="http://mechanicalturk.amazonaws.com/AWSMechanicalTurkDataSchemas/2006-07-14/ExternalQuestion.xsd">',
    `  <ExternalURL>${escaped}</ExternalURL>`,
    `  <FrameHeight>${frameHeight}</FrameHeight>`,
    "</ExternalQuestion>",
  ].join("\n");
}

async function copy(text: string, ctx: PageContext, what: string): Promise<void> {
  try {
    await navigator.clipboard.writeText(text);
    ctx.toast.show(`${what} copied.`);
  } catch {
    ctx.toast.show(`Select the ${what.toLowerCase()} and copy it (the browser refused the clipboard).`, 5000);
  }
}

/** The completion rule of a study's sessions, as the owner and the workers read it. */
export function completionRule(s: Pick<StudyDetail, "min_demonstrations" | "session_size">): string {
  const skips = s.session_size - s.min_demonstrations;
  return (
    `A session completes (and gives its completion code) once at least ${s.min_demonstrations} of its ${s.session_size} tasks have a demonstration: ` +
    `a worker may skip ${skips === 0 ? "none" : `up to ${skips}`}. An open session keeps the rule it started with.`
  );
}

export function studyPage(ctx: PageContext, studyId: number): Page {
  const { api } = ctx;
  let study: StudyDetail;
  const head = h("div", { class: "study-head" });
  const settings = h("section", { class: "panel", "data-testid": "study-settings" });
  const links = h("div", { class: "study-links", "data-testid": "study-links" });
  const plots = h("div", { class: "plots", "data-testid": "study-plots" });
  const figures = h("p", { class: "small", "data-testid": "study-figures" });
  const tasksTable = new SortableTable<StudyTask>(
    [
      { key: "object", label: "Object", value: (t) => t.object, render: (t) => h("a", { href: `#/objects/${t.object_id}` }, t.object) },
      { key: "part", label: "Part", value: (t) => t.part, render: (t) => `${t.part}${t.part_label ? ` (${t.part_label})` : ""}` },
      { key: "instruction", label: "Instruction", value: (t) => t.instruction, render: (t) => h("a", { href: `#/quality/tasks/${t.step_id}` }, t.instruction) },
      { key: "fold", label: "Fold", value: (t) => t.fold, numeric: true },
      { key: "demonstrations", label: "Done / target", value: (t) => t.demonstrations / t.target, numeric: true, render: (t) => h("span", { "data-testid": `study-task-done-${t.step_id}` }, `${t.demonstrations} / ${t.target}`) },
      { key: "rejected", label: "Rejected", value: (t) => t.rejected, numeric: true },
      { key: "open", label: "Open", value: (t) => t.open_assignments, numeric: true },
    ],
    { testId: "study-tasks", rowId: (t) => t.step_id, sort: ["object", "asc"] },
  );

  const kind = h("select", { "data-testid": "link-kind", "aria-label": "Kind of link" }, ...(["invite", "mturk", "prolific"] as const).map((k) => h("option", { value: k }, KIND_LABEL[k])));
  const label = h("input", { type: "text", "data-testid": "link-label", placeholder: "label (e.g. wave 1)", maxlength: 200 });
  const days = h("input", { type: "number", "data-testid": "link-days", min: 1, max: 3650, placeholder: "30", "aria-label": "Expires in days (invites)" });
  const makeLink = h("button", { type: "button", class: "primary", "data-testid": "link-create" }, "Create link");
  kind.addEventListener("change", () => {
    days.hidden = kind.value !== "invite";
  });
  makeLink.addEventListener("click", async () => {
    makeLink.disabled = true;
    try {
      const k = kind.value as StudyLink["kind"];
      await api.createLink(studyId, { kind: k, label: label.value.trim(), expires_in_days: k === "invite" && days.value ? Number(days.value) : null });
      label.value = "";
      ctx.toast.show(`${KIND_LABEL[k]} link created.`);
      await load();
    } catch (error) {
      ctx.toast.show(describe(error), 6000);
    } finally {
      makeLink.disabled = false;
    }
  });

  const linkCard = (link: StudyLink): HTMLElement => {
    const url = absoluteUrl(link, window.location.origin);
    const state = link.revoked_at ? badge("revoked", "bad") : link.active ? badge("active", "ok") : badge("expired", "muted");
    const urlBox = h("input", { type: "text", readonly: true, value: url, class: "link-url", "data-testid": `link-url-${link.id}`, "aria-label": "The link" });
    const extra: HTMLElement[] = [];
    if (link.kind === "mturk") {
      const xml = externalQuestion(url);
      extra.push(h("details", {}, h("summary", {}, "ExternalQuestion XML"), h("pre", { class: "code small", "data-testid": `link-xml-${link.id}` }, xml), h("button", { type: "button", class: "secondary small-button", onclick: () => void copy(xml, ctx, "XML") }, "Copy XML")));
      extra.push(h("p", { class: "muted small" }, "MTurk appends assignmentId, hitId, workerId and turkSubmitTo; the session ends with MTurk's submit form."));
    }
    if (link.kind === "prolific") {
      extra.push(h("p", { class: "small" }, "Completion code for Prolific: ", h("code", { "data-testid": `link-code-${link.id}` }, link.completion_code ?? ""), " · redirect: ", h("code", {}, link.completion_url ?? "")));
    }
    if (link.kind === "invite") {
      extra.push(h("p", { class: "muted small" }, `Anyone with the link; each session ends with its own completion code.${link.expires_at ? ` Expires ${when(link.expires_at)}.` : ""}`));
    }
    return h(
      "div",
      { class: "link-card", "data-testid": `link-${link.id}`, "data-kind": link.kind },
      h("div", { class: "link-row" }, h("strong", {}, KIND_LABEL[link.kind]), link.label ? h("span", { class: "muted" }, link.label) : null, state, h("span", { class: "muted small" }, `${link.sessions} session(s)`)),
      h(
        "div",
        { class: "link-row" },
        urlBox,
        h("button", { type: "button", class: "secondary small-button", "data-testid": `link-copy-${link.id}`, onclick: () => void copy(url, ctx, "Link") }, "Copy"),
        link.revoked_at ? null : confirmButton("Revoke", "Revoke: sure?", () => void revoke(link), { "data-testid": `link-revoke-${link.id}`, class: "secondary danger small-button" }),
      ),
      ...extra,
    );
  };

  const revoke = async (link: StudyLink): Promise<void> => {
    try {
      await api.revokeLink(studyId, link.id);
      ctx.toast.show("Link revoked: it opens no new session.");
      await load();
    } catch (error) {
      ctx.toast.show(describe(error), 6000);
    }
  };

  const toggle = async (): Promise<void> => {
    try {
      study = await api.setStudyStatus(studyId, study.status === "active" ? "paused" : "active");
      ctx.toast.show(study.status === "paused" ? "Paused: its links open no new session (open sessions go on)." : "Resumed.");
      await load();
    } catch (error) {
      ctx.toast.show(describe(error), 6000);
    }
  };

  const renderSettings = (s: StudyDetail): void => {
    const size = h("input", { type: "number", min: 1, max: 100, value: s.session_size, "data-testid": "study-edit-size" });
    const target = h("input", { type: "number", min: 1, max: 100000, value: s.target_per_task, "data-testid": "study-edit-target" });
    const share = h("input", { type: "number", min: 0, max: 100, step: 5, value: Math.round(s.min_demonstrated_share * 100), "data-testid": "study-edit-share" });
    const save = h("button", { type: "button", class: "secondary", "data-testid": "study-save" }, "Save");
    save.addEventListener("click", async () => {
      const percent = Number(share.value);
      if (share.value === "" || !Number.isFinite(percent) || percent < 0 || percent > 100) {
        ctx.toast.show("The share of tasks that need a demonstration is a percentage from 0 to 100.", 6000);
        return;
      }
      try {
        await api.updateStudy(studyId, { session_size: Number(size.value) || null, target_per_task: Number(target.value) || null, min_demonstrated_share: percent / 100 });
        ctx.toast.show("Saved.");
        await load();
      } catch (error) {
        ctx.toast.show(describe(error), 6000);
      }
    });
    settings.replaceChildren(
      h("h2", {}, "Settings"),
      h("p", { class: "small" }, s.every_task ? "Every task of the platform (a study named by sessions before studies were set up)." : `${s.tasks} task(s); tutorial: ${s.tutorial ?? "the platform's"}.`),
      h(
        "div",
        { class: "form-grid" },
        field("Session size", size),
        field("Target per task", target),
        field("Tasks that need a demonstration (%)", share, "before a session gives its completion code; the rest may be skipped"),
      ),
      h("p", { class: "small", "data-testid": "study-completion-rule" }, completionRule(s)),
      h("div", { class: "button-row" }, save),
    );
  };

  const renderProgress = (p: StudyProgress): void => {
    figures.textContent = `${p.demonstrations} of ${p.target} demonstrations · ${p.sessions_started} session(s) started, ${p.sessions_completed} completed · median time per assignment ${p.median_duration_s === null ? "—" : `${formatNumber(p.median_duration_s)} s`}`;
    const taskLabel = (t: StudyTask): string => `${t.object}/${t.part}`;
    plots.replaceChildren(
      plotPanel("Demonstrations per task (tick: target)", "plot-tasks", (c) => drawBars(c, p.tasks.map((t) => ({ label: taskLabel(t), value: t.demonstrations, target: t.target })), "tasks")),
      plotPanel("Per fold", "plot-folds", (c) => drawBars(c, p.folds.map((f) => ({ label: f.fold === null ? "none" : `fold ${f.fold}`, value: f.demonstrations, target: f.target })), "demonstrations against target")),
      plotPanel("Per day", "plot-days", (c) => drawBars(c, p.days.map((d) => ({ label: d.day.slice(5), value: d.demonstrations })), "demonstrations a day (UTC)")),
      plotPanel("Sessions a day", "plot-sessions", (c) =>
        drawBars(c, p.days.flatMap((d) => [{ label: `${d.day.slice(5)} ▶`, value: d.sessions_started }, { label: "✓", value: d.sessions_completed }]), "started ▶, completed ✓"),
      ),
    );
    tasksTable.setRows(p.tasks);
  };

  const load = async (): Promise<void> => {
    const [s, p] = await Promise.all([api.study(studyId), api.studyProgress(studyId)]);
    study = s;
    const button = h("button", { type: "button", class: s.status === "active" ? "secondary" : "primary", "data-testid": "study-toggle", onclick: () => void toggle() }, s.status === "active" ? "Pause" : "Resume");
    head.replaceChildren(
      h("h1", {}, s.title || s.name, " ", badge(s.status, s.status === "active" ? "ok" : "warn", "study-status")),
      h("span", { class: "muted" }, s.title ? s.name : ""),
      button,
    );
    renderSettings(s);
    links.replaceChildren(...(s.links.length ? s.links.map(linkCard) : [h("p", { class: "muted small" }, "No link yet.")]));
    renderProgress(p);
  };

  const el = h(
    "div",
    { class: "admin-page", "data-testid": "page-study" },
    h("p", { class: "small" }, h("a", { href: "#/studies" }, "← every study")),
    head,
    h("section", { class: "panel" }, h("h2", {}, "Progress"), figures),
    plots,
    h("section", { class: "panel" }, h("h2", {}, "Entry links"), h("div", { class: "link-form" }, kind, label, days, makeLink), links),
    settings,
    h("section", { class: "panel" }, h("h2", {}, "Tasks"), tasksTable.el),
  );
  return { el, ready: load(), dispose: () => undefined };
}
