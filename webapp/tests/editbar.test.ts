import { describe, expect, it, vi } from "vitest";
import { DRAFT_HISTORY, EditBarModel, EditError, limitsFromPayload, parseDraft, type Limits } from "../src/model/editbar";
import { smooth } from "../src/model/interpolation";
import { timeline } from "../src/model/timeline";
import { angleBetween, fromAxisAngle } from "../src/model/rotations";
import type { Gripper, Quat, Vec3, Waypoint } from "../src/model/trajectory";

const LIMITS: Limits = { maxWaypoints: 6, workspaceHalfExtentM: 0.5 };
const I: Quat = [0, 0, 0, 1];
const wp = (gripper: Gripper, x: number, y = 0, z = 0, rotation: Quat = I): Waypoint => ({
  gripper,
  translation: [x, y, z],
  rotation,
});
const seed = (): Waypoint[] => [wp("open", 0), wp("open", 0.1), wp("closed", 0.1), wp("closed", 0.1, 0.1)];
const xs = (m: EditBarModel) => m.waypoints.map((w) => w.translation[0]);
const grippers = (m: EditBarModel) => m.waypoints.map((w) => w.gripper);

describe("EditBarModel: construction", () => {
  it("starts from the seed with nothing selected and nothing to undo", () => {
    const m = new EditBarModel(seed(), LIMITS);
    expect(m.waypoints).toEqual(seed());
    expect(m.selected).toBeNull();
    expect(m.playhead).toBe(0);
    expect(m.canUndo).toBe(false);
    expect(m.canRedo).toBe(false);
    expect(m.stats()).toEqual({ edit_count: 0, waypoints_added: 0, waypoints_removed: 0 });
  });

  it("refuses an empty or invalid seed and bad limits", () => {
    expect(() => new EditBarModel([], LIMITS)).toThrow(EditError);
    expect(() => new EditBarModel([wp("open", 0, 0, 0, [0, 0, 0, 3])], LIMITS)).toThrow(/norm 3.0000/);
    expect(() => new EditBarModel(seed(), { maxWaypoints: 0, workspaceHalfExtentM: 1 })).toThrow(/maxWaypoints/);
    expect(() => new EditBarModel(seed(), { maxWaypoints: 5, workspaceHalfExtentM: -1 })).toThrow(/workspaceHalfExtentM/);
  });

  it("clamps a seed outside the workspace and snapshots are frozen", () => {
    const m = new EditBarModel([wp("open", 2, -3, 0.1)], LIMITS);
    expect(m.waypoints[0]!.translation).toEqual([0.5, -0.5, 0.1]);
    expect(() => {
      (m.waypoints[0]!.translation as number[])[0] = 9;
    }).toThrow(TypeError);
  });

  it("maps the payload's limits", () => {
    expect(limitsFromPayload({ max_waypoints: 40, workspace_half_extent_m: 1.5 })).toEqual({
      maxWaypoints: 40,
      workspaceHalfExtentM: 1.5,
    });
  });
});

