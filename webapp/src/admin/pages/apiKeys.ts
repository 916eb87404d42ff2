/**
 * Robots' API keys (owners): create one (the key is shown this once, with a copy button),
 * list them (their first characters, when created, last used, revoked), revoke one
 * (asked twice). Every change lands in the audit log.
 */
import type { ApiKeyPublic } from "../../api/admin";
import { h } from "../../ui/dom";
import { describe, type Page, type PageContext } from "../page";
import { SortableTable, badge, confirmButton, copyButton, when } from "../widgets";

export function apiKeysPage(ctx: PageContext): Page {
  const { api } = ctx;
  const revoke = (k: ApiKeyPublic): void => {
    api.revokeApiKey(k.id).then(
      async () => {
        ctx.toast.show(`Key ${k.name} revoked: its next request answers 401.`, 5000);
        await load();
      },
      (error: unknown) => ctx.toast.show(describe(error), 6000),
    );
  };
  const table = new SortableTable<ApiKeyPublic>(
    [
      { key: "name", label: "Name", value: (k) => k.name },
      { key: "prefix", label: "Key", value: (k) => k.prefix, render: (k) => h("code", {}, `${k.prefix}…`) },
      { key: "created", label: "Created", value: (k) => k.created_at, render: (k) => when(k.created_at) },
      { key: "used", label: "Last used", value: (k) => k.last_used_at, render: (k) => h("span", { "data-testid": `api-key-used-${k.id}` }, k.last_used_at ? when(k.last_used_at) : "never"), title: "When a robot last called with it (to the minute)" },
      {
        key: "state",
        label: "State",
        value: (k) => (k.revoked_at ? 1 : 0),
        render: (k) => (k.revoked_at ? h("span", {}, badge("revoked", "muted", `api-key-state-${k.id}`), h("span", { class: "muted small" }, when(k.revoked_at))) : badge("active", "ok", `api-key-state-${k.id}`)),
      },
      { key: "actions", label: "", value: () => null, render: (k) => (k.revoked_at ? "" : confirmButton("Revoke", "Really revoke?", () => revoke(k), { "data-testid": `api-key-revoke-${k.id}`, class: "secondary danger small-button" })) },
    ],
    { testId: "api-keys", rowId: (k) => k.id, sort: ["created", "desc"] },
  );
  const name = h("input", { type: "text", "data-testid": "api-key-name", "aria-label": "Name", placeholder: "e.g. arm-1 kitchen", maxlength: 100 });
  const result = h("div", { class: "key-result", role: "status", "data-testid": "api-key-result" });
  const create = h("button", { type: "button", class: "primary", "data-testid": "api-key-create" }, "Create key");
  create.addEventListener("click", () => {
    create.disabled = true;
    api.createApiKey(name.value.trim()).then(
      async (made) => {
        const key = h("code", { class: "code key-shown", "data-testid": "api-key-shown" }, made.key);
        result.replaceChildren(
          h("p", {}, badge("created", "ok"), ` The key of ${made.name}:`),
          h("div", { class: "key-row" }, key, copyButton(() => made.key, { "data-testid": "api-key-copy" })),
          h("p", { class: "warning small", "data-testid": "api-key-warning" }, "Copy it now: it will not be shown again (only its SHA-256 is stored). A robot sends it as the X-API-Key header."),
        );
        name.value = "";
        create.disabled = false;
        await load();
      },
      (error: unknown) => {
        result.replaceChildren(badge("refused", "bad"), ` ${describe(error)}`);
        create.disabled = false;
      },
    );
  });
  const load = async (): Promise<void> => table.setRows((await api.apiKeys()).data);
  const el = h(
    "div",
    { class: "admin-page", "data-testid": "page-api-keys" },
    h("h1", {}, "API keys"),
    h(
      "section",
      { class: "panel" },
      h("h2", {}, "A key for a robot"),
      h("p", { class: "muted small" }, "Robots call POST /api/v1/predict with a key. Give each robot its own, so that one can be revoked alone."),
      h("div", { class: "invite-row" }, h("label", { class: "field" }, h("span", { class: "field-label" }, "Name"), name), create),
      result,
    ),
    h("section", { class: "panel" }, h("h2", {}, "Keys"), table.el),
  );
  return { el, ready: load(), dispose: () => undefined };
}
