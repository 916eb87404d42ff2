/** Hash routes of the dashboard: ``#/objects``, ``#/objects/3``, ``#/quality/tasks/12``;
 * an unknown one is the "not found" page (never another page). */
export type Route =
  | { page: "login" }
  | { page: "objects" }
  | { page: "object"; id: number }
  | { page: "quality" }
  | { page: "task"; id: number }
  | { page: "workers" }
  | { page: "folds" }
  | { page: "studies" }
  | { page: "study"; id: number }
  | { page: "expert"; id: number }
  | { page: "export" }
  | { page: "accounts" }
  | { page: "audit" }
  | { page: "jobs" }
  | { page: "job"; id: number }
  | { page: "models" }
  | { page: "model"; id: number }
  | { page: "api-keys" }
  | { page: "not-found"; hash: string };

const ID = /^[1-9]\d{0,9}$/;

export function parseRoute(hash: string): Route | null {
  const parts = hash.replace(/^#\/?/, "").split("/").filter(Boolean);
  const [head, second, third] = parts;
  if (parts.length === 0) return { page: "objects" };
  if (head === "objects" && second !== undefined && parts.length === 2 && ID.test(second)) return { page: "object", id: Number(second) };
  if (head === "quality" && second === "tasks" && third !== undefined && parts.length === 3 && ID.test(third)) return { page: "task", id: Number(third) };
  if (head === "studies" && second !== undefined && parts.length === 2 && ID.test(second)) return { page: "study", id: Number(second) };
  if (head === "expert" && second !== undefined && parts.length === 2 && ID.test(second)) return { page: "expert", id: Number(second) };
  if (head === "jobs" && second !== undefined && parts.length === 2 && ID.test(second)) return { page: "job", id: Number(second) };
  if (head === "models" && second !== undefined && parts.length === 2 && ID.test(second)) return { page: "model", id: Number(second) };
  if (parts.length === 1) {
    const simple = ["login", "objects", "quality", "workers", "folds", "studies", "export", "accounts", "audit", "jobs", "models", "api-keys"] as const;
    const found = simple.find((p) => p === head);
    if (found) return { page: found } as Route;
  }
  return null;
}

/** The route of ``hash``, or the "not found" page that names it. */
export function routeOf(hash: string): Route {
  return parseRoute(hash) ?? { page: "not-found", hash };
}

export function hrefOf(route: Route): string {
  if (route.page === "object") return `#/objects/${route.id}`;
  if (route.page === "task") return `#/quality/tasks/${route.id}`;
  if (route.page === "study") return `#/studies/${route.id}`;
  if (route.page === "expert") return `#/expert/${route.id}`;
  if (route.page === "job") return `#/jobs/${route.id}`;
  if (route.page === "model") return `#/models/${route.id}`;
  if (route.page === "not-found") return route.hash;
  return `#/${route.page}`;
}

/** The navigation entry a route belongs to (for the highlighted tab and the role check). */
export function sectionOf(route: Route): string {
  if (route.page === "object") return "objects";
  if (route.page === "task" || route.page === "expert") return "quality";
  if (route.page === "study") return "studies";
  if (route.page === "job") return "jobs";
  if (route.page === "model") return "models";
  return route.page;
}