describe("EditBarModel: add", () => {
  it("inserts the interpolated pose of the segment, selects it, keeps the smooth path", () => {
    const r = fromAxisAngle([0, 0, 1], Math.PI / 2);
    const m = new EditBarModel([wp("open", 0), wp("open", 0.2, 0, 0, r)], LIMITS);
    const sample = m.timeline().find((s) => s.key === null && s.u === 0.5)!;
    const i = m.insertAt(sample.segment, sample.u);
    expect(i).toBe(1);
    expect(m.selected).toBe(1);
    expect(m.waypoints).toHaveLength(3);
    expect(m.waypoints[1]!.translation[0]).toBeCloseTo(0.1, 12);
    expect(angleBetween(m.waypoints[1]!.rotation, sample.waypoint.rotation)).toBeLessThan(1e-7);
    expect(m.stats()).toEqual({ edit_count: 1, waypoints_added: 1, waypoints_removed: 0 });
    // the path is the same: the new key lies on it
    const before = smooth([wp("open", 0), wp("open", 0.2, 0, 0, r)]).map((w) => w.translation[0]);
    const after = smooth(m.waypoints).map((w) => w.translation[0]);
    expect(after.every((x) => before.some((y) => Math.abs(x - y) < 1e-12))).toBe(true);
  });

  it("gives the new waypoint the state the move is made in (the next key's)", () => {
    const m = new EditBarModel([wp("open", 0), wp("closed", 0.1)], LIMITS);
    const i = m.insertAt(0, 0.5);
    expect(grippers(m)).toEqual(["open", "closed", "closed"]);
    expect(m.waypoints[i]!.translation[0]).toBeCloseTo(0.05, 12);
    // and the same smooth trajectory as before, up to where the samples fall
    expect(smooth(m.waypoints).map((w) => w.gripper)).toEqual(smooth([wp("open", 0), wp("closed", 0.1)]).map((w) => w.gripper));
  });

  it("refuses a segment that does not exist, a fraction outside 0..1 and the waypoint limit", () => {
    const m = new EditBarModel(seed(), LIMITS);
    expect(() => m.insertAt(3, 0.5)).toThrow(/no segment 3/);
    expect(() => m.insertAt(-1, 0.5)).toThrow(EditError);
    expect(() => m.insertAt(0.5, 0.5)).toThrow(EditError);
    expect(() => m.insertAt(0, 1.5)).toThrow(/fraction 0..1/);
    m.insertAt(0, 0.5);
    m.insertAt(0, 0.5);
    expect(m.waypoints).toHaveLength(6);
    expect(() => m.insertAt(0, 0.5)).toThrow(/at most 6 waypoints/);
    expect(m.waypoints).toHaveLength(6);
    expect(m.stats().waypoints_added).toBe(2);
  });
});

describe("EditBarModel: remove", () => {
  it("removes the waypoint and moves the selection to its neighbour", () => {
    const m = new EditBarModel(seed(), LIMITS);
    m.select(2);
    m.remove(2);
    expect(grippers(m)).toEqual(["open", "open", "closed"]);
    expect(m.selected).toBe(1);
    m.select(2);
    m.remove(0);
    expect(m.selected).toBe(1); // the same waypoint, one place earlier
    expect(m.stats()).toEqual({ edit_count: 2, waypoints_added: 0, waypoints_removed: 2 });
  });

  it("keeps at least two waypoints, with a clear message", () => {
    const m = new EditBarModel([wp("open", 0), wp("open", 0.1), wp("open", 0.2)], LIMITS);
    m.remove(2);
    expect(() => m.remove(0)).toThrow(EditError);
    expect(() => m.remove(0)).toThrow(/at least 2 waypoints/);
    expect(m.waypoints).toHaveLength(2);
    expect(m.stats().waypoints_removed).toBe(1);
  });

  it("refuses an index that does not exist", () => {
    const m = new EditBarModel(seed(), LIMITS);
    expect(() => m.remove(4)).toThrow(/no waypoint 5: there are 4/);
    expect(() => m.select(7)).toThrow(EditError);
    expect(() => m.cycleGripper(-1)).toThrow(EditError);
  });
});

