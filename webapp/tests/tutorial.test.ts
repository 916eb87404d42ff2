import { describe, expect, it, vi } from "vitest";
import { TUTORIAL_MOVES, TutorialChecklist, type TutorialMove } from "../src/model/tutorial";

describe("TutorialChecklist", () => {
  it("lists every move with a label, none done at first", () => {
    const c = new TutorialChecklist();
    expect(c.moves.map((m) => m.move)).toEqual(["orbit", "select", "drag", "add", "remove", "toggle", "play"]);
    expect(c.moves.every((m) => !m.done && m.label.length > 10)).toBe(true);
    expect(c.allDone).toBe(false);
  });

  it("is all done only once every move is marked; notifies only on news", () => {
    const c = new TutorialChecklist();
    const listener = vi.fn();
    c.subscribe(listener);
    const all = TUTORIAL_MOVES.map((m) => m.move);
    for (const m of all.slice(0, -1)) c.mark(m);
    c.mark("orbit");
    expect(listener).toHaveBeenCalledTimes(all.length - 1);
    expect(c.allDone).toBe(false);
    expect(c.isDone("play")).toBe(false);
    c.mark("play");
    expect(c.allDone).toBe(true);
    expect(c.moves.every((m) => m.done)).toBe(true);
  });

  it("restores done moves, ignores unknown ones there, refuses them in mark", () => {
    const c = new TutorialChecklist(["drag", "bogus" as TutorialMove]);
    expect(c.doneMoves).toEqual(["drag"]);
    expect(() => c.mark("bogus" as TutorialMove)).toThrow(/unknown tutorial move/);
    const listener = vi.fn();
    const off = c.subscribe(listener);
    off();
    c.mark("add");
    expect(listener).not.toHaveBeenCalled();
  });
});
