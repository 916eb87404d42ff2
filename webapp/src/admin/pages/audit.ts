/** The audit log (owners): every write — who, what, when, before and after — newest first,
 * filtered by action (exact, or a prefix ending in a dot: ``part.``). */
import type { AuditEntry } from "../../api/admin";
import { h } from "../../ui/dom";
import { describe, type Page, type PageContext } from "../page";
import { SortableTable, when } from "../widgets";

const PAGE = 50;

function values(v: Record<string, unknown> | null): string {
  if (!v) return "";
  const text = JSON.stringify(v);
  return text.length > 160 ? `${text.slice(0, 157)}…` : text;
}

export function auditPage(ctx: PageContext): Page {
  let skip = 0;
  const filter = h("input", { type: "text", placeholder: "e.g. part. or scene.upload", "data-testid": "audit-filter", "aria-label": "Action" });
  const count = h("span", { class: "muted", "data-testid": "audit-count" });
  const prev = h("button", { type: "button", class: "secondary small-button", onclick: () => void load(Math.max(0, skip - PAGE)) }, "← newer");
  const next = h("button", { type: "button", class: "secondary small-button", onclick: () => void load(skip + PAGE) }, "older →");
  const table = new SortableTable<AuditEntry>(
    [
      { key: "when", label: "When", value: (e) => e.id, render: (e) => when(e.created_at), numeric: true },
      { key: "actor", label: "Who", value: (e) => e.actor },
      { key: "action", label: "What", value: (e) => e.action, render: (e) => h("code", {}, e.action) },
      { key: "target", label: "Target", value: (e) => e.target },
      { key: "before", label: "Before", value: (e) => values(e.before), render: (e) => h("span", { class: "json", title: JSON.stringify(e.before) }, values(e.before)) },
      { key: "after", label: "After", value: (e) => values(e.after), render: (e) => h("span", { class: "json", title: JSON.stringify(e.after) }, values(e.after)) },
    ],
    { testId: "audit", rowId: (e) => e.id, sort: ["when", "desc"] },
  );
  const load = async (from = 0): Promise<void> => {
    const action = filter.value.trim();
    try {
      const page = await ctx.api.audit({ action: action || undefined, skip: from, limit: PAGE });
      skip = from;
      table.setRows(page.data);
      count.textContent = `${page.count} entries${page.count > PAGE ? `, ${from + 1}–${Math.min(page.count, from + PAGE)} shown` : ""}`;
      prev.disabled = from === 0;
      next.disabled = from + PAGE >= page.count;
    } catch (error) {
      ctx.toast.show(describe(error), 6000);
    }
  };
  filter.addEventListener("change", () => void load(0));
  const el = h(
    "div",
    { class: "admin-page", "data-testid": "page-audit" },
    h("h1", {}, "Audit log"),
    h("section", { class: "panel" }, h("div", { class: "button-row" }, h("label", { class: "field inline" }, h("span", { class: "field-label" }, "Action"), filter), count, h("span", { class: "spacer" }), prev, next), table.el),
  );
  return { el, ready: load(0), dispose: () => undefined };
}
