/** An address the dashboard does not know: say so, and link back (never another page). */
import { h } from "../../ui/dom";
import type { Page } from "../page";

export function notFoundPage(hash: string): Page {
  const el = h(
    "div",
    { class: "admin-page", "data-testid": "page-not-found" },
    h(
      "section",
      { class: "panel not-found" },
      h("h1", {}, "Page not found"),
      h("p", {}, "The dashboard has no page at ", h("code", { "data-testid": "not-found-hash" }, hash || "#/"), "."),
      h("p", {}, h("a", { href: "#/objects", class: "button secondary", "data-testid": "not-found-back" }, "← Back to scenes & objects")),
    ),
  );
  return { el, ready: Promise.resolve(), dispose: () => undefined };
}
