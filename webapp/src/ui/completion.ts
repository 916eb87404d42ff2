/** The last page: the marketplace's completion code, link or auto-posted MTurk form. */
import type { components } from "../api/schema";
import { h } from "./dom";

type Completion = components["schemas"]["CompletionPublic"];

/** Post an MTurk externalSubmit form (the page navigates away). */
function postForm(form: NonNullable<Completion["submit_form"]>): HTMLFormElement {
  const el = h("form", { method: form.method, action: form.action, class: "hidden-form" });
  for (const [name, value] of Object.entries(form.fields)) el.append(h("input", { type: "hidden", name, value }));
  return el;
}

export function completionPage(done: Completion, autoPostMs = 1500): HTMLElement {
  const code = h("code", { class: "code", "data-testid": "completion-code" }, done.completion_code);
  const copy = h("button", { type: "button", class: "secondary" }, "Copy code");
  copy.addEventListener("click", () => {
    void navigator.clipboard?.writeText(done.completion_code).then(() => (copy.textContent = "Copied"));
  });
  const parts: (HTMLElement | string)[] = [
    h("div", { class: "done-mark", "aria-hidden": "true" }, "✓"),
    h("h1", {}, "Thank you — all done!"),
    h("p", {}, "Your demonstrations are saved. They teach robots to operate appliances they have never seen."),
    h("div", { class: "code-row" }, h("span", { class: "muted" }, "Completion code"), code, copy),
  ];
  if (done.redirect_url) {
    parts.push(h("a", { class: "primary button", href: done.redirect_url, rel: "noreferrer" }, "Return to Prolific"));
  }
  if (done.submit_form) {
    const form = postForm(done.submit_form);
    form.append(h("button", { type: "submit", class: "primary" }, "Submit the HIT"));
    parts.push(h("p", { class: "muted small" }, "Sending your work to MTurk…"), form);
    window.setTimeout(() => form.submit(), autoPostMs);
  }
  return h("main", { class: "page completion", "data-testid": "completion" }, h("div", { class: "card" }, ...parts));
}
