/**
 * What each admin role may open (issue 11): a labeller does scenes, parts, manuals and
 * expert demonstrations and reads quality; an owner also reviews, moves folds, exports,
 * runs studies and manages accounts. Both read the jobs and the models; only owners
 * retry, cancel, retrain, promote, roll back and manage robots' API keys. The server
 * enforces it; this only shapes the navigation.
 */
export type Role = "owner" | "labeller";

export interface NavItem {
  route: string;
  label: string;
  owner: boolean;
}

export const NAV: readonly NavItem[] = [
  { route: "objects", label: "Scenes & objects", owner: false },
  { route: "quality", label: "Quality", owner: false },
  { route: "workers", label: "Workers", owner: false },
  { route: "folds", label: "Folds", owner: false },
  { route: "jobs", label: "Jobs", owner: false },
  { route: "models", label: "Models", owner: false },
  { route: "studies", label: "Studies", owner: true },
  { route: "export", label: "Export", owner: true },
  { route: "accounts", label: "Accounts", owner: true },
  { route: "api-keys", label: "API keys", owner: true },
  { route: "audit", label: "Audit log", owner: true },
];

export function navFor(role: Role): NavItem[] {
  return NAV.filter((item) => role === "owner" || !item.owner);
}

export function mayOpen(role: Role, route: string): boolean {
  const item = NAV.find((n) => n.route === route);
  return item === undefined || role === "owner" || !item.owner;
}

/** Writes only owners may make (reviews, flags, folds, jobs, models). */
export function canReview(role: Role): boolean {
  return role === "owner";
}
