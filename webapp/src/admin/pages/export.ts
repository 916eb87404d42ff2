/**
 * Data out: the Robobarista-format zip (read back with ``robobarista_core.dataset.read_dataset``)
 * or the demonstrations as JSON (each with its instruction, seed and study); by fold; with
 * or without rejected demonstrations.
 */
import { h } from "../../ui/dom";
import { describe, type Page, type PageContext } from "../page";
import { download, formatNumber } from "../widgets";

export function exportPage(ctx: PageContext): Page {
  const { api } = ctx;
  const format = h("select", { "data-testid": "export-format", "aria-label": "Format" }, h("option", { value: "zip" }, "Robobarista zip (folders, expert/ included)"), h("option", { value: "json" }, "JSON (demonstrations)"));
  const source = h("select", { "data-testid": "export-source", "aria-label": "Demonstrations" }, h("option", { value: "crowd" }, "crowd"), h("option", { value: "expert" }, "expert"));
  const fold = h("select", { "data-testid": "export-fold", "aria-label": "Fold" }, h("option", { value: "" }, "every fold"));
  const study = h("select", { "data-testid": "export-study", "aria-label": "Study" }, h("option", { value: "" }, "every study"));
  const rejected = h("input", { type: "checkbox", "data-testid": "export-rejected" });
  const status = h("p", { class: "small", role: "status", "data-testid": "export-status" });
  const go = h("button", { type: "button", class: "primary", "data-testid": "export-download" }, "Download");
  const sourceRow = h("label", { class: "field inline" }, h("span", { class: "field-label" }, "Demonstrations"), source);
  const sync = (): void => {
    sourceRow.hidden = format.value !== "json";
  };
  format.addEventListener("change", sync);
  go.addEventListener("click", async () => {
    go.disabled = true;
    const q = { fold: fold.value ? Number(fold.value) : null, study: study.value ? Number(study.value) : null, include_rejected: rejected.checked };
    const suffix = `${q.study ? `-study${q.study}` : ""}${q.fold ? `-fold${q.fold}` : ""}${q.include_rejected ? "-with-rejected" : ""}`;
    status.textContent = "Preparing…";
    try {
      if (format.value === "zip") {
        const blob = await api.exportZip(q);
        download(blob, `robobarista${suffix}.zip`);
        status.textContent = `robobarista${suffix}.zip: ${formatNumber(blob.size)} bytes.`;
      } else {
        const all = [];
        let skip = 0;
        for (;;) {
          const page = await api.exportJson({ ...q, source: source.value as "crowd" | "expert", skip, limit: 1000 });
          all.push(...page.data);
          skip += page.data.length;
          if (page.data.length === 0 || skip >= page.count) break;
        }
        download(new Blob([JSON.stringify({ data: all, count: all.length }, null, 1)], { type: "application/json" }), `demonstrations-${source.value}${suffix}.json`);
        status.textContent = `${all.length} ${source.value} demonstrations.`;
      }
    } catch (error) {
      status.textContent = describe(error);
    } finally {
      go.disabled = false;
    }
  });
  const ready = Promise.all([api.folds(), api.studies()]).then(([folds, studies]) => {
    fold.append(...folds.data.map((f) => h("option", { value: f.id }, `fold ${f.id} (${f.objects} objects)`)));
    study.append(...studies.data.map((s) => h("option", { value: s.id }, s.title ? `${s.title} (${s.name})` : s.name)));
    sync();
  });
  const el = h(
    "div",
    { class: "admin-page", "data-testid": "page-export" },
    h("h1", {}, "Export"),
    h(
      "section",
      { class: "panel export" },
      h("label", { class: "field inline" }, h("span", { class: "field-label" }, "Format"), format),
      sourceRow,
      h("label", { class: "field inline" }, h("span", { class: "field-label" }, "Study"), study),
      h("label", { class: "field inline" }, h("span", { class: "field-label" }, "Fold"), fold),
      h("label", { class: "check-inline" }, rejected, " include rejected demonstrations"),
      h("div", { class: "button-row" }, go),
      status,
      h("p", { class: "muted small" }, "Object ids are the same in the API and in the export (the JSON carries both the id and the folder name, and each demonstration's instruction, seed and study). By study: the crowd demonstrations of its sessions and the expert ones of its tasks. Objects still being labelled (no parts yet) are left out of the zip."),
    ),
  );
  return { el, ready, dispose: () => undefined };
}
