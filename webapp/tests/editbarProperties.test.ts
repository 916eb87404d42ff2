/**
 * Properties of the edit bar's model over random edit sequences (seeded, so a failure
 * names its sequence): the timeline holds still under the worker.
 */
import { describe, expect, it } from "vitest";
import { EditBarModel, type Limits } from "../src/model/editbar";
import { GRIPPERS, type Quat, type Vec3, type Waypoint } from "../src/model/trajectory";
import { keyTime, minimumGap } from "../src/model/timeline";
import { seeded } from "./seeded";

const LIMITS: Limits = { maxWaypoints: 8, workspaceHalfExtentM: 0.5 };
const SEQUENCES = 200;
// Each sequence computes its timeline after every step: some seconds in all.
const TIMEOUT_MS = 60_000;
const STEPS = 40;

/** A unit quaternion (seeds need one; setPose normalises whatever it gets). */
function randomQuat(r: () => number): Quat {
  const q: Quat = [r() - 0.5, r() - 0.5, r() - 0.5, r() - 0.5];
  const n = Math.hypot(...q);
  return n < 1e-3 ? [0, 0, 0, 1] : (q.map((v) => v / n) as Quat);
}

function seedOf(r: () => number): Waypoint[] {
  const n = 2 + Math.floor(r() * 4);
  return Array.from({ length: n }, () => ({
    gripper: GRIPPERS[Math.floor(r() * 3)]!,
    translation: [r() * 0.4 - 0.2, r() * 0.4 - 0.2, r() * 0.4 - 0.2] as Vec3,
    rotation: randomQuat(r),
  }));
}

type Kind = "select" | "playhead" | "insert" | "remove" | "gripper" | "cycle" | "pose" | "gesture" | "undo" | "redo" | "reset";
const KINDS: Kind[] = ["select", "playhead", "insert", "remove", "gripper", "cycle", "pose", "pose", "gesture", "undo", "redo", "reset"];
/** Edits of one waypoint: they must leave the selection and the playhead where they were. */
const IN_PLACE = new Set<Kind>(["gripper", "cycle", "pose", "gesture"]);

function step(m: EditBarModel, r: () => number, kind: Kind): void {
  const n = m.waypoints.length;
  const pick = (): number => Math.floor(r() * n);
  const far = (): Vec3 => [r() * 1.6 - 0.8, r() * 1.6 - 0.8, r() * 1.6 - 0.8]; // beyond ±0.5 at times
  switch (kind) {
    case "select":
      m.select(r() < 0.2 ? null : pick());
      break;
    case "playhead":
      m.setPlayhead(r() < 0.3 ? keyTime(pick(), n) : r());
      break;
    case "insert":
      if (m.canAdd) m.insertAt(Math.floor(r() * (n - 1)), r());
      break;
    case "remove": {
      const i = pick();
      if (m.canRemove(i)) m.remove(i);
      break;
    }
    case "gripper":
      m.setGripper(pick(), GRIPPERS[Math.floor(r() * 3)]!);
      break;
    case "cycle":
      m.cycleGripper(pick());
      break;
    case "pose":
      m.setPose(pick(), far(), randomQuat(r));
      break;
    case "gesture": {
      const i = m.selected ?? pick();
      m.beginGesture();
      for (let k = 0; k < 5; k++) m.setPose(i, far(), randomQuat(r));
      m.endGesture();
      break;
    }
    case "undo":
      m.undo();
      break;
    case "redo":
      m.redo();
      break;
    case "reset":
      m.reset();
      break;
  }
}

function checkTimeline(m: EditBarModel, where: string): void {
  const n = m.waypoints.length;
  if (m.selected !== null) expect(m.playhead, `${where}: the selected waypoint is under the playhead`).toBe(keyTime(m.selected, n));
  const keys = m.timeline().filter((s) => s.key !== null);
  expect(keys.map((s) => s.key), where).toEqual([...Array(n).keys()]);
  keys.forEach((s, i) => expect(s.time, where).toBe(keyTime(i, n)));
  for (let i = 1; i < keys.length; i++) {
    expect(keys[i]!.time - keys[i - 1]!.time, `${where}: markers ${i} and ${i + 1} apart`).toBeGreaterThanOrEqual(minimumGap(LIMITS.maxWaypoints) - 1e-12);
  }
  const stats = m.stats();
  expect(Object.values(stats).every((v) => Number.isInteger(v) && v >= 0), where).toBe(true);
}

describe("EditBarModel under random edit sequences", () => {
  it("keeps the selected waypoint under the playhead and the markers apart; edits move neither", () => {
    for (let seq = 0; seq < SEQUENCES; seq++) {
      const r = seeded(seq + 1);
      const m = new EditBarModel(seedOf(r), LIMITS);
      for (let k = 0; k < STEPS; k++) {
        const kind = KINDS[Math.floor(r() * KINDS.length)]!;
        const before = { selected: m.selected, playhead: m.playhead };
        step(m, r, kind);
        const where = `sequence ${seq + 1}, step ${k + 1} (${kind})`;
        checkTimeline(m, where);
        if (IN_PLACE.has(kind)) expect({ selected: m.selected, playhead: m.playhead }, where).toEqual(before);
      }
    }
  }, TIMEOUT_MS);

  it("counts only the edits in effect: undoing them all gives the seed and zero counts, redoing gives them back", () => {
    for (let seq = 0; seq < SEQUENCES; seq++) {
      const r = seeded(10_000 + seq);
      const seed = seedOf(r);
      const m = new EditBarModel(seed, LIMITS);
      for (let k = 0; k < STEPS; k++) step(m, r, KINDS[Math.floor(r() * KINDS.length)]!);
      const edited = m.waypoints;
      const stats = m.stats();
      let undone = 0;
      while (m.undo()) undone += 1;
      expect(m.waypoints, `sequence ${seq + 1}`).toEqual(m.seeded);
      expect(m.stats(), `sequence ${seq + 1}`).toEqual({ edit_count: 0, waypoints_added: 0, waypoints_removed: 0 });
      for (let k = 0; k < undone; k++) m.redo();
      expect(m.waypoints, `sequence ${seq + 1}`).toEqual(edited);
      expect(m.stats(), `sequence ${seq + 1}`).toEqual(stats);
      if (m.unchanged && !m.canUndo) expect(stats.edit_count).toBe(0);
    }
  }, TIMEOUT_MS);
});
