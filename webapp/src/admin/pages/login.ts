/** Sign in: name and password → ``POST /admin/login``, then ``GET /admin/me``. */
import type { AdminClient, AdminPublic } from "../../api/admin";
import { h } from "../../ui/dom";
import { describe, type Page } from "../page";

export function loginPage(api: AdminClient, done: (me: AdminPublic) => void): Page {
  const username = h("input", { type: "text", name: "username", autocomplete: "username", required: true, "data-testid": "login-username" });
  const password = h("input", { type: "password", name: "password", autocomplete: "current-password", required: true, "data-testid": "login-password" });
  const message = h("p", { class: "form-error", role: "alert", "data-testid": "login-error", hidden: true });
  const submit = h("button", { type: "submit", class: "primary", "data-testid": "login-submit" }, "Sign in");
  const form = h(
    "form",
    { class: "card login", "data-testid": "login" },
    h("h1", {}, "Robobarista admin"),
    h("p", { class: "muted" }, "Sign in to label scenes, watch quality and export data."),
    h("label", { class: "field" }, h("span", { class: "field-label" }, "Name"), username),
    h("label", { class: "field" }, h("span", { class: "field-label" }, "Password"), password),
    message,
    submit,
  );
  form.addEventListener("submit", (event) => {
    event.preventDefault();
    submit.disabled = true;
    message.hidden = true;
    api.login(username.value.trim(), password.value).then(done, (error: unknown) => {
      message.textContent = describe(error) === "wrong credentials" ? "Wrong name or password." : describe(error);
      message.hidden = false;
      submit.disabled = false;
      password.select();
    });
  });
  queueMicrotask(() => username.focus());
  return { el: h("div", { class: "page" }, form), ready: Promise.resolve(), dispose: () => undefined };
}
