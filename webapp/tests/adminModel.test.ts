import { describe, expect, it } from "vitest";
import { ManualDraft } from "../src/model/manualDraft";
import { mayOpen, navFor } from "../src/model/roles";
import { SupervoxelSelection, adjacencyOf } from "../src/model/selection";
import { histogram, nextObjectName, sortRows } from "../src/model/tables";
import { hrefOf, parseRoute, routeOf, sectionOf } from "../src/admin/router";
import { absoluteUrl, externalQuestion } from "../src/admin/pages/study";

describe("SupervoxelSelection", () => {
  const graph = adjacencyOf([
    [0, 1],
    [1, 2],
    [2, 3],
    [3, 4],
    [1, 5],
  ]);

  it("adds, removes and grows by neighbours one ring at a time", () => {
    const s = new SupervoxelSelection(graph);
    expect(s.add(2)).toBe(1);
    expect(s.grow()).toBe(2);
    expect(s.values()).toEqual([1, 2, 3]);
    expect(s.grow()).toBe(3);
    expect(s.values()).toEqual([0, 1, 2, 3, 4, 5]);
    expect(s.grow()).toBe(0);
    expect(s.remove(5, 9)).toBe(1);
    expect(s.has(5)).toBe(false);
  });

  it("never picks what another part holds, and tells its listeners of changes only", () => {
    const s = new SupervoxelSelection(graph, new Set([3]));
    let calls = 0;
    s.subscribe(() => calls++);
    s.add(2);
    s.add(2);
    s.grow();
    expect(s.values()).toEqual([1, 2]);
    expect(calls).toBe(2);
    s.remove(7);
    expect(calls).toBe(2);
    s.set([4, 4, -1]);
    expect(s.values()).toEqual([4]);
    s.clear();
    expect(s.size).toBe(0);
  });

  it("builds adjacency both ways and ignores self-loops and short rows", () => {
    const g = adjacencyOf([[0, 1], [2, 2], [3]]);
    expect(g.get(0)).toEqual([1]);
    expect(g.get(1)).toEqual([0]);
    expect(g.has(2)).toBe(false);
  });
});

describe("ManualDraft", () => {
  it("adds, reorders, edits and removes steps, and knows when it changed", () => {
    const d = new ManualDraft([{ partId: 1, instruction: "Lift the lid" }]);
    expect(d.dirty).toBe(false);
    const i = d.add(2, "Press the button");
    expect(d.move(i, -1)).toBe(0);
    expect(d.move(0, -1)).toBe(0);
    d.edit(1, { instruction: "  Close the lid  " });
    expect(d.toWrite()).toEqual({
      steps: [
        { part_id: 2, instruction: "Press the button" },
        { part_id: 1, instruction: "Close the lid" },
      ],
    });
    expect(d.dirty).toBe(true);
    d.remove(0);
    expect(d.steps.map((s) => s.partId)).toEqual([1]);
    expect(() => d.remove(3)).toThrow(/no step 3/);
  });

  it("says what keeps it from being saved", () => {
    const d = new ManualDraft();
    expect(d.problem()).toMatch(/at least one step/);
    d.add(4);
    expect(d.problem()).toBe("Step 1 has no instruction.");
    d.edit(0, { instruction: "Turn the knob" });
    expect(d.problem()).toBeNull();
  });
});

describe("tables", () => {
  const rows = [
    { n: "obj10", v: 3 },
    { n: "obj2", v: null },
    { n: "obj1", v: 7 },
    { n: "obj3", v: 3 },
  ];

  it("sorts numbers and names naturally, empty values last either way, stable", () => {
    expect(sortRows(rows, (r) => r.v, "asc").map((r) => r.n)).toEqual(["obj10", "obj3", "obj1", "obj2"]);
    expect(sortRows(rows, (r) => r.v, "desc").map((r) => r.n)).toEqual(["obj1", "obj10", "obj3", "obj2"]);
    expect(sortRows(rows, (r) => r.n, "asc").map((r) => r.n)).toEqual(["obj1", "obj2", "obj3", "obj10"]);
  });

  it("bins values from zero, the last bin taking the rest", () => {
    expect(histogram([0, 1.9, 2, 5, 7.5, Number.NaN, -1], 2)).toEqual({ edges: [0, 2, 4, 6, 8], counts: [2, 1, 1, 1] });
    expect(histogram([100], 2, 3).counts).toEqual([0, 0, 1]);
    expect(histogram([], 1)).toEqual({ edges: [0, 1], counts: [0] });
    expect(() => histogram([1], 0)).toThrow(/positive/);
  });

  it("suggests the next object name", () => {
    expect(nextObjectName(["obj001", "obj122", "kettle", "obj7"])).toBe("obj123");
    expect(nextObjectName([])).toBe("obj001");
  });
});

