/**
 * Folds: objects and accepted demonstrations per fold; each object's fold (owners change
 * it, unless seeds crossed between it and another object — then it stays); balancing by
 * demonstrations places new objects, or all that may move.
 */
import type { FoldPublic, ObjectPublic } from "../../api/admin";
import { canReview } from "../../model/roles";
import { h } from "../../ui/dom";
import { describe, type Page, type PageContext } from "../page";
import { SortableTable, formatNumber } from "../widgets";

export function foldsPage(ctx: PageContext): Page {
  const { api } = ctx;
  const owner = canReview(ctx.me.role);
  let folds: FoldPublic[] = [];
  const cards = h("div", { class: "fold-cards", "data-testid": "fold-cards" });
  const foldCell = (o: ObjectPublic): HTMLElement => {
    if (!owner || o.fold_locked) {
      return h("span", { title: o.fold_locked ? "Seeds crossed between this object and another of its fold: it stays there" : "" }, o.fold === null ? "none" : `${o.fold}${o.fold_locked ? " 🔒" : ""}`);
    }
    const ids = folds.length ? folds.map((f) => f.id) : [1, 2, 3, 4, 5];
    const select = h("select", { "data-testid": `fold-of-${o.name}`, "aria-label": `Fold of ${o.name}` }, h("option", { value: "", selected: o.fold === null }, "none"), ...ids.map((f) => h("option", { value: f, selected: o.fold === f }, String(f))));
    select.addEventListener("change", () => {
      api.setFold(o.id, select.value ? Number(select.value) : null).then(
        async () => {
          ctx.toast.show(`${o.name} moved.`);
          await load();
        },
        (error: unknown) => {
          ctx.toast.show(describe(error), 6000);
          void load();
        },
      );
    });
    return select;
  };
  const table = new SortableTable<ObjectPublic>(
    [
      { key: "name", label: "Object", value: (o) => o.name, render: (o) => h("a", { href: `#/objects/${o.id}` }, o.name) },
      { key: "kind", label: "Kind", value: (o) => o.kind },
      { key: "demonstrations", label: "Demonstrations", value: (o) => o.demonstrations, numeric: true },
      { key: "fold", label: "Fold", value: (o) => o.fold, numeric: true, render: foldCell },
    ],
    { testId: "fold-objects", rowId: (o) => o.id, sort: ["fold", "asc"] },
  );
  const balance = (all: boolean): void => {
    api.balanceFolds(!all).then(
      async (moves) => {
        ctx.toast.show(moves.count ? `${moves.count} object(s) placed: ${moves.data.map((m) => `${m.object} → ${m.after}`).join(", ")}` : "Nothing to move.", 6000);
        await load();
      },
      (error: unknown) => ctx.toast.show(describe(error), 6000),
    );
  };
  const load = async (): Promise<void> => {
    const [f, objects] = await Promise.all([api.folds(), api.objects()]);
    folds = f.data;
    cards.replaceChildren(
      ...folds.map((fold) => h("div", { class: "fold-card", "data-testid": `fold-${fold.id}` }, h("strong", {}, `Fold ${fold.id}`), h("span", {}, `${fold.objects} objects`), h("span", { class: "muted" }, `${formatNumber(fold.demonstrations)} demonstrations`))),
    );
    table.setRows(objects.data);
  };
  const el = h(
    "div",
    { class: "admin-page", "data-testid": "page-folds" },
    h("h1", {}, "Folds"),
    h("p", { class: "muted" }, "Cross-validation is by object: an assignment is seeded only from another object of its own fold, so an object whose seeds crossed (🔒) stays where it is."),
    cards,
    owner
      ? h(
          "div",
          { class: "button-row" },
          h("button", { type: "button", class: "primary", "data-testid": "balance-new", onclick: () => balance(false) }, "Place objects without a fold"),
          h("button", { type: "button", class: "secondary", "data-testid": "balance-all", onclick: () => balance(true) }, "Rebalance every movable object"),
        )
      : null,
    h("section", { class: "panel" }, h("h2", {}, "Objects"), table.el),
  );
  return { el, ready: load(), dispose: () => undefined };
}
