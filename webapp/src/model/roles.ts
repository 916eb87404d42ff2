/**
 * What each admin role may open (issue 11): a labeller does scenes, parts, manuals and
 * expert demonstrations and reads quality; an owner also reviews, moves folds, exports,
 * runs studies and manages accounts. The server enforces it; this only shapes the
 * navigation.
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
  { route: "studies", label: "Studies", owner: true },
  { route: "export", label: "Export", owner: true },
  { route: "accounts", label: "Accounts", owner: true },
  { route: "audit", label: "Audit log", owner: true },
];

export function navFor(role: Role): NavItem[] {
  return NAV.filter((item) => role === "owner" || !item.owner);
}

export function mayOpen(role: Role, route: string): boolean {
  const item = NAV.find((n) => n.route === route);
  return item === undefined || role === "owner" || !item.owner;
}

/** Writes only owners may make (reviews, flags, folds). */
export function canReview(role: Role): boolean {
  return role === "owner";
}
