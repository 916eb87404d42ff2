/**
 * Label an object: its scan in 3D (the shared viewer), the support plane (flip it, or pick
 * three floor points), the supervoxels (a background job; colour by them), parts picked
 * from supervoxels (click to add, Shift+click to remove, B+drag to brush, grow by
 * neighbours) with a label and an optional joint, each part's frame as axes, the
 * manuals, and (owners) the fold.
 */
import * as THREE from "three";
import type { ObjectDetail, PartPublic, SceneDetail, SceneLabels } from "../../api/admin";
import { SupervoxelSelection, adjacencyOf } from "../../model/selection";
import { h } from "../../ui/dom";
import { PART_COLOURS } from "../../view/palette";
import { adminHooks } from "../hooks";
import { JointEditor } from "../jointEditor";
import { LabelStage } from "../labelStage";
import { manualCard } from "../manualEditor";
import { describe, nextFrame, type Page, type PageContext } from "../page";
import { badge, confirmButton, formatNumber, panel } from "../widgets";

const POLL_MS = 1500;
const PLANE_BAND_M = 0.01;

export function objectPage(ctx: PageContext, objectId: number): Page {
  const { api } = ctx;
  const owner = ctx.me.role === "owner";
  let detail: ObjectDetail;
  let scene: SceneDetail;
  let labels: SceneLabels = { scene_id: 0, lod: 0, n_points: 0, n_supervoxels: null, supervoxels: null, edges: null, parts: [] };
  let lod = 0;
  let classes: string[] = [];
  let selection = new SupervoxelSelection();
  let selectedPart: number | null = null;
  let colourBySupervoxel = true;
  let floor: THREE.Vector3[] = [];
  let poll = 0;
  let disposed = false;

  const side = h("aside", { class: "side wide", "aria-label": "Labelling" });
  const viewerBox = h("div", { class: "viewer", "data-testid": "viewer" });
  const hint = h("div", { class: "view-hint" }, "Click: add a supervoxel · Shift+click: remove · hold B and drag: brush · drag: orbit · Shift+drag: pan");
  const loading = h("div", { class: "loading", role: "status" }, h("div", { class: "spinner", "aria-hidden": "true" }), h("span", {}, "Loading the scene…"));
  const el = h("div", { class: "page-3d", "data-testid": "page-object" }, side, h("div", { class: "stage" }, viewerBox, hint, loading));

  const view = ctx.viewer(viewerBox);
  const stage = new LabelStage(view.viewer, {
    pick: (ids, remove) => {
      if (remove) selection.remove(...ids);
      else selection.add(...ids);
    },
    floorPoint: (p) => {
      floor.push(p.clone());
      renderPanels();
      if (floor.length === 3) void setFloor();
    },
  });
  adminHooks.framesRendered = () => stage.viewer.framesRendered;
  adminHooks.supervoxels = () => stage.supervoxels();
  adminHooks.selection = () => selection.values();
  adminHooks.screenOfPoint = (i) => stage.screenOfPoint(i);

  // -- data ------------------------------------------------------------------------------------
  const partOf = (): Int32Array | null => {
    const out = new Int32Array(labels.n_points).fill(-1);
    labels.parts.forEach((p, k) => {
      for (const i of p.points) out[i] = k;
    });
    return out;
  };
  const takenSupervoxels = (except: number | null): Set<number> => {
    const taken = new Set<number>();
    if (!labels.supervoxels) return taken;
    labels.parts.forEach((p) => {
      if (p.id === except) return;
      for (const i of p.points) {
        const s = labels.supervoxels![i];
        if (s !== undefined) taken.add(s);
      }
    });
    return taken;
  };
  const newSelection = (except: number | null, initial: readonly number[] = []): void => {
    selection = new SupervoxelSelection(adjacencyOf(labels.edges ?? []), takenSupervoxels(except));
    selection.set(initial);
    selection.subscribe(() => {
      restyle();
      renderSelection();
    });
  };
  const restyle = (): void => {
    stage.restyle({ supervoxels: colourBySupervoxel && labels.supervoxels !== null, partOf: partOf(), selected: new Set(selection.values()), planeBand: scene.plane ? PLANE_BAND_M : 0 });
  };

  const loadLabels = async (): Promise<void> => {
    labels = await api.labels(scene.id, lod);
  };
  const refresh = async (): Promise<void> => {
    detail = await api.object(objectId);
    scene = await api.scene(detail.scene_id);
    await loadLabels();
    newSelection(null);
    restyle();
    renderPanels();
    watchSegmentation();
  };

  const watchSegmentation = (): void => {
    window.clearTimeout(poll);
    const status = scene.segmentation.status;
    if (status !== "queued" && status !== "running") return;
    poll = window.setTimeout(async () => {
      if (disposed) return;
      try {
        const next = await api.scene(scene.id);
        const done = next.segmentation.status === "succeeded" && scene.segmentation.status !== "succeeded";
        scene = next;
        if (done) {
          await loadLabels();
          const ply = await api.scenePly(scene.id, lod);
          stage.setScene(ply, labels, { sensor: scene.plane?.sensor_position ?? null });
          newSelection(null);
          restyle();
        }
        renderPanels();
      } catch (error) {
        ctx.fail(error);
      }
      watchSegmentation();
    }, POLL_MS);
  };

  // -- actions ---------------------------------------------------------------------------------
  const act = async (what: () => Promise<unknown>, done?: string): Promise<void> => {
    try {
      await what();
      if (done) ctx.toast.show(done);
      await refresh();
    } catch (error) {
      ctx.toast.show(describe(error), 6000);
    }
  };
  const setFloor = async (): Promise<void> => {
    const [a, b, c] = floor as [THREE.Vector3, THREE.Vector3, THREE.Vector3];
    floor = [];
    stage.floorMode = false;
    const n = b.clone().sub(a).cross(c.clone().sub(a));
    if (n.lengthSq() < 1e-12) {
      ctx.toast.show("The three points lie on a line; pick three spread over the floor.");
      renderPanels();
      return;
    }
    n.normalize();
    if (n.z < 0) n.negate(); // keep today's up
    await act(async () => {
      await api.changePlane(scene.id, { mode: "set", coefficients: [n.x, n.y, n.z, -n.dot(a)] });
      await reloadCloud();
    }, "The floor is the plane of the three points; z is up.");
  };
  const reloadCloud = async (): Promise<void> => {
    const ply = await api.scenePly(scene.id, lod);
    scene = await api.scene(scene.id);
    await loadLabels();
    stage.setScene(ply, labels, { sensor: scene.plane?.sensor_position ?? null });
  };

  // -- panels ----------------------------------------------------------------------------------
  const selectionCount = h("span", { "data-testid": "selection-count" });
  const createLabel = h("input", { type: "text", list: "part-classes", "data-testid": "new-part-label", placeholder: "lever, knob, … or your own", "aria-label": "Label of the new part", maxlength: 100 });
  const createJoint = new JointEditor();
  const renderSelection = (): void => {
    selectionCount.textContent = `${selection.size} supervoxel${selection.size === 1 ? "" : "s"} selected`;
    side.querySelectorAll<HTMLButtonElement>("[data-needs-selection]").forEach((b) => (b.disabled = selection.size === 0));
  };

  const headerPanel = (): HTMLElement => {
    const fold = owner && !detail.fold_locked
      ? (() => {
          const select = h("select", { "data-testid": "object-fold", "aria-label": "Fold" }, h("option", { value: "" }, "none"), ...[1, 2, 3, 4, 5].map((f) => h("option", { value: f, selected: detail.fold === f }, `fold ${f}`)));
          if (detail.fold === null) (select.firstChild as HTMLOptionElement).selected = true;
          select.addEventListener("change", () => void act(() => api.setFold(detail.id, select.value ? Number(select.value) : null), "Fold changed."));
          return select;
        })()
      : h("span", { "data-testid": "object-fold", title: detail.fold_locked ? "Seeds crossed between this object and another of its fold: it stays there" : "" }, detail.fold === null ? "no fold" : `fold ${detail.fold}${detail.fold_locked ? " 🔒" : ""}`);
    return h(
      "section",
      { class: "panel" },
      h("div", { class: "object-head" }, h("h1", { "data-testid": "object-name" }, detail.name), detail.kind ? h("span", { class: "muted" }, detail.kind) : null, h("span", { class: "spacer" }), fold),
      h(
        "p",
        { class: "muted small" },
        `${formatNumber(scene.n_points)} points`,
        scene.dropped_points ? ` (${formatNumber(scene.dropped_points)} invalid dropped)` : "",
        scene.source_name ? ` from ${scene.source_name}` : " (imported)",
        scene.organized_shape ? `, an organized ${scene.organized_shape[0]}×${scene.organized_shape[1]} frame` : "",
      ),
    );
  };

  const planePanel = (): HTMLElement => {
    const hasParts = labels.parts.length > 0;
    const imported = scene.source_name === null;
    const reason = imported ? "Imported scenes are in the world frame already." : hasParts ? "Parts are picked: their frames hang on this plane." : "";
    const flip = h("button", { type: "button", class: "secondary", "data-testid": "plane-flip", disabled: imported || hasParts || !scene.plane, onclick: () => void act(async () => {
      await api.changePlane(scene.id, { mode: "flip" });
      await reloadCloud();
    }, "Flipped: up is now the other side of the plane.") }, "Flip up/down");
    const pick = h("button", { type: "button", class: "secondary", "data-testid": "plane-pick", "aria-pressed": stage.floorMode, disabled: imported || hasParts, onclick: () => {
      stage.floorMode = !stage.floorMode;
      floor = [];
      renderPanels();
    } }, stage.floorMode ? `Click floor point ${floor.length + 1} of 3…` : "Pick the floor (3 points)");
    const p = scene.plane;
    return panel(
      "Ground plane",
      p
        ? h("p", { class: "small", "data-testid": "plane-info" }, `Found by RANSAC: ${Math.round(p.inlier_share * 100)} % of the points lie on it (tinted); up chosen by ${p.orientation}. The world frame is z up, the plane at z = 0.`)
        : h("p", { class: "small muted", "data-testid": "plane-info" }, imported ? "Imported scene: already z up." : "No plane found; pick three floor points."),
      h("div", { class: "button-row" }, flip, pick),
      reason ? h("p", { class: "muted small" }, reason) : null,
    );
  };

  const segmentationPanel = (): HTMLElement => {
    const s = scene.segmentation;
    const kind = s.status === "succeeded" ? "ok" : s.status === "failed" ? "bad" : s.status === "none" ? "muted" : "warn";
    const toggle = h("input", { type: "checkbox", checked: colourBySupervoxel, "data-testid": "colour-supervoxels", disabled: labels.supervoxels === null });
    toggle.addEventListener("change", () => {
      colourBySupervoxel = toggle.checked;
      restyle();
    });
    return panel(
      "Supervoxels",
      h(
        "p",
        { class: "small" },
        badge(s.status === "none" ? "not segmented" : s.status, kind, "segmentation-status"),
        s.supervoxels ? ` ${formatNumber(s.supervoxels)} supervoxels` : "",
        s.status === "queued" ? " — waiting for the background worker" : "",
        s.error ? ` — ${s.error}` : "",
      ),
      h(
        "div",
        { class: "button-row" },
        h("button", { type: "button", class: "secondary", "data-testid": "segment", disabled: s.status === "queued" || s.status === "running", onclick: () => void act(() => api.segment(scene.id), "Segmentation queued.") }, s.status === "succeeded" ? "Segment again" : "Segment"),
        h("label", { class: "check-inline" }, toggle, " colour by supervoxel"),
      ),
    );
  };

  const partsPanel = (): HTMLElement => {
    const list = h(
      "div",
      { class: "part-list" },
      ...detail.part_list.map((p, k) =>
        h(
          "button",
          {
            type: "button",
            class: `part-row${p.id === selectedPart ? " selected" : ""}`,
            "data-testid": `part-row-${p.name}`,
            onclick: () => {
              selectedPart = selectedPart === p.id ? null : p.id;
              stage.showFrame(selectedPart === null ? null : p.frame);
              renderPanels();
            },
          },
          h("i", { class: `swatch swatch-${k % PART_COLOURS.length}`, "aria-hidden": "true" }),
          h("strong", {}, p.name),
          h("span", { class: "muted" }, p.label ?? "no label"),
          h("span", { class: "spacer" }),
          h("span", { class: "muted small" }, `${formatNumber(p.n_points)} pts · ${p.demonstrations} demos`),
        ),
      ),
    );
    const noSupervoxels = labels.supervoxels === null;
    const tools = h(
      "div",
      { class: "selection-tools" },
      selectionCount,
      h("div", { class: "button-row" },
        h("button", { type: "button", class: "secondary", "data-testid": "grow-selection", "data-needs-selection": "", onclick: () => selection.grow() }, "Grow by neighbours"),
        h("button", { type: "button", class: "secondary", "data-testid": "clear-selection", "data-needs-selection": "", onclick: () => selection.clear() }, "Clear"),
      ),
    );
    const create = h(
      "div",
      { class: "part-form" },
      h("label", { class: "field" }, h("span", { class: "field-label" }, "Label"), createLabel),
      createJoint.el,
      h("button", { type: "button", class: "primary", "data-testid": "create-part", "data-needs-selection": "", onclick: () => void act(async () => {
        const part = await api.createPart(detail.id, { supervoxels: selection.values(), label: createLabel.value.trim() || null, joint: createJoint.value() });
        selectedPart = part.id;
        createLabel.value = "";
        createJoint.set(null);
        stage.showFrame(part.frame);
      }, "Part created; its frame is drawn as axes.") }, "Create part from the selection"),
    );
    const chosen = detail.part_list.find((p) => p.id === selectedPart) ?? null;
    const children: (HTMLElement | null)[] = [
      detail.part_list.length ? list : h("p", { class: "muted small" }, "No parts yet."),
      noSupervoxels ? h("p", { class: "muted small" }, "Segment the scene to pick parts from its supervoxels.") : tools,
      chosen ? editPart(chosen) : noSupervoxels ? null : create,
      h("datalist", { id: "part-classes" }, ...classes.map((c) => h("option", { value: c }))),
    ];
    return panel("Parts", ...children);
  };

  const editPart = (part: PartPublic): HTMLElement => {
    const label = h("input", { type: "text", list: "part-classes", value: part.label ?? "", "data-testid": "edit-part-label", "aria-label": `Label of ${part.name}`, maxlength: 100 });
    const joint = new JointEditor(part.joint);
    const o = part.frame.origin.map((v) => v.toFixed(3)).join(", ");
    return h(
      "div",
      { class: "part-form", "data-testid": "part-editor" },
      h("p", { class: "small" }, h("strong", {}, part.name), ` — frame origin (${o}) m, x along the part's principal axis, z up; drawn as axes.`),
      h("label", { class: "field" }, h("span", { class: "field-label" }, "Label"), label),
      joint.el,
      h(
        "div",
        { class: "button-row" },
        h("button", { type: "button", class: "primary", "data-testid": "save-part", onclick: () => void act(() => api.updatePart(part.id, { label: label.value.trim() || null, joint: joint.value() }), `${part.name} saved.`) }, "Save"),
        h("button", { type: "button", class: "secondary", "data-testid": "repick-part", "data-needs-selection": "", disabled: part.demonstrations > 0, title: part.demonstrations ? "Demonstrations are trajectories in this part's frame" : "", onclick: () => void act(() => api.updatePart(part.id, { supervoxels: selection.values() }), `${part.name} now holds the selection.`) }, "Use the selection"),
        confirmButton("Delete", "Delete it?", () => void act(async () => {
          await api.deletePart(part.id);
          selectedPart = null;
          stage.showFrame(null);
        }, `${part.name} deleted.`), { "data-testid": "delete-part" }),
      ),
    );
  };

  const manualsPanel = (): HTMLElement => {
    let drafting = false;
    const box = h("div", { class: "manuals" });
    const render = (): void => {
      const cards = detail.manual_list.map((m, i) =>
        manualCard(m, detail.part_list, i, {
          save: async (draft) => {
            const saved = await api.saveManual(m.id, draft.toWrite());
            ctx.toast.show(saved.message, 5000);
            await refresh();
          },
          remove: () => act(async () => ctx.toast.show((await api.deleteManual(m.id)).message, 5000)),
        }),
      );
      if (drafting) {
        cards.push(
          manualCard(null, detail.part_list, detail.manual_list.length, {
            save: async (draft) => {
              const made = await api.createManual(detail.id, draft.toWrite());
              ctx.toast.show(`${made.name} created.`);
              await refresh();
            },
            remove: async () => undefined,
          }),
        );
      }
      box.replaceChildren(...cards);
    };
    render();
    const add = h("button", { type: "button", class: "secondary", "data-testid": "new-manual", disabled: detail.part_list.length === 0, onclick: () => {
      drafting = true;
      add.disabled = true;
      render();
    } }, "New manual");
    return panel("Manuals", box, detail.part_list.length ? add : h("p", { class: "muted small" }, "Pick a part first: each step names a part."));
  };

  const renderPanels = (): void => {
    side.replaceChildren(headerPanel(), planePanel(), segmentationPanel(), partsPanel(), manualsPanel());
    renderSelection();
  };

  const firstFrame = (): Promise<void> => nextFrame(stage.viewer);

  const ready = (async () => {
    const [d, partClasses] = await Promise.all([api.object(objectId), api.partClasses()]);
    detail = d;
    classes = partClasses.data;
    scene = await api.scene(detail.scene_id);
    lod = scene.levels_of_detail.length - 1; // the finest: every supervoxel has points to click
    const [ply] = await Promise.all([api.scenePly(scene.id, lod), loadLabels()]);
    if (disposed) return;
    stage.setScene(ply, labels, { sensor: scene.plane?.sensor_position ?? null });
    newSelection(null);
    restyle();
    renderPanels();
    watchSegmentation();
    loading.hidden = true;
    await firstFrame();
    view.shown();
  })();

  return {
    el,
    ready,
    dispose: () => {
      disposed = true;
      window.clearTimeout(poll);
      stage.dispose();
    },
  };
}

