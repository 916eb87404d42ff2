import { afterEach, beforeEach, describe, expect, it, vi } from "vitest";
import type { JobPublic } from "../src/api/admin";
import { AdminClient } from "../src/api/admin";
import { BearerSession } from "../src/admin/session";
import { Poller } from "../src/admin/widgets";
import { holderOf, isActive, mayCancel, mayRetry, progressOf, reasonOf, spreadOf, spreadText, foldsOf, REASON_MAX } from "../src/model/learning";

const none = { phase: null, percent: null, fold: null, model: null, epoch: null, epochs: null, step: null, steps: null, message: null };

function job(over: Partial<JobPublic> = {}): JobPublic {
  return {
    id: 3,
    kind: "retrain",
    status: "running",
    payload: {},
    result: null,
    error: null,
    progress: { ...none },
    attempts: 1,
    max_attempts: 3,
    cancel_requested: false,
    claimed_by: "host-1:42",
    claimed_at: "2026-12-25T09:00:00Z",
    lease_until: "2026-12-25T09:01:00Z",
    finished_at: null,
    created_at: "2026-12-25T08:59:00Z",
    skipped: [],
    priority: 2,
    ...over,
  };
}

describe("jobs", () => {
  it("knows what may be done in each state", () => {
    expect(["queued", "running"].map((s) => isActive(s as JobPublic["status"]))).toEqual([true, true]);
    expect(isActive("failed")).toBe(false);
    expect(mayRetry("failed") && mayRetry("cancelled")).toBe(true);
    expect(mayRetry("running") || mayRetry("queued") || mayRetry("succeeded")).toBe(false);
    expect(mayCancel(job())).toBe(true);
    expect(mayCancel(job({ cancel_requested: true }))).toBe(false);
    expect(mayCancel(job({ status: "succeeded" }))).toBe(false);
  });

  it("says how far a job is, in a fraction and in words", () => {
    const running = job({ progress: { ...none, phase: "train", percent: 42.4, fold: 2, epoch: 3, epochs: 10, message: "fitting" } });
    expect(progressOf(running)).toEqual({ fraction: 0.424, label: "42 % — train · fold 2 · epoch 3/10 · fitting" });
    expect(progressOf(job({ status: "queued" }))).toEqual({ fraction: null, label: "waiting for a worker" });
    expect(progressOf(job({ status: "succeeded", progress: { ...none, percent: 97 } })).fraction).toBe(1);
    expect(progressOf(job({ progress: { ...none, percent: 250 } })).fraction).toBe(1);
  });

  it("names the worker holding a job and whether its lease expired", () => {
    const now = new Date("2026-12-25T09:00:30Z");
    expect(holderOf(job(), now)).toMatch(/^host-1:42, lease until /);
    expect(holderOf(job(), new Date("2026-12-25T09:05:00Z"))).toMatch(/^host-1:42, lease expired at /);
    expect(holderOf(job({ status: "failed", lease_until: null }), now)).toBe("last held by host-1:42");
    expect(holderOf(job({ claimed_by: null, status: "queued" }), now)).toBe("");
  });
});

describe("model metrics", () => {
  it("reads a mean and its spread over folds, and says when there is none", () => {
    const metrics = { accuracy: { mean: 64.2, std: 7.63 }, per_instruction_dtw: { mean: 14.5 }, folds: [{}, {}, {}], bad: { mean: "x" } };
    expect(spreadText(spreadOf(metrics, "accuracy"), 1, " %")).toBe("64.2 ± 7.6 %");
    expect(spreadText(spreadOf(metrics, "per_instruction_dtw"), 2)).toBe("14.50");
    expect(spreadOf(metrics, "bad")).toBeNull();
    expect(spreadText(spreadOf({}, "accuracy"))).toBe("—");
    expect(foldsOf(metrics)).toBe(3);
    expect(foldsOf({})).toBeNull();
  });

  it("trims a reason and refuses one the server would", () => {
    expect(reasonOf("  noise  ")).toEqual({ reason: "noise", error: null });
    expect(reasonOf("   ")).toEqual({ reason: null, error: null });
    expect(reasonOf("x".repeat(REASON_MAX + 1)).error).toMatch(/at most 500/);
  });
});

describe("Poller", () => {
  beforeEach(() => vi.useFakeTimers());
  afterEach(() => vi.useRealTimers());

  it("ticks while wanted, never twice at once, and not after stop", async () => {
    let active = true;
    let ticks = 0;
    const poller = new Poller(async () => void ticks++, () => active, 1000);
    poller.poke();
    poller.poke(); // one timer only
    await vi.advanceTimersByTimeAsync(1000);
    expect(ticks).toBe(1);
    await vi.advanceTimersByTimeAsync(1000);
    expect(ticks).toBe(2);
    active = false;
    await vi.advanceTimersByTimeAsync(3000);
    expect(ticks).toBe(3); // the tick already scheduled ran; none after
    expect(poller.scheduled).toBe(false);
    active = true;
    poller.poke();
    poller.stop();
    await vi.advanceTimersByTimeAsync(3000);
    expect(ticks).toBe(3);
    poller.poke();
    expect(poller.scheduled).toBe(false);
  });
});

describe("AdminClient, the learning loop", () => {
  it("sends a promotion's reason and retries a job once, never twice", async () => {
    const session = new BearerSession();
    session.begin("t");
    const calls: { url: string; method: string; body: unknown }[] = [];
    const replies = [new Response(JSON.stringify({ id: 2 }), { status: 200 }), new Response(JSON.stringify({ detail: "job 3 is running" }), { status: 409 })];
    const fetch = (async (input: RequestInfo | URL, init?: RequestInit) => {
      calls.push({ url: String(input), method: init?.method ?? "GET", body: init?.body ? JSON.parse(String(init.body)) : null });
      return replies.shift() ?? new Response("{}", { status: 500 });
    }) as typeof globalThis.fetch;
    const api = new AdminClient({ session, fetch, retries: 3, sleep: async () => undefined });
    await api.promote(2, "noise");
    await expect(api.retryJob(3)).rejects.toThrow("job 3 is running");
    expect(calls).toEqual([
      { url: "/api/v1/admin/models/2/promote", method: "POST", body: { reason: "noise" } },
      { url: "/api/v1/admin/jobs/3/retry", method: "POST", body: null },
    ]);
  });
});