describe("EditBarModel: gripper and pose", () => {
  it("cycles open -> closed -> holding -> open: every state is reachable", () => {
    const m = new EditBarModel([wp("open", 0), wp("closed", 0), wp("holding", 0)], LIMITS);
    expect(m.cycleGripper(0)).toBe("closed");
    expect(m.cycleGripper(1)).toBe("holding");
    expect(m.cycleGripper(2)).toBe("open");
    expect(grippers(m)).toEqual(["closed", "holding", "open"]);
    m.cycleGripper(0);
    m.cycleGripper(0);
    expect(grippers(m)).toEqual(["open", "holding", "open"]);
    expect(m.stats().edit_count).toBe(5);
  });

  it("sets any state directly; the same state is no edit", () => {
    const m = new EditBarModel(seed(), LIMITS);
    m.setGripper(2, "holding");
    m.setGripper(2, "holding");
    expect(grippers(m)).toEqual(["open", "open", "holding", "closed"]);
    expect(m.stats().edit_count).toBe(1);
    expect(() => m.setGripper(0, "loose" as Gripper)).toThrow(/unknown gripper state/);
  });

  it("normalises the rotation and clamps the translation to the workspace", () => {
    const m = new EditBarModel(seed(), LIMITS);
    expect(m.setPose(1, [0.7, -0.9, 0.2], [0, 0, 2, 2])).toEqual({ clamped: ["x", "y"] });
    expect(m.waypoints[1]!.translation).toEqual([0.5, -0.5, 0.2]);
    // pushed against the limit again: nothing changes, and it still says why
    expect(m.setPose(1, [0.9, -0.5, 0.2], [0, 0, 2, 2])).toEqual({ clamped: ["x"] });
    expect(m.stats().edit_count).toBe(1);
    const q = m.waypoints[1]!.rotation;
    expect(q[2]).toBeCloseTo(Math.SQRT1_2, 15);
    expect(q[3]).toBeCloseTo(Math.SQRT1_2, 15);
    expect(m.setPose(1, [0.1, 0, 0], I)).toEqual({ clamped: [] });
  });

  it("refuses non-finite numbers and a zero quaternion, changing nothing", () => {
    const m = new EditBarModel(seed(), LIMITS);
    expect(() => m.setPose(0, [Number.NaN, 0, 0], I)).toThrow(/finite/);
    expect(() => m.setPose(0, [0, 0, 0], [0, 0, 0, 0])).toThrow(/zero quaternion/);
    expect(() => m.setPose(0, [0, 0, 0], [0, 0, Infinity, 1])).toThrow(EditError);
    expect(m.waypoints).toEqual(seed());
    expect(m.canUndo).toBe(false);
  });

  it("makes no undo step for a pose that does not change", () => {
    const m = new EditBarModel(seed(), LIMITS);
    m.setPose(0, [0, 0, 0], [0, 0, 0, 1]);
    expect(m.canUndo).toBe(false);
    expect(m.stats().edit_count).toBe(0);
  });
});

