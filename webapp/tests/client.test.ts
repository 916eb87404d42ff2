import { describe, expect, it, vi } from "vitest";
import { ApiClient, ApiError, describeDetail, type DemonstrationCreate } from "../src/api/client";

interface Call {
  url: string;
  method: string;
  headers: Record<string, string>;
  body: string | undefined;
  credentials: RequestCredentials | undefined;
}

type Reply = Response | Error;
const json = (status: number, value: unknown, headers: Record<string, string> = {}): Response =>
  new Response(JSON.stringify(value), { status, headers: { "Content-Type": "application/json", ...headers } });

/** A fetch that answers from a script and records each call. */
function fakeFetch(replies: Reply[]): { fetch: typeof fetch; calls: Call[] } {
  const calls: Call[] = [];
  const f = async (input: RequestInfo | URL, init?: RequestInit): Promise<Response> => {
    calls.push({
      url: String(input),
      method: init?.method ?? "GET",
      headers: { ...(init?.headers as Record<string, string>) },
      body: init?.body as string | undefined,
      credentials: init?.credentials,
    });
    const reply = replies.shift();
    if (!reply) throw new Error("no more replies scripted");
    if (reply instanceof Error) throw reply;
    return reply;
  };
  return { fetch: f as typeof fetch, calls };
}

const client = (replies: Reply[], options: Partial<ConstructorParameters<typeof ApiClient>[0]> = {}) => {
  const fake = fakeFetch(replies);
  const sleeps: number[] = [];
  const api = new ApiClient({
    fetch: fake.fetch,
    sleep: async (ms) => {
      sleeps.push(ms);
    },
    backoffMs: 100,
    retries: 3,
    ...options,
  });
  return { api, calls: fake.calls, sleeps };
};

const body: DemonstrationCreate = {
  idempotency_key: "abcdefgh-1234",
  waypoints: [{ gripper: "open", translation: [0, 0, 0], rotation: [0, 0, 0, 1] }],
  stats: { duration_s: 12, edit_count: 3, waypoints_added: 1, waypoints_removed: 0 },
};
const stored = { id: 9, uuid: "u", assignment_id: 4, waypoints: body.waypoints };
const session = { id: 3, marketplace: "invite", status: "open", assignments: [], remaining: 0 };

