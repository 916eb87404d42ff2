import { describe, expect, it } from "vitest";
import { ApiError, type DemonstrationCreate, type DemonstrationPublic } from "../src/api/client";
import {
  DraftStore,
  IDEMPOTENCY_KEY_PATTERN,
  MemoryStorage,
  Outbox,
  flushOutbox,
  isDraft,
  newIdempotencyKey,
  submitThroughOutbox,
  type Submitter,
} from "../src/model/drafts";
import { EditBarModel } from "../src/model/editbar";
import type { Waypoint } from "../src/model/trajectory";

const LIMITS = { maxWaypoints: 10, workspaceHalfExtentM: 1 };
const seed: Waypoint[] = [
  { gripper: "open", translation: [0, 0, 0], rotation: [0, 0, 0, 1] },
  { gripper: "closed", translation: [0.1, 0, 0], rotation: [0, 0, 0, 1] },
];

describe("newIdempotencyKey", () => {
  it("matches the server's pattern and does not repeat", () => {
    const keys = new Set(Array.from({ length: 500 }, newIdempotencyKey));
    expect(keys.size).toBe(500);
    for (const k of keys) expect(k).toMatch(/^[A-Za-z0-9_-]{8,100}$/);
    expect(IDEMPOTENCY_KEY_PATTERN.test("short")).toBe(false);
    expect(IDEMPOTENCY_KEY_PATTERN.test("has a space")).toBe(false);
  });
});

describe("DraftStore", () => {
  it("saves, loads and clears per assignment and namespace", () => {
    const storage = new MemoryStorage();
    const store = new DraftStore(storage, "rb");
    const other = new DraftStore(storage, "other");
    const m = new EditBarModel(seed, LIMITS);
    m.cycleGripper(0);
    expect(store.save(7, m.toDraft())).toBe(true);
    const loaded = store.load(7)!;
    expect(loaded.waypoints).toEqual(m.waypoints);
    expect(typeof loaded.savedAt).toBe("number");
    expect(EditBarModel.fromDraft(loaded, LIMITS).undo()).toBe(true);
    expect(store.load(8)).toBeNull();
    expect(other.load(7)).toBeNull();
    store.clear(7);
    expect(store.load(7)).toBeNull();
  });

  it("gives null for a corrupt or foreign entry instead of throwing", () => {
    const storage = new MemoryStorage();
    const store = new DraftStore(storage, "rb");
    storage.setItem("rb:draft:1", "{not json");
    storage.setItem("rb:draft:2", JSON.stringify({ version: 1, seed: [], waypoints: [] }));
    storage.setItem("rb:draft:3", JSON.stringify({ ...new EditBarModel(seed, LIMITS).toDraft(), waypoints: [{ gripper: "ajar" }] }));
    expect(store.load(1)).toBeNull();
    expect(store.load(2)).toBeNull();
    expect(store.load(3)).toBeNull();
    storage.setItem("rb:draft:4", JSON.stringify({ ...new EditBarModel(seed, LIMITS).toDraft(), waypoints: [null], undo: 5 }));
    storage.setItem("rb:draft:5", JSON.stringify({ ...new EditBarModel(seed, LIMITS).toDraft(), seed: "x" }));
    expect(store.load(4)).toBeNull();
    expect(store.load(5)).toBeNull();
    expect(isDraft(new EditBarModel(seed, LIMITS).toDraft())).toBe(true);
  });

  it("drops the undo history when the storage is full, and says so when even that fails", () => {
    const m = new EditBarModel(seed, LIMITS);
    for (let k = 0; k < 40; k++) m.cycleGripper(0);
    const full = JSON.stringify(m.toDraft()).length;
    const small = new DraftStore(new MemoryStorage(full / 2), "rb");
    expect(small.save(1, m.toDraft())).toBe(true);
    expect(small.load(1)!.undo).toEqual([]);
    expect(small.load(1)!.waypoints).toEqual(m.waypoints);
    const tiny = new DraftStore(new MemoryStorage(50), "rb");
    expect(tiny.save(1, m.toDraft())).toBe(false);
  });
});

function body(key: string): DemonstrationCreate {
  return { idempotency_key: key, waypoints: seed, stats: { duration_s: 3, edit_count: 1, waypoints_added: 0, waypoints_removed: 0 } };
}

const stored = (assignmentId: number, key: string): DemonstrationPublic => ({
  id: 1,
  uuid: key,
  assignment_id: assignmentId,
  waypoints: seed,
});