describe("EditBarModel: undo and redo", () => {
  it("undoes and redoes each kind of edit", () => {
    const m = new EditBarModel(seed(), LIMITS);
    m.insertAt(0, 0.5);
    m.cycleGripper(0);
    m.setPose(4, [0.2, 0.2, 0.2], I);
    m.remove(1);
    const edited = m.waypoints;
    for (let k = 0; k < 4; k++) expect(m.undo()).toBe(true);
    expect(m.waypoints).toEqual(seed());
    expect(m.undo()).toBe(false);
    for (let k = 0; k < 4; k++) expect(m.redo()).toBe(true);
    expect(m.redo()).toBe(false);
    expect(m.waypoints).toEqual(edited);
  });

  it("restores the selection with the trajectory", () => {
    const m = new EditBarModel(seed(), LIMITS);
    m.select(3);
    const i = m.insertAt(0, 0.5);
    expect(m.selected).toBe(i);
    m.undo();
    expect(m.selected).toBe(3);
    m.redo();
    expect(m.selected).toBe(1);
  });

  it("clears redo on a new edit", () => {
    const m = new EditBarModel(seed(), LIMITS);
    m.cycleGripper(0);
    m.undo();
    expect(m.canRedo).toBe(true);
    m.cycleGripper(1);
    expect(m.canRedo).toBe(false);
    expect(m.redo()).toBe(false);
    expect(grippers(m)).toEqual(["open", "closed", "closed", "closed"]);
  });

  it("coalesces a gesture into one undo step and one edit", () => {
    const m = new EditBarModel(seed(), LIMITS);
    m.beginGesture();
    for (let k = 1; k <= 20; k++) m.setPose(1, [0.1 + k * 0.01, 0, 0], I);
    m.beginGesture(); // nested: still the same gesture
    m.setPose(1, [0.4, 0, 0], I);
    m.endGesture();
    expect(m.inGesture).toBe(true);
    m.endGesture();
    expect(m.inGesture).toBe(false);
    expect(xs(m)[1]).toBe(0.4);
    expect(m.stats().edit_count).toBe(1);
    expect(m.undo()).toBe(true);
    expect(m.waypoints).toEqual(seed());
    expect(m.canUndo).toBe(false);
    expect(m.redo()).toBe(true);
    expect(xs(m)[1]).toBe(0.4);
  });

  it("makes no undo step for a gesture that changed nothing; refuses an unmatched end", () => {
    const m = new EditBarModel(seed(), LIMITS);
    m.beginGesture();
    m.setPose(1, [0.3, 0, 0], I);
    m.setPose(1, [0.1, 0, 0], I); // back where it was
    m.endGesture();
    expect(m.canUndo).toBe(false);
    expect(m.stats().edit_count).toBe(0);
    expect(() => m.endGesture()).toThrow(/without beginGesture/);
  });

  it("undo during a gesture ends it first, then undoes it", () => {
    const m = new EditBarModel(seed(), LIMITS);
    m.cycleGripper(0);
    m.beginGesture();
    m.setPose(1, [0.3, 0, 0], I);
    expect(m.canUndo).toBe(true);
    expect(m.canRedo).toBe(false);
    expect(m.undo()).toBe(true);
    expect(m.inGesture).toBe(false);
    expect(xs(m)[1]).toBe(0.1);
    expect(m.waypoints[0]!.gripper).toBe("closed");
  });

  it("reset goes back to the seed as one undoable edit, counting nothing", () => {
    const m = new EditBarModel(seed(), LIMITS);
    m.remove(0);
    m.remove(0);
    m.select(0);
    m.reset();
    expect(m.waypoints).toEqual(seed());
    expect(m.unchanged).toBe(true);
    expect(m.selected).toBeNull();
    expect(m.stats()).toEqual({ edit_count: 0, waypoints_added: 0, waypoints_removed: 0 });
    expect(m.undo()).toBe(true);
    expect(m.waypoints).toHaveLength(2);
    expect(m.stats()).toEqual({ edit_count: 2, waypoints_added: 0, waypoints_removed: 2 });
    m.redo();
    m.reset(); // already the seed: no edit
    expect(m.canRedo).toBe(false);
  });

  it("counts the edits that made the trajectory: an undone edit no longer counts", () => {
    const m = new EditBarModel(seed(), LIMITS);
    m.insertAt(1, 0.5);
    expect(m.stats()).toEqual({ edit_count: 1, waypoints_added: 1, waypoints_removed: 0 });
    m.undo();
    expect(m.stats()).toEqual({ edit_count: 0, waypoints_added: 0, waypoints_removed: 0 });
    m.redo();
    expect(m.stats()).toEqual({ edit_count: 1, waypoints_added: 1, waypoints_removed: 0 });
    m.undo();
    m.cycleGripper(0);
    m.cycleGripper(0);
    m.cycleGripper(0); // back to open: three edits, the trajectory as seeded
    expect(m.stats().edit_count).toBe(3);
    expect(m.unchanged).toBe(true);
    for (let k = 0; k < 3; k++) m.undo();
    expect(m.stats()).toEqual({ edit_count: 0, waypoints_added: 0, waypoints_removed: 0 });
    m.select(2);
    m.setPlayhead(0.1);
    expect(m.stats().edit_count).toBe(0); // selecting and scrubbing are no edits
  });
});

describe("EditBarModel: selection, playhead, listeners", () => {
  it("notifies after every change, not after a no-op, and unsubscribes", () => {
    const m = new EditBarModel(seed(), LIMITS);
    const listener = vi.fn(() => {
      // listeners see the new state
      expect(m.revision).toBeGreaterThan(0);
    });
    const off = m.subscribe(listener);
    m.select(1);
    m.select(1);
    m.setPlayhead(0.5);
    m.setPlayhead(0.5);
    m.cycleGripper(1);
    m.undo();
    expect(listener).toHaveBeenCalledTimes(4);
    off();
    m.select(null);
    expect(listener).toHaveBeenCalledTimes(4);
  });

  it("clamps the playhead, refuses NaN, and keeps it out of undo", () => {
    const m = new EditBarModel(seed(), LIMITS);
    m.setPlayhead(3);
    expect(m.playhead).toBe(1);
    m.setPlayhead(-1);
    expect(m.playhead).toBe(0);
    expect(() => m.setPlayhead(Number.NaN)).toThrow(EditError);
    expect(m.canUndo).toBe(false);
    m.setPlayhead(0.25);
    expect(m.poseAt().translation).toEqual(m.poseAt(0.25).translation);
  });

  it("memoises the timeline per revision", () => {
    const m = new EditBarModel(seed(), LIMITS);
    const t = m.timeline();
    expect(m.timeline()).toBe(t);
    expect(t).toEqual(timeline(seed()));
    m.cycleGripper(0);
    expect(m.timeline()).not.toBe(t);
  });
});

