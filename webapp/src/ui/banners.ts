/** The preview banner, the error/retry banner and short notices: each over the view, so
 * that showing one never moves the editor. */
import { h } from "./dom";

export function previewBanner(): HTMLElement {
  return h(
    "div",
    { class: "banner preview", "data-testid": "preview-banner", role: "status" },
    h("strong", {}, "Preview. "),
    "This is what the task looks like. Accept the HIT to start — editing is disabled until then.",
  );
}

export class ErrorBanner {
  readonly el: HTMLElement;
  private readonly text: HTMLElement;
  private readonly button: HTMLButtonElement;
  private retry: (() => void) | null = null;

  constructor() {
    this.text = h("span", { class: "banner-text" });
    this.button = h("button", { type: "button", class: "banner-button", onclick: () => this.retry?.() }, "Retry now");
    this.el = h("div", { class: "banner error", "data-testid": "error-banner", role: "alert", hidden: true }, this.text, this.button);
  }

  /** Show `message`; with `retry`, a button that runs it. Nothing is lost meanwhile. */
  show(message: string, retry?: () => void): void {
    this.text.textContent = message;
    this.retry = retry ?? null;
    this.button.hidden = !retry;
    this.el.hidden = false;
  }

  hide(): void {
    this.el.hidden = true;
    this.retry = null;
  }
}

export class Toast {
  readonly el = h("div", { class: "toast", "data-testid": "toast", role: "status", "aria-live": "polite", hidden: true });
  private timer = 0;

  /** A notice over the view for ``ms``; ``kind`` "success" for a confirmation. */
  show(message: string, ms = 3500, kind: "info" | "success" = "info"): void {
    this.el.textContent = message;
    this.el.dataset.kind = kind;
    this.el.hidden = false;
    window.clearTimeout(this.timer);
    this.timer = window.setTimeout(() => (this.el.hidden = true), ms);
  }
}
