/**
 * One manual: its ordered steps (part + instruction) to add, reorder, edit and delete,
 * saved whole. A manual that demonstrations use comes back as a new version (the server
 * says so); a retired version is shown read-only.
 */
import type { ManualDetail, PartPublic } from "../api/admin";
import { ManualDraft } from "../model/manualDraft";
import { h } from "../ui/dom";
import { badge, confirmButton } from "./widgets";

export interface ManualActions {
  save(draft: ManualDraft): Promise<void>;
  remove(): Promise<void>;
}

export function manualCard(
  manual: ManualDetail | null,
  parts: readonly PartPublic[],
  index: number,
  actions: ManualActions,
): HTMLElement {
  const draft = new ManualDraft(manual ? manual.steps.map((s) => ({ partId: s.part_id, instruction: s.instruction })) : []);
  const name = manual ? manual.name : "New manual";
  const list = h("ol", { class: "manual-steps" });
  const problem = h("p", { class: "form-error", hidden: true });
  const save = h("button", { type: "button", class: "primary small-button", "data-testid": `manual-save-${index}` }, "Save");
  const readOnly = manual?.retired ?? false;

  const render = (): void => {
    list.replaceChildren(
      ...draft.steps.map((step, i) => {
        const part = h(
          "select",
          { "aria-label": `Step ${i + 1}'s part`, "data-testid": `manual-${index}-step-${i}-part`, disabled: readOnly },
          ...parts.map((p) => h("option", { value: p.id, selected: p.id === step.partId }, `${p.name}${p.label ? ` (${p.label})` : ""}`)),
        );
        part.addEventListener("change", () => {
          draft.edit(i, { partId: Number(part.value) });
          changed();
        });
        const text = h("textarea", { rows: 2, "aria-label": `Step ${i + 1}'s instruction`, "data-testid": `manual-${index}-step-${i}-text`, disabled: readOnly, placeholder: "e.g. Pull the lever down to start the machine" });
        text.value = step.instruction;
        text.addEventListener("input", () => {
          draft.edit(i, { instruction: text.value });
          changed(false);
        });
        const tools = readOnly
          ? null
          : h(
              "div",
              { class: "step-tools" },
              h("button", { type: "button", class: "tool", title: "Move up", "aria-label": `Move step ${i + 1} up`, "data-testid": `manual-${index}-step-${i}-up`, disabled: i === 0, onclick: () => move(i, -1) }, "↑"),
              h("button", { type: "button", class: "tool", title: "Move down", "aria-label": `Move step ${i + 1} down`, "data-testid": `manual-${index}-step-${i}-down`, disabled: i === draft.steps.length - 1, onclick: () => move(i, 1) }, "↓"),
              h("button", { type: "button", class: "tool", title: "Delete the step", "aria-label": `Delete step ${i + 1}`, "data-testid": `manual-${index}-step-${i}-delete`, onclick: () => {
                draft.remove(i);
                changed();
              } }, "✕"),
            );
        return h("li", { class: "manual-step" }, h("span", { class: "step-number" }, String(i + 1)), h("div", { class: "manual-step-body" }, part, text), tools);
      }),
    );
  };
  const move = (i: number, by: -1 | 1): void => {
    draft.move(i, by);
    changed();
  };
  const changed = (redraw = true): void => {
    if (redraw) render();
    save.disabled = !draft.dirty && manual !== null;
    problem.hidden = true;
  };
  const add = h(
    "button",
    {
      type: "button",
      class: "secondary small-button",
      "data-testid": `manual-add-step-${index}`,
      disabled: parts.length === 0,
      onclick: () => {
        const last = draft.steps[draft.steps.length - 1];
        draft.add(last?.partId ?? parts[0]!.id);
        changed();
        list.querySelectorAll("textarea")[draft.steps.length - 1]?.focus();
      },
    },
    "+ Step",
  );
  save.addEventListener("click", () => {
    const why = draft.problem();
    if (why) {
      problem.textContent = why;
      problem.hidden = false;
      return;
    }
    save.disabled = true;
    actions.save(draft).catch((error: unknown) => {
      problem.textContent = error instanceof Error ? error.message : String(error);
      problem.hidden = false;
      save.disabled = false;
    });
  });
  render();
  changed(false);
  const heading = h(
    "div",
    { class: "manual-head" },
    h("strong", {}, name),
    manual ? h("span", { class: "muted small" }, ` v${manual.version}`) : null,
    manual?.retired ? badge("retired", "muted") : null,
    manual?.replaces ? h("span", { class: "muted small" }, ` replaces ${manual.replaces}`) : null,
  );
  const demos = manual ? manual.steps.reduce((n, s) => n + s.demonstrations, 0) : 0;
  const footer = readOnly
    ? h("p", { class: "muted small" }, `Kept with its ${demos} demonstration(s); no longer served to workers.`)
    : h(
        "div",
        { class: "manual-actions" },
        add,
        h("span", { class: "spacer" }),
        manual ? confirmButton("Delete", demos ? "Retire it?" : "Delete it?", () => void actions.remove(), { "data-testid": `manual-delete-${index}` }) : null,
        save,
      );
  const note = manual && demos && !readOnly ? h("p", { class: "muted small" }, `${demos} demonstration(s) use it: saving makes version ${manual.version + 1} and keeps this one for them.`) : null;
  return h("div", { class: `manual${readOnly ? " retired" : ""}`, "data-testid": `manual-${index}` }, heading, list, note, problem, footer);
}