describe("roles and routes", () => {
  it("shows a labeller no owner pages", () => {
    expect(navFor("labeller").map((n) => n.route)).toEqual(["objects", "quality", "workers", "folds", "jobs", "models"]);
    expect(navFor("owner").map((n) => n.route)).toContain("api-keys");
    expect(mayOpen("labeller", "api-keys")).toBe(false);
    expect(mayOpen("labeller", "jobs")).toBe(true);
    expect(navFor("owner").map((n) => n.route)).toContain("accounts");
    expect(mayOpen("labeller", "export")).toBe(false);
    expect(mayOpen("labeller", "objects")).toBe(true);
  });

  it("parses and writes hash routes", () => {
    expect(parseRoute("")).toEqual({ page: "objects" });
    expect(parseRoute("#/objects/12")).toEqual({ page: "object", id: 12 });
    expect(parseRoute("#/quality/tasks/5")).toEqual({ page: "task", id: 5 });
    expect(parseRoute("#/objects/0")).toBeNull();
    expect(parseRoute("#/objects/12/x")).toBeNull();
    expect(parseRoute("#/nowhere")).toBeNull();
    expect(hrefOf({ page: "task", id: 5 })).toBe("#/quality/tasks/5");
    expect(sectionOf({ page: "object", id: 1 })).toBe("objects");
    expect(parseRoute("#/studies")).toEqual({ page: "studies" });
    expect(parseRoute("#/studies/3")).toEqual({ page: "study", id: 3 });
    expect(parseRoute("#/expert/9")).toEqual({ page: "expert", id: 9 });
    expect(hrefOf({ page: "study", id: 3 })).toBe("#/studies/3");
    expect(sectionOf({ page: "expert", id: 9 })).toBe("quality"); // labellers may record one
    expect(sectionOf({ page: "study", id: 3 })).toBe("studies");
    expect(mayOpen("labeller", "studies")).toBe(false);
    expect(mayOpen("labeller", sectionOf({ page: "expert", id: 9 }))).toBe(true);
  });

  it("routes jobs, models and API keys, and sends unknown addresses to not found", () => {
    expect(parseRoute("#/jobs")).toEqual({ page: "jobs" });
    expect(parseRoute("#/jobs/4")).toEqual({ page: "job", id: 4 });
    expect(parseRoute("#/models")).toEqual({ page: "models" });
    expect(parseRoute("#/models/2")).toEqual({ page: "model", id: 2 });
    expect(parseRoute("#/api-keys")).toEqual({ page: "api-keys" });
    expect(parseRoute("#/jobs/0")).toBeNull();
    expect(parseRoute("#/models/2/x")).toBeNull();
    expect(hrefOf({ page: "job", id: 4 })).toBe("#/jobs/4");
    expect(hrefOf({ page: "model", id: 2 })).toBe("#/models/2");
    expect(sectionOf({ page: "job", id: 4 })).toBe("jobs");
    expect(sectionOf({ page: "model", id: 2 })).toBe("models");
    expect(routeOf("#/jobs/7")).toEqual({ page: "job", id: 7 });
    expect(routeOf("")).toEqual({ page: "objects" });
    for (const hash of ["#/nowhere", "#/jobs/abc", "#/api-keys/3", "#/objects/1/2"]) {
      const route = routeOf(hash);
      expect(route).toEqual({ page: "not-found", hash });
      expect(hrefOf(route)).toBe(hash);
      expect(mayOpen("labeller", sectionOf(route))).toBe(true); // no page: nothing to refuse
    }
  });
});

describe("study links", () => {
  it("puts the platform's address before a link and writes MTurk's ExternalQuestion", () => {
    const url = absoluteUrl({ url: "/?link=tok12345678" }, "https://robo.example.org");
    expect(url).toBe("https://robo.example.org/?link=tok12345678");
    const xml = externalQuestion("https://robo.example.org/?link=t&x=<1>");
    expect(xml).toContain("<ExternalURL>https://robo.example.org/?link=t&amp;x=&lt;1></ExternalURL>");
    expect(xml).toContain("<FrameHeight>800</FrameHeight>");
  });
});

import { labelColours } from "../src/view/labelCloud";
import { distanceColour, supervoxelColour } from "../src/view/palette";

describe("label colours", () => {
  const base = new Uint8Array([10, 20, 30, 40, 50, 60, 70, 80, 90]);
  const z = new Float32Array([0.3, 0.002, 0.5]);
  const labels = new Int32Array([4, 5, -1]);

  it("draws the selection white over parts over the plane band over the base", () => {
    const partOf = new Int32Array([0, -1, -1]);
    const c = labelColours(base, z, labels, { supervoxels: false, partOf, selected: new Set([5]), planeBand: 0 });
    expect([...c.slice(0, 3)]).toEqual([0x38, 0xbd, 0xf8]); // the first part's colour
    expect([...c.slice(3, 6)]).toEqual([255, 255, 255]);
    expect([...c.slice(6, 9)]).toEqual([70, 80, 90]);
    const tinted = labelColours(base, z, labels, { supervoxels: false, partOf: null, selected: new Set(), planeBand: 0.01 });
    expect([...tinted.slice(3, 6)]).toEqual([52, 85, 130]); // half-way to the plane tint
  });

  it("gives each supervoxel a stable colour of its own", () => {
    const c = labelColours(base, z, labels, { supervoxels: true, partOf: null, selected: new Set(), planeBand: 0 });
    expect([...c.slice(0, 3)]).toEqual(supervoxelColour(4));
    expect(supervoxelColour(4)).not.toEqual(supervoxelColour(5));
    expect([...c.slice(6, 9)]).toEqual([70, 80, 90]); // no supervoxel: the scan's colour
  });

  it("colours DTW-MT green to red through yellow at 10", () => {
    const rgb = (hex: number): number[] => [(hex >> 16) & 255, (hex >> 8) & 255, hex & 255];
    const [r0, g0] = rgb(distanceColour(0));
    const [r10, g10] = rgb(distanceColour(10));
    const [r20, g20] = rgb(distanceColour(20));
    expect(g0! > 3 * r0!).toBe(true);
    expect(Math.abs(r10! - g10!)).toBeLessThan(8);
    expect(r20! > 3 * g20!).toBe(true);
    expect(distanceColour(30)).toBe(distanceColour(20));
  });
});
