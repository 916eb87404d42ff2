/**
 * The dashboard: a login page, then a layout whose navigation shows what the admin's role
 * allows (``GET /admin/me``), and one page per hash route. Pages share the API client, the
 * toast and the error banner; a page is disposed (its 3D view too) when another opens.
 */
import type * as THREE from "three";
import { AdminClient, type AdminPublic } from "../api/admin";
import { ProgramKeeper } from "../view/programKeeper";
import { Viewer, createRenderer } from "../view/viewer";
import { navFor, mayOpen } from "../model/roles";
import { ErrorBanner, Toast } from "../ui/banners";
import { h, icon } from "../ui/dom";
import { exposeAdminHooks, markReady, resetPageHooks } from "./hooks";
import { describe, type Page, type PageContext } from "./page";
import { hrefOf, routeOf, sectionOf, type Route } from "./router";
import { BearerSession, type AdminSession } from "./session";
import { loginPage } from "./pages/login";
import { objectsPage } from "./pages/objects";
import { objectPage } from "./pages/object";
import { qualityPage } from "./pages/quality";
import { taskPage } from "./pages/task";
import { workersPage } from "./pages/workers";
import { foldsPage } from "./pages/folds";
import { studiesPage } from "./pages/studies";
import { studyPage } from "./pages/study";
import { expertPage } from "./pages/expert";
import { exportPage } from "./pages/export";
import { accountsPage } from "./pages/accounts";
import { auditPage } from "./pages/audit";
import { jobPage, jobsPage } from "./pages/jobs";
import { modelPage, modelsPage } from "./pages/models";
import { apiKeysPage } from "./pages/apiKeys";
import { notFoundPage } from "./pages/notFound";

export class AdminApp {
  private readonly session: AdminSession = new BearerSession();
  private readonly api: AdminClient;
  private readonly toast = new Toast();
  private readonly error = new ErrorBanner();
  private me: AdminPublic | null = null;
  private page: Page | null = null;
  private readonly main = h("main", { class: "admin-main" });
  private readonly nav = h("nav", { class: "admin-nav", "aria-label": "Dashboard" });
  private readonly user = h("div", { class: "admin-user" });
  private afterLogin: Route | null = null;
  private renderer: THREE.WebGLRenderer | null = null;
  private keeper: ProgramKeeper | null = null;

  constructor(private readonly root: HTMLElement) {
    this.api = new AdminClient({
      session: this.session,
      onRetry: (attempt, error) => this.error.show(`Connection problem (${describe(error)}). Retrying… (attempt ${attempt + 1})`),
    });
    this.session.onEnd(() => {
      this.me = null;
      if (routeOf(window.location.hash).page !== "login") {
        this.afterLogin = routeOf(window.location.hash);
        this.go({ page: "login" });
      }
    });
    exposeAdminHooks();
  }

  start(): void {
    this.root.replaceChildren(
      h(
        "div",
        { class: "admin-shell" },
        h(
          "header",
          { class: "topbar admin-top" },
          h("div", { class: "brand" }, h("span", { class: "logo", "aria-hidden": "true" }, icon("gripper")), "Robobarista ", h("span", { class: "muted" }, "admin")),
          this.nav,
          this.user,
        ),
        h("div", { class: "banners" }, this.error.el),
        this.main,
        this.toast.el,
      ),
    );
    window.addEventListener("hashchange", () => this.route());
    this.route();
  }

  private go(route: Route): void {
    const href = hrefOf(route);
    if (window.location.hash === href) this.route();
    else window.location.hash = href;
  }

  private route(): void {
    const route = routeOf(window.location.hash);
    if (!this.session.signedIn || !this.me) {
      if (route.page !== "login") {
        this.afterLogin = route;
        this.go({ page: "login" });
        return;
      }
    } else if (route.page === "login") {
      this.go({ page: "objects" });
      return;
    } else if (!mayOpen(this.me.role, sectionOf(route))) {
      this.toast.show("That page is for owners.");
      this.go({ page: "objects" });
      return;
    }
    this.show(route);
  }

  private show(route: Route): void {
    this.page?.dispose();
    this.page = null;
    this.error.hide();
    resetPageHooks(route.page);
    this.renderChrome(route);
    if (route.page === "login" || !this.me) {
      this.mount(
        loginPage(this.api, (me) => {
          this.me = me;
          const next = this.afterLogin && this.afterLogin.page !== "login" ? this.afterLogin : ({ page: "objects" } as Route);
          this.afterLogin = null;
          this.go(next);
        }),
      );
      return;
    }
    const ctx: PageContext = {
      api: this.api,
      me: this.me,
      toast: this.toast,
      navigate: (r) => this.go(r),
      fail: (error, retry) => this.error.show(describe(error), retry),
      viewer: (container) => {
        this.renderer ??= createRenderer();
        const renderer = this.renderer;
        const keeper = (this.keeper ??= new ProgramKeeper(renderer));
        const viewer = new Viewer(container, { renderer });
        return { viewer, shown: () => keeper.keep(viewer.camera, viewer.scene, viewer.scene, viewer.staticLayer.scene) };
      },
    };
    const pages: Record<Exclude<Route["page"], "login">, () => Page> = {
      objects: () => objectsPage(ctx),
      object: () => objectPage(ctx, (route as { id: number }).id),
      quality: () => qualityPage(ctx),
      task: () => taskPage(ctx, (route as { id: number }).id),
      workers: () => workersPage(ctx),
      folds: () => foldsPage(ctx),
      studies: () => studiesPage(ctx),
      study: () => studyPage(ctx, (route as { id: number }).id),
      expert: () => expertPage(ctx, (route as { id: number }).id),
      export: () => exportPage(ctx),
      accounts: () => accountsPage(ctx),
      audit: () => auditPage(ctx),
      jobs: () => jobsPage(ctx),
      job: () => jobPage(ctx, (route as { id: number }).id),
      models: () => modelsPage(ctx),
      model: () => modelPage(ctx, (route as { id: number }).id),
      "api-keys": () => apiKeysPage(ctx),
      "not-found": () => notFoundPage((route as { hash: string }).hash),
    };
    this.mount(pages[route.page]());
  }

  private mount(page: Page): void {
    this.page = page;
    this.main.replaceChildren(page.el);
    page.ready.then(
      () => {
        if (this.page === page) markReady();
      },
      (error: unknown) => {
        if (this.page === page) this.error.show(`The page could not load: ${describe(error)}`, () => this.route());
      },
    );
  }

  private renderChrome(route: Route): void {
    const me = this.me;
    if (!me) {
      this.nav.replaceChildren();
      this.user.replaceChildren();
      return;
    }
    const section = sectionOf(route);
    this.nav.replaceChildren(
      ...navFor(me.role).map((item) =>
        h("a", { href: `#/${item.route}`, class: item.route === section ? "nav-link active" : "nav-link", "data-testid": `nav-${item.route}`, "aria-current": item.route === section ? "page" : null }, item.label),
      ),
    );
    this.user.replaceChildren(
      h("span", { "data-testid": "whoami" }, me.username),
      h("span", { class: `role role-${me.role}` }, me.role),
      h("button", { type: "button", class: "link", "data-testid": "sign-out", onclick: () => void this.api.logout() }, "Sign out"),
    );
  }
}
