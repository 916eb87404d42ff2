import { describe, expect, it } from "vitest";
import { ManualDraft } from "../src/model/manualDraft";
import { mayOpen, navFor } from "../src/model/roles";
import { SupervoxelSelection, adjacencyOf } from "../src/model/selection";
import { histogram, nextObjectName, sortRows } from "../src/model/tables";
import { hrefOf, parseRoute, sectionOf } from "../src/admin/router";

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
    expect(navFor("labeller").map((n) => n.route)).toEqual(["objects", "quality", "workers", "folds"]);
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
  });
});
