import { describe, expect, it } from "vitest";
import { AdminClient, type Timers, type Uploader } from "../src/api/admin";
import { BearerSession } from "../src/admin/session";

const json = (status: number, value: unknown): Response => new Response(JSON.stringify(value), { status, headers: { "Content-Type": "application/json" } });

function fake(replies: Response[]): { fetch: typeof fetch; calls: { url: string; method: string; headers: Record<string, string> }[] } {
  const calls: { url: string; method: string; headers: Record<string, string> }[] = [];
  const f = async (input: RequestInfo | URL, init?: RequestInit): Promise<Response> => {
    calls.push({ url: String(input), method: init?.method ?? "GET", headers: { ...(init?.headers as Record<string, string>) } });
    const r = replies.shift();
    if (!r) throw new Error("no reply scripted");
    return r;
  };
  return { fetch: f as typeof fetch, calls };
}

const me = { id: 1, username: "admin", role: "owner", active: true, created_at: "2026-01-01T00:00:00Z" };

describe("AdminClient", () => {
  it("logs in, sends the token, and ends the session on 401", async () => {
    const session = new BearerSession();
    let ended = 0;
    session.onEnd(() => ended++);
    const { fetch, calls } = fake([json(200, { access_token: "t0k", token_type: "bearer", expires_in: 1800 }), json(200, me), json(401, { detail: "expired" })]);
    const api = new AdminClient({ session, fetch, retries: 0 });
    expect((await api.login("admin", "pw")).role).toBe("owner");
    expect(calls[1]?.headers.Authorization).toBe("Bearer t0k");
    await expect(api.objects()).rejects.toThrow("expired");
    expect(session.signedIn).toBe(false);
    expect(ended).toBe(1);
  });

  it("refreshes the token before it expires and stops when the session ends", async () => {
    const session = new BearerSession();
    const pending: { run: () => void; delayMs: number }[] = [];
    const timers: Timers = { set: (run, delayMs) => pending.push({ run, delayMs }), clear: () => pending.splice(0) };
    const { fetch, calls } = fake([
      json(200, { access_token: "first", token_type: "bearer", expires_in: 1800 }),
      json(200, me),
      json(200, { access_token: "second", token_type: "bearer", expires_in: 1800 }),
      json(403, { detail: "admins only: this token was revoked (signed out, or a new password); sign in again" }),
    ]);
    const api = new AdminClient({ session, fetch, retries: 0, timers });
    await api.login("admin", "pw");
    expect(pending.map((t) => t.delayMs)).toEqual([1800 * 0.6 * 1000]);
    pending.shift()?.run();
    await new Promise((r) => setTimeout(r, 0));
    expect(calls[2]).toMatchObject({ method: "POST", headers: { Authorization: "Bearer first" } });
    expect(calls[2]?.url).toContain("/admin/refresh");
    expect(session.headers().Authorization).toBe("Bearer second");
    pending.shift()?.run(); // the next refresh finds the token revoked: signed out
    await new Promise((r) => setTimeout(r, 0));
    expect(session.signedIn).toBe(false);
    expect(pending).toEqual([]);
  });

  it("signs out on the server, then here (also when the server is away)", async () => {
    const session = new BearerSession();
    session.begin("tok");
    const { fetch, calls } = fake([new Response(null, { status: 204 })]);
    const api = new AdminClient({ session, fetch, retries: 0 });
    await api.logout();
    expect(calls[0]).toMatchObject({ method: "POST", headers: { Authorization: "Bearer tok" } });
    expect(calls[0]?.url).toContain("/admin/logout");
    expect(session.signedIn).toBe(false);
    session.begin("tok2");
    const away = new AdminClient({ session, fetch: (async () => { throw new TypeError("offline"); }) as typeof fetch, retries: 0 });
    await away.logout();
    expect(session.signedIn).toBe(false);
  });

  it("retries reads but never writes", async () => {
    const session = new BearerSession();
    session.begin("x");
    const { fetch, calls } = fake([json(503, { detail: "busy" }), json(200, { data: [], count: 0 }), json(503, { detail: "busy" })]);
    const api = new AdminClient({ session, fetch, retries: 2, sleep: async () => undefined });
    expect((await api.folds()).count).toBe(0);
    await expect(api.balanceFolds(true)).rejects.toThrow("busy");
    expect(calls.map((c) => c.method)).toEqual(["GET", "GET", "POST"]);
  });

  it("uploads a scene with progress and names the problem of a refused file", async () => {
    const session = new BearerSession();
    session.begin("tok");
    const sent: { headers: Record<string, string>; body: FormData | null } = { headers: {}, body: null };
    const make = (status: number, text: string): Uploader => {
      const xhr: Uploader = {
        status,
        responseText: text,
        upload: { onprogress: null },
        onload: null,
        onerror: null,
        open: () => undefined,
        setRequestHeader: (k, v) => (sent.headers[k] = v),
        send: (body) => {
          sent.body = body;
          xhr.upload.onprogress?.({ loaded: 50, total: 100, lengthComputable: true });
          xhr.onload?.();
        },
      };
      return xhr;
    };
    const seen: number[] = [];
    const ok = new AdminClient({ session, uploader: () => make(201, JSON.stringify({ scene: { id: 3 }, object: { id: 9 } })) });
    const answer = await ok.uploadScene(new Blob(["1,2,3\n"]), "a.csv", "obj900", "camera", (s, t) => seen.push(s / t));
    expect(answer.object.id).toBe(9);
    expect(seen).toEqual([0.5]);
    expect(sent.headers.Authorization).toBe("Bearer tok");
    expect(sent.body?.get("object")).toBe("obj900");
    expect(sent.body?.get("up")).toBe("camera");
    const bad = new AdminClient({
      session,
      uploader: () => make(422, JSON.stringify({ detail: [{ loc: ["body", "file"], msg: "a.csv: line 1: 2 values", type: "value_error" }] })),
    });
    await expect(bad.uploadScene(new Blob(["1,2\n"]), "a.csv", "obj901", "auto")).rejects.toThrow("file: a.csv: line 1: 2 values");
    expect(session.signedIn).toBe(true);
  });
});
