import { afterEach, beforeEach, describe, expect, it, vi } from "vitest";
import { AdaptiveDetail, MOVING_MIN_POINTS, SETTLE_MS, type Thinnable } from "../src/view/adaptiveDetail";

class FakeCloud implements Thinnable {
  drawnCount: number;
  constructor(readonly pointCount: number) {
    this.drawnCount = pointCount;
  }
  setDrawFraction(fraction: number): void {
    this.drawnCount = Math.ceil(this.pointCount * fraction);
  }
}

describe("AdaptiveDetail", () => {
  beforeEach(() => vi.useFakeTimers());
  afterEach(() => vi.useRealTimers());

  /** One frame at `now`; what it drew. */
  const frame = (detail: AdaptiveDetail, now: number, motion: boolean, cloud: FakeCloud): number => {
    detail.begin(now, motion);
    detail.end(1);
    return cloud.drawnCount;
  };

  it("thins the cloud while moving and draws it whole once the view has settled", () => {
    const requests = vi.fn();
    const detail = new AdaptiveDetail(requests);
    const cloud = new FakeCloud(300_000);
    detail.add(cloud);
    expect(frame(detail, 0, false, cloud)).toBe(300_000);
    // Slow moving frames (100 ms apart): the budget goes down to its floor, never below.
    const drawn = [1, 2, 3, 4, 5, 6, 7, 8].map((k) => frame(detail, k * 100, true, cloud));
    expect(Math.max(...drawn)).toBeLessThan(300_000);
    expect(Math.min(...drawn)).toBeGreaterThanOrEqual(MOVING_MIN_POINTS);
    expect(detail.moving).toBe(true);
    // No motion since: the settle timer asks for a frame, which draws every point.
    expect(requests).not.toHaveBeenCalled();
    vi.advanceTimersByTime(SETTLE_MS);
    expect(requests).toHaveBeenCalledTimes(1);
    expect(frame(detail, 1000, false, cloud)).toBe(300_000);
    expect(detail.moving).toBe(false);
    expect(detail.log.at(-1)).toEqual({ at: 1000, points: 300_000, moving: false });
  });

  it("keeps moving frames thin until the motion stops for SETTLE_MS", () => {
    const detail = new AdaptiveDetail(() => undefined);
    const cloud = new FakeCloud(100_000);
    detail.add(cloud);
    frame(detail, 0, true, cloud);
    vi.advanceTimersByTime(SETTLE_MS - 10);
    frame(detail, SETTLE_MS - 10, true, cloud); // motion again: the timer starts over
    vi.advanceTimersByTime(SETTLE_MS - 10);
    expect(frame(detail, 2 * SETTLE_MS - 20, false, cloud)).toBeLessThan(100_000);
    vi.advanceTimersByTime(10);
    expect(frame(detail, 2 * SETTLE_MS, false, cloud)).toBe(100_000);
  });

  it("draws everything every frame when switched off", () => {
    const detail = new AdaptiveDetail(() => undefined);
    const cloud = new FakeCloud(300_000);
    detail.add(cloud);
    detail.enabled = false;
    for (let k = 0; k < 5; k++) expect(frame(detail, k * 300, true, cloud)).toBe(300_000);
  });
});