describe("EditBarModel: drafts and the submission body", () => {
  it("round-trips through a draft, undo history included", () => {
    const m = new EditBarModel(seed(), LIMITS);
    m.insertAt(0, 0.5);
    m.cycleGripper(3);
    m.undo();
    m.select(1);
    const draft = JSON.parse(JSON.stringify(m.toDraft()));
    const back = EditBarModel.fromDraft(draft, LIMITS);
    expect(back.waypoints).toEqual(m.waypoints);
    expect(back.stats()).toEqual(m.stats());
    expect(back.selected).toBe(1);
    expect(back.playhead).toBe(m.playhead);
    expect(back.redo()).toBe(true);
    expect(back.waypoints[3]!.gripper).toBe("holding");
    expect(back.stats()).toEqual({ edit_count: 2, waypoints_added: 1, waypoints_removed: 0 });
    expect(back.undo() && back.undo()).toBe(true);
    expect(back.waypoints).toEqual(seed());
    expect(back.stats()).toEqual({ edit_count: 0, waypoints_added: 0, waypoints_removed: 0 });
    back.remove(0);
    back.reset();
    expect(back.waypoints).toEqual(seed());
  });

  it("keeps at most DRAFT_HISTORY undo steps in a draft", () => {
    const m = new EditBarModel(seed(), LIMITS);
    for (let k = 0; k < DRAFT_HISTORY + 10; k++) m.cycleGripper(0);
    expect(m.toDraft().undo).toHaveLength(DRAFT_HISTORY);
  });

  it("refuses a broken draft with an EditError; parseDraft gives null", () => {
    const good = new EditBarModel(seed(), LIMITS).toDraft();
    const broken = [
      { ...good, version: 2 },
      { ...good, waypoints: [] },
      { ...good, stats: { ...good.stats, edit_count: -1 } },
      { ...good, undo: [[wp("open", 0, 0, 0, [0, 0, 0, 0])]] },
      { ...good, waypoints: [null] },
      { ...good, seed: "not a list" },
      { ...good, undo: [seed()], undoStats: [{ edit_count: 1.5, waypoints_added: 0, waypoints_removed: 0 }] },
    ];
    for (const d of broken) {
      expect(() => EditBarModel.fromDraft(d as never, LIMITS)).toThrow(EditError);
      expect(parseDraft(d, LIMITS)).toBeNull();
    }
    expect(parseDraft(null, LIMITS)).toBeNull();
    expect(parseDraft({ ...good, startedAt: 5 }, LIMITS)?.startedAt).toBe(5);
  });

  it("reads a draft without per-step counters (written before them)", () => {
    const m = new EditBarModel(seed(), LIMITS);
    m.cycleGripper(0);
    m.cycleGripper(1);
    const { undoStats: _u, redoStats: _r, ...old } = JSON.parse(JSON.stringify(m.toDraft()));
    const back = EditBarModel.fromDraft(old, LIMITS);
    expect(back.stats().edit_count).toBe(2);
    back.undo();
    expect(back.stats().edit_count).toBe(2); // the current counters for each older step
  });

  it("builds the demonstration body", () => {
    const m = new EditBarModel(seed(), LIMITS);
    m.remove(3);
    const body = m.demonstration("key-12345678", 42.5);
    expect(body).toEqual({
      idempotency_key: "key-12345678",
      waypoints: seed().slice(0, 3),
      stats: { duration_s: 42.5, edit_count: 1, waypoints_added: 0, waypoints_removed: 1 },
    });
    expect(m.demonstration("key-12345678", 1, ["far_from_part"]).overridden_warnings).toEqual(["far_from_part"]);
    (body.waypoints[0]!.translation as Vec3)[0] = 7; // a copy: the model is untouched
    expect(m.waypoints[0]!.translation[0]).toBe(0);
  });
});