/** A server that fails `failures` times (or refuses with `status`), recording each body. */
function fakeServer(outcomes: ("network" | 500 | 422 | "ok")[]): Submitter & { bodies: DemonstrationCreate[] } {
  const bodies: DemonstrationCreate[] = [];
  return {
    bodies,
    async submit(assignmentId, b) {
      bodies.push(structuredClone(b));
      const outcome = outcomes.shift() ?? "ok";
      if (outcome === "network") throw new ApiError(0, new TypeError("Failed to fetch"));
      if (outcome === 500) throw new ApiError(500, "boom");
      if (outcome === 422) throw new ApiError(422, [{ loc: ["body", "waypoints", 0, "rotation"], msg: "bad", type: "value_error" }]);
      return stored(assignmentId, b.idempotency_key);
    },
  };
}

describe("Outbox", () => {
  it("stores the submission before posting and clears it once acknowledged", async () => {
    const storage = new MemoryStorage();
    const outbox = new Outbox(storage, "rb");
    let seenInStorage = false;
    const api: Submitter = {
      async submit(id, b) {
        seenInStorage = outbox.get(id)?.idempotencyKey === b.idempotency_key;
        return stored(id, b.idempotency_key);
      },
    };
    await submitThroughOutbox(outbox, api, 5, body);
    expect(seenInStorage).toBe(true);
    expect(outbox.get(5)).toBeNull();
  });

  it("keeps it on a network error and a reload retries with the same key and body", async () => {
    const storage = new MemoryStorage();
    const first = fakeServer(["network"]);
    await expect(submitThroughOutbox(new Outbox(storage, "rb"), first, 5, body)).rejects.toThrow(ApiError);
    const pending = new Outbox(storage, "rb").get(5)!;
    expect(pending.idempotencyKey).toBe(first.bodies[0]!.idempotency_key);

    // "reload": a new Outbox on the same storage; building a new body must not happen
    const second = fakeServer(["ok"]);
    const reloaded = new Outbox(storage, "rb");
    const result = await submitThroughOutbox(reloaded, second, 5, () => {
      throw new Error("a pending submission must be resent as it is");
    });
    expect(result.uuid).toBe(pending.idempotencyKey);
    expect(second.bodies).toEqual([first.bodies[0]]);
    expect(reloaded.get(5)).toBeNull();
  });

  it("keeps it on 5xx and clears it on a 422 (the draft is still there to fix)", async () => {
    const outbox = new Outbox(new MemoryStorage(), "rb");
    await expect(submitThroughOutbox(outbox, fakeServer([500]), 1, body)).rejects.toMatchObject({ status: 500 });
    expect(outbox.get(1)).not.toBeNull();
    await expect(submitThroughOutbox(outbox, fakeServer([422]), 1, body)).rejects.toMatchObject({ status: 422 });
    expect(outbox.get(1)).toBeNull();
  });

  it("flushes every pending submission, oldest first, and reports the failures", async () => {
    const storage = new MemoryStorage();
    const outbox = new Outbox(storage, "rb");
    outbox.put({ assignmentId: 2, idempotencyKey: "bbbbbbbbbb", body: body("bbbbbbbbbb"), createdAt: 20 });
    outbox.put({ assignmentId: 1, idempotencyKey: "aaaaaaaaaa", body: body("aaaaaaaaaa"), createdAt: 10 });
    storage.setItem("rb:outbox:3", "garbage");
    const api = fakeServer(["ok", "network"]);
    const result = await flushOutbox(outbox, api);
    expect(api.bodies.map((b) => b.idempotency_key)).toEqual(["aaaaaaaaaa", "bbbbbbbbbb"]);
    expect(result.delivered.map((d) => d.assignment_id)).toEqual([1]);
    expect(result.failed.map((f) => f.assignmentId)).toEqual([2]);
    expect(outbox.pending().map((p) => p.assignmentId)).toEqual([2]);
  });

  it("refuses a pending submission whose key is invalid or differs from its body's", () => {
    const outbox = new Outbox(new MemoryStorage(), "rb");
    expect(() => outbox.put({ assignmentId: 1, idempotencyKey: "short", body: body("short"), createdAt: 0 })).toThrow();
    expect(() => outbox.put({ assignmentId: 1, idempotencyKey: "aaaaaaaaaa", body: body("bbbbbbbbbb"), createdAt: 0 })).toThrow();
  });

  it("does not post when the submission cannot be stored first", async () => {
    const outbox = new Outbox(new MemoryStorage(10), "rb");
    const api = fakeServer(["ok"]);
    await expect(submitThroughOutbox(outbox, api, 1, body)).rejects.toThrow(/Quota/);
    expect(api.bodies).toEqual([]);
  });
});
