/** Accounts (owners): invite an admin (a password made and shown once, or given), change a
 * role, disable or enable an account. Every change lands in the audit log. */
import type { AdminPublic } from "../../api/admin";
import { h } from "../../ui/dom";
import { describe, type Page, type PageContext } from "../page";
import { SortableTable, badge, when } from "../widgets";

export function accountsPage(ctx: PageContext): Page {
  const { api } = ctx;
  const change = (a: AdminPublic, body: { role?: "owner" | "labeller"; active?: boolean }): void => {
    api.updateAdmin(a.id, body).then(
      async () => {
        ctx.toast.show(`${a.username} updated.`);
        await load();
      },
      (error: unknown) => {
        ctx.toast.show(describe(error), 6000);
        void load();
      },
    );
  };
  const table = new SortableTable<AdminPublic>(
    [
      { key: "username", label: "Name", value: (a) => a.username, render: (a) => h("span", {}, a.username, a.id === ctx.me.id ? badge("you", "info") : "") },
      {
        key: "role",
        label: "Role",
        value: (a) => a.role,
        render: (a) => {
          const select = h("select", { "data-testid": `role-${a.username}`, "aria-label": `Role of ${a.username}`, disabled: a.id === ctx.me.id }, ...(["owner", "labeller"] as const).map((r) => h("option", { value: r, selected: a.role === r }, r)));
          select.addEventListener("change", () => change(a, { role: select.value as "owner" | "labeller" }));
          return select;
        },
      },
      {
        key: "active",
        label: "Active",
        value: (a) => a.active,
        render: (a) =>
          h("button", { type: "button", class: "secondary small-button", "data-testid": `toggle-${a.username}`, disabled: a.id === ctx.me.id, onclick: () => change(a, { active: !a.active }) }, a.active ? "Disable" : "Enable"),
      },
      { key: "created", label: "Since", value: (a) => a.created_at, render: (a) => when(a.created_at) },
    ],
    { testId: "admins", rowId: (a) => a.username, sort: ["username", "asc"] },
  );
  const username = h("input", { type: "text", "data-testid": "invite-username", "aria-label": "Name", maxlength: 100 });
  const role = h("select", { "data-testid": "invite-role", "aria-label": "Role" }, h("option", { value: "labeller" }, "labeller"), h("option", { value: "owner" }, "owner"));
  const password = h("input", { type: "password", "data-testid": "invite-password", "aria-label": "Password (optional)", placeholder: "leave empty: one is made", autocomplete: "new-password" });
  const result = h("div", { class: "small", role: "status", "data-testid": "invite-result" });
  const invite = h("button", { type: "button", class: "primary", "data-testid": "invite" }, "Invite");
  invite.addEventListener("click", () => {
    invite.disabled = true;
    api.inviteAdmin({ username: username.value.trim(), role: role.value as "owner" | "labeller", password: password.value || null }).then(
      async (made) => {
        result.replaceChildren(
          badge("created", "ok"),
          ` ${made.admin.username} (${made.admin.role}). `,
          made.password ? h("span", {}, "Their password, shown only now: ", h("code", { class: "code", "data-testid": "invite-password-shown" }, made.password)) : "They sign in with the password you gave.",
        );
        username.value = "";
        password.value = "";
        invite.disabled = false;
        await load();
      },
      (error: unknown) => {
        result.replaceChildren(badge("refused", "bad"), ` ${describe(error)}`);
        invite.disabled = false;
      },
    );
  });
  const load = async (): Promise<void> => table.setRows((await api.admins()).data);
  const el = h(
    "div",
    { class: "admin-page", "data-testid": "page-accounts" },
    h("h1", {}, "Accounts"),
    h(
      "section",
      { class: "panel" },
      h("h2", {}, "Invite an admin"),
      h("p", { class: "muted small" }, "A labeller labels scenes, parts and manuals and records expert demonstrations; an owner also reviews, runs studies, exports and manages accounts."),
      h("div", { class: "invite-row" }, h("label", { class: "field" }, h("span", { class: "field-label" }, "Name"), username), h("label", { class: "field" }, h("span", { class: "field-label" }, "Role"), role), h("label", { class: "field" }, h("span", { class: "field-label" }, "Password"), password), invite),
      result,
    ),
    h("section", { class: "panel" }, h("h2", {}, "Admins"), table.el),
  );
  return { el, ready: load(), dispose: () => undefined };
}
