/**
 * Modal dialogs of the worker's flow: a question with a few answers (the checks before
 * submitting), and a reason to give (skip a task, report a problem). While one is open the
 * editor's shortcuts are off (``data-modal``); Escape is the cancelling answer.
 */
import { h } from "./dom";

export interface Answer<T> {
  value: T;
  label: string;
  testid: string;
  primary?: boolean;
}

interface Frame {
  overlay: HTMLElement;
  close(): void;
}

function frame(parent: HTMLElement, testid: string, title: string, onEscape: () => void, ...body: (Node | string)[]): Frame {
  const heading = h("h2", { id: `${testid}-title` }, title);
  const overlay = h(
    "div",
    { class: "overlay", "data-modal": "true", "data-testid": testid, role: "dialog", "aria-modal": "true", "aria-labelledby": `${testid}-title` },
    h("div", { class: "dialog ask" }, heading, ...body),
  );
  const returnFocus = document.activeElement instanceof HTMLElement ? document.activeElement : null;
  const onKey = (e: KeyboardEvent): void => {
    if (e.key !== "Escape") return;
    e.preventDefault();
    e.stopPropagation();
    onEscape();
  };
  overlay.addEventListener("keydown", onKey);
  parent.append(overlay);
  return {
    overlay,
    close: () => {
      overlay.remove();
      returnFocus?.focus();
    },
  };
}

/** A question: resolves with the chosen answer's value (Escape: ``cancel``). */
export function ask<T>(parent: HTMLElement, o: { testid: string; title: string; body: (Node | string)[]; answers: Answer<T>[]; cancel: T }): Promise<T> {
  return new Promise((resolve) => {
    const done = (value: T): void => {
      f.close();
      resolve(value);
    };
    const buttons = o.answers.map((a) =>
      h("button", { type: "button", class: a.primary ? "primary" : "secondary", "data-testid": a.testid, onclick: () => done(a.value) }, a.label),
    );
    const f = frame(parent, o.testid, o.title, () => done(o.cancel), ...o.body, h("div", { class: "ask-actions" }, ...buttons));
    (buttons.find((_, i) => o.answers[i]!.primary) ?? buttons[0])?.focus();
  });
}

export interface Reason<R extends string> {
  value: R;
  label: string;
}

/** A reason from a list and an optional comment; null when cancelled. */
export function askReason<R extends string>(
  parent: HTMLElement,
  o: { testid: string; title: string; intro: string; reasons: Reason<R>[]; send: string; maxComment: number },
): Promise<{ reason: R; comment: string | null } | null> {
  return new Promise((resolve) => {
    const name = `${o.testid}-reason`;
    const radios = o.reasons.map((r) => h("input", { type: "radio", name, value: r.value, "data-testid": `${o.testid}-${r.value}` }));
    const comment = h("textarea", {
      class: "comment",
      rows: 2,
      maxlength: o.maxComment,
      placeholder: "Anything else we should know (optional)",
      "data-testid": `${o.testid}-comment`,
      "aria-label": "Comment",
    });
    const send = h("button", { type: "button", class: "primary", "data-testid": `${o.testid}-send`, disabled: true }, o.send);
    const cancel = h("button", { type: "button", class: "secondary", "data-testid": `${o.testid}-cancel` }, "Cancel");
    for (const r of radios) r.addEventListener("change", () => (send.disabled = false));
    const done = (value: { reason: R; comment: string | null } | null): void => {
      f.close();
      resolve(value);
    };
    send.addEventListener("click", () => {
      const chosen = radios.find((r) => r.checked);
      if (!chosen) return;
      done({ reason: chosen.value as R, comment: comment.value.trim() || null });
    });
    cancel.addEventListener("click", () => done(null));
    const f = frame(
      parent,
      o.testid,
      o.title,
      () => done(null),
      h("p", { class: "ask-intro" }, o.intro),
      h("div", { class: "reasons", role: "radiogroup" }, ...o.reasons.map((r, i) => h("label", { class: "reason" }, radios[i]!, r.label))),
      comment,
      h("div", { class: "ask-actions" }, cancel, send),
    );
    radios[0]?.focus();
  });
}
