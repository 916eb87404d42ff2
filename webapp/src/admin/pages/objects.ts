/**
 * Scenes in: drop a scan (PLY, PCD, x,y,z[,r,g,b] text) or choose it, name the new object,
 * upload with a progress bar; the answer says what was read (points, invalid ones dropped,
 * the support plane) and links to the labelling page. Below, every object.
 */
import type { ObjectPublic, UpHint } from "../../api/admin";
import { nextObjectName } from "../../model/tables";
import { h } from "../../ui/dom";
import { describe, type Page, type PageContext } from "../page";
import { ProgressBar, SortableTable, badge, bytes, formatNumber } from "../widgets";

export function objectsPage(ctx: PageContext): Page {
  const { api } = ctx;
  let file: File | null = null;
  const input = h("input", { type: "file", class: "visually-hidden", "data-testid": "upload-file", accept: ".ply,.pcd,.csv,.txt,.xyz" });
  const chosen = h("span", { class: "muted", "data-testid": "upload-chosen" }, "No file chosen");
  const name = h("input", { type: "text", "data-testid": "upload-name", "aria-label": "New object's name", pattern: "[A-Za-z0-9][A-Za-z0-9_.-]*", maxlength: 100 });
  const up = h(
    "select",
    { "data-testid": "upload-up", "aria-label": "Where up is in the scan" },
    h("option", { value: "auto" }, "guess (an organized PCD is one depth frame)"),
    h("option", { value: "camera" }, "one depth frame, camera frame (y down)"),
    h("option", { value: "z" }, "a stitched scan, about z up"),
  );
  const start = h("button", { type: "button", class: "primary", "data-testid": "upload-start", disabled: true }, "Upload");
  const progress = new ProgressBar("upload-progress");
  progress.el.hidden = true;
  const status = h("div", { class: "upload-status", role: "status", "data-testid": "upload-status" });
  const drop = h(
    "div",
    { class: "drop", tabindex: 0, "data-testid": "upload-drop", role: "button", "aria-label": "Drop a scan here or choose a file" },
    h("strong", {}, "Drop a scan here"),
    h("span", { class: "muted small" }, "PLY (ascii, binary), PCD (ascii, binary, binary_compressed) or x,y,z[,r,g,b] text; organized Kinect frames welcome"),
    h("span", { class: "drop-row" }, h("button", { type: "button", class: "secondary", onclick: () => input.click() }, "Choose a file"), chosen),
  );
  const choose = (f: File | undefined): void => {
    if (!f) return;
    file = f;
    chosen.textContent = `${f.name} (${bytes(f.size)})`;
    start.disabled = false;
    status.replaceChildren();
  };
  input.addEventListener("change", () => choose(input.files?.[0]));
  drop.addEventListener("keydown", (e) => {
    if (e.key === "Enter" || e.key === " ") input.click();
  });
  for (const type of ["dragenter", "dragover"]) {
    drop.addEventListener(type, (e) => {
      e.preventDefault();
      drop.classList.add("over");
    });
  }
  drop.addEventListener("dragleave", () => drop.classList.remove("over"));
  drop.addEventListener("drop", (e) => {
    e.preventDefault();
    drop.classList.remove("over");
    choose((e as DragEvent).dataTransfer?.files[0]);
  });

  start.addEventListener("click", () => {
    if (!file) return;
    const objectName = name.value.trim();
    start.disabled = true;
    progress.el.hidden = false;
    progress.set(0);
    status.replaceChildren(h("span", { class: "muted" }, `Uploading ${file.name}…`));
    api
      .uploadScene(file, file.name, objectName, up.value as UpHint, (sent, total) => {
        progress.set(sent / total);
        if (sent >= total) status.replaceChildren(h("span", { class: "muted" }, "Reading the scan and finding its support plane…"));
      })
      .then(
        (answer) => {
          progress.set(1);
          const s = answer.scene;
          const plane = s.plane ? `support plane found (${Math.round(s.plane.inlier_share * 100)} % of the points on it; z is up)` : "no support plane found: set it on the next page";
          status.replaceChildren(
            badge("stored", "ok"),
            ` ${answer.object.name}: ${s.n_points.toLocaleString()} points`,
            s.dropped_points ? `, ${s.dropped_points.toLocaleString()} invalid (NaN) dropped` : "",
            `; ${plane}; supervoxels ${s.segmentation.status}. `,
            h("a", { href: `#/objects/${answer.object.id}`, "data-testid": "upload-open" }, `Label ${answer.object.name} →`),
          );
          file = null;
          chosen.textContent = "No file chosen";
          input.value = "";
          void reload();
        },
        (error: unknown) => {
          progress.el.hidden = true;
          status.replaceChildren(badge("refused", "bad"), " ", h("span", { "data-testid": "upload-error" }, describe(error)));
          start.disabled = false;
        },
      );
  });

  const table = new SortableTable<ObjectPublic>(
    [
      { key: "name", label: "Object", value: (o) => o.name, render: (o) => h("a", { href: `#/objects/${o.id}`, "data-testid": `open-${o.name}` }, o.name) },
      { key: "kind", label: "Kind", value: (o) => o.kind },
      { key: "fold", label: "Fold", value: (o) => o.fold, numeric: true, render: (o) => (o.fold === null ? badge("none", "warn") : `${o.fold}${o.fold_locked ? " 🔒" : ""}`) },
      { key: "parts", label: "Parts", value: (o) => o.parts, numeric: true },
      { key: "manuals", label: "Manuals", value: (o) => o.manuals, numeric: true },
      { key: "demonstrations", label: "Demonstrations", value: (o) => o.demonstrations, numeric: true },
    ],
    { testId: "objects", rowId: (o) => o.id, onRow: (o) => ctx.navigate({ page: "object", id: o.id }) },
  );
  const count = h("span", { class: "muted" });

  const reload = async (): Promise<void> => {
    const objects = await api.objects();
    table.setRows(objects.data);
    count.textContent = `${formatNumber(objects.count)} objects`;
    if (!name.value) name.value = nextObjectName(objects.data.map((o) => o.name));
  };

  const el = h(
    "div",
    { class: "admin-page", "data-testid": "page-objects" },
    h("h1", {}, "Scenes & objects"),
    h(
      "section",
      { class: "panel upload" },
      h("h2", {}, "Bring a new appliance in"),
      drop,
      input,
      h(
        "div",
        { class: "upload-row" },
        h("label", { class: "field inline" }, h("span", { class: "field-label" }, "New object"), name),
        h("label", { class: "field inline" }, h("span", { class: "field-label" }, "Up"), up),
        start,
      ),
      progress.el,
      status,
    ),
    h("section", { class: "panel" }, h("h2", {}, "Objects ", count), table.el),
  );
  return { el, ready: reload(), dispose: () => undefined };
}
