import { describe, expect, it } from "vitest";
import { LeaseKeeper, heartbeatIntervalMs } from "../src/model/lease";

describe("LeaseKeeper", () => {
  it("checks a third of the lease apart, within 20 s and 5 min", () => {
    expect(heartbeatIntervalMs(900)).toBe(300_000);
    expect(heartbeatIntervalMs(300)).toBe(100_000);
    expect(heartbeatIntervalMs(30)).toBe(20_000);
    expect(heartbeatIntervalMs(24 * 3600)).toBe(300_000);
  });

  it("renews only after activity since the last renewal", () => {
    const keeper = new LeaseKeeper(900, 1_000);
    expect(keeper.due()).toBe(false); // loading the task renewed it; an idle tab holds nothing
    keeper.noteActivity(500); // before the load: does not count
    expect(keeper.due()).toBe(false);
    keeper.noteActivity(2_000);
    expect(keeper.due()).toBe(true);
    keeper.renewed(3_000);
    expect(keeper.due()).toBe(false);
    keeper.noteActivity(2_500); // out of order: still before the renewal
    expect(keeper.due()).toBe(false);
    keeper.noteActivity(4_000);
    expect(keeper.due()).toBe(true);
  });
});