describe("ApiClient", () => {
  it("enters with the cookie, then sends the CSRF token with what changes state", async () => {
    const { api, calls } = client([
      json(200, { mode: "session", csrf_token: "csrf-1", session, message: "welcome" }),
      json(200, session),
      json(200, { assignment_id: 4, status: "open", reserved_until: "2030-01-01T00:00:00Z" }),
      json(200, stored),
    ]);
    const entry = await api.enter({ marketplace: "invite", invite: "code" });
    expect(entry.session?.id).toBe(3);
    expect(api.csrfToken).toBe("csrf-1");
    await api.session(3);
    await api.heartbeat(4);
    await api.submit(4, body);
    expect(calls.map((c) => `${c.method} ${c.url}`)).toEqual([
      "POST /api/v1/sessions",
      "GET /api/v1/sessions/3",
      "POST /api/v1/assignments/4/heartbeat",
      "POST /api/v1/assignments/4/demonstration",
    ]);
    expect(JSON.parse(calls[0]!.body!)).toEqual({ marketplace: "invite", invite: "code" });
    expect(calls.every((c) => c.credentials === "same-origin")).toBe(true);
    expect(calls.every((c) => c.headers.Authorization === undefined)).toBe(true);
    expect(calls.map((c) => c.headers["X-CSRF-Token"])).toEqual([undefined, undefined, "csrf-1", "csrf-1"]);
  });

  it("keeps no CSRF token for an MTurk preview", async () => {
    const { api } = client([json(200, { mode: "preview", message: "preview: accept the HIT" })]);
    const entry = await api.enter({ marketplace: "mturk", assignmentId: "ASSIGNMENT_ID_NOT_AVAILABLE", hitId: "h" });
    expect(entry.mode).toBe("preview");
    expect(api.csrfToken).toBeNull();
  });

  it("retries network errors, 5xx and 429 with the same body and idempotency key, backing off", async () => {
    const onRetry = vi.fn();
    const { api, calls, sleeps } = client(
      [new TypeError("Failed to fetch"), json(503, { detail: "busy" }), json(429, { detail: "slow down" }, { "Retry-After": "2" }), json(200, stored)],
      { onRetry },
    );
    const result = await api.submit(4, body);
    expect(result).toEqual(stored);
    expect(calls).toHaveLength(4);
    expect(new Set(calls.map((c) => c.body)).size).toBe(1);
    expect(JSON.parse(calls[3]!.body!).idempotency_key).toBe("abcdefgh-1234");
    expect(calls.every((c) => c.url === "/api/v1/assignments/4/demonstration" && c.method === "POST")).toBe(true);
    expect(sleeps).toEqual([100, 200, 2000]); // doubling, and Retry-After when longer
    expect(onRetry.mock.calls.map((c) => c[0])).toEqual([1, 2, 3]);
    expect(onRetry.mock.calls[1]![1]).toMatchObject({ status: 503 });
  });

  it("gives up after the retries with the last error", async () => {
    const { api, calls } = client([json(500, { detail: "a" }), json(502, { detail: "b" }), json(500, { detail: "c" }), json(500, { detail: "d" })]);
    await expect(api.submit(4, body)).rejects.toMatchObject({ status: 500, message: "d" });
    expect(calls).toHaveLength(4);
  });

  it("reports no answer as status 0 after the retries", async () => {
    const { api } = client([new TypeError("a"), new TypeError("b"), new TypeError("c"), new TypeError("Failed to fetch")]);
    const error = await api.assignment(1).catch((e: unknown) => e);
    expect(error).toBeInstanceOf(ApiError);
    expect((error as ApiError).status).toBe(0);
    expect((error as ApiError).retryable).toBe(true);
    expect((error as ApiError).message).toMatch(/no answer from the server \(Failed to fetch\)/);
  });

  it("does not retry a 4xx", async () => {
    for (const status of [400, 401, 403, 404, 409, 413, 422]) {
      const { api, calls } = client([json(status, { detail: `refused ${status}` }), json(200, stored)]);
      const error = await api.submit(4, body).catch((e: unknown) => e);
      expect(error).toBeInstanceOf(ApiError);
      expect((error as ApiError).status).toBe(status);
      expect((error as ApiError).retryable).toBe(false);
      expect(calls).toHaveLength(1);
    }
  });

  it("names the waypoint and field of a 422", async () => {
    const detail = [
      { loc: ["body", "waypoints", 3, "rotation"], msg: "quaternion norm is 2.0000; a rotation is a unit quaternion", type: "value_error" },
      { loc: ["body", "stats", "duration_s"], msg: "Input should be greater than or equal to 0", type: "greater_than_equal" },
    ];
    const { api } = client([json(422, { detail })]);
    const error = (await api.submit(4, body).catch((e: unknown) => e)) as ApiError;
    expect(error.message).toBe(
      "waypoints.3.rotation: quaternion norm is 2.0000; a rotation is a unit quaternion; stats.duration_s: Input should be greater than or equal to 0",
    );
    expect(error.detail).toEqual(detail);
    expect(error.fields[0]).toEqual({ path: ["waypoints", 3, "rotation"], message: "quaternion norm is 2.0000; a rotation is a unit quaternion" });
    expect(error.waypointIndex).toBe(3);
  });

  it("describes other error bodies", () => {
    expect(describeDetail(409, "2 assignment(s) of session 3 are not submitted yet")).toBe("2 assignment(s) of session 3 are not submitted yet");
    expect(describeDetail(502, null)).toBe("the server answered HTTP 502");
    expect(describeDetail(422, [{ loc: [], msg: "bad", type: "x" }])).toBe("bad");
    expect(new ApiError(404, "no such assignment").waypointIndex).toBeNull();
  });

  it("handles an error body that is not JSON", async () => {
    const { api } = client([new Response("Bad Gateway", { status: 400 })]);
    await expect(api.session(1)).rejects.toMatchObject({ status: 400, message: "Bad Gateway" });
  });

  it("fetches the scene as bytes, with the level of detail", async () => {
    const bytes = new Uint8Array([112, 108, 121, 10]);
    const { api, calls } = client([new Response(bytes, { status: 200 })]);
    const buffer = await api.scene(4, 2);
    expect(new Uint8Array(buffer)).toEqual(bytes);
    expect(calls[0]!.url).toBe("/api/v1/assignments/4/scene.ply?lod=2");
    await expect(api.scene(4, -1)).rejects.toThrow(/level of detail/);
    expect(calls).toHaveLength(1);
  });

  it("completes a session and honours a custom base URL", async () => {
    const { api, calls } = client([json(200, { completion_code: "CC-1", redirect_url: "https://app.prolific.com/x?cc=CC-1" })], {
      baseUrl: "https://example.org/api/v1/",
    });
    expect((await api.complete(3)).completion_code).toBe("CC-1");
    expect(calls[0]!.url).toBe("https://example.org/api/v1/sessions/3/complete");
  });

  it("does not retry when retries is 0", async () => {
    const { api, calls } = client([json(500, { detail: "x" }), json(200, stored)], { retries: 0 });
    await expect(api.submit(4, body)).rejects.toMatchObject({ status: 500 });
    expect(calls).toHaveLength(1);
  });
});
