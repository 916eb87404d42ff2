/**
 * Level of detail in time: while the camera moves (or playback runs) the scene cloud is drawn
 * as an even subset sized by the point budget, from the measured time between those frames;
 * once nothing has moved for SETTLE_MS the whole cloud is drawn again.
 */
import { PointBudget } from "./pointBudget";

/** A cloud that can draw an even fraction of its points (see SceneCloud). */
export interface Thinnable {
  readonly pointCount: number;
  readonly drawnCount: number;
  setDrawFraction(fraction: number): void;
}

export interface FrameRecord {
  /** The frame's requestAnimationFrame timestamp, ms. */
  at: number;
  /** Scene points it drew. */
  points: number;
  /** Drawn while moving (thinned by the budget), else in full. */
  moving: boolean;
}

/** Keep moving frames under this (about 30 fps). */
export const MOVING_FRAME_MS = 33;
/** Never thinner than this while moving: the scene must still read. */
export const MOVING_MIN_POINTS = 12_000;
/** The view is at rest (full detail) this long after the last motion. */
export const SETTLE_MS = 150;
const LOG_LENGTH = 1000;

export class AdaptiveDetail {
  readonly budget = new PointBudget({ targetMs: MOVING_FRAME_MS, floor: MOVING_MIN_POINTS });
  /** Off: always the whole cloud (for comparison). */
  enabled = true;
  /** The last frames, oldest first (for measurement). */
  readonly log: FrameRecord[] = [];
  private readonly clouds = new Set<Thinnable>();
  private settled = true;
  private timer: ReturnType<typeof setTimeout> | undefined;
  private last: { at: number; points: number; moving: boolean; workMs: number } | null = null;
  private fraction = 1;
  private movingNow = false;

  constructor(private readonly requestRender: () => void) {}

  add(cloud: Thinnable): void {
    this.clouds.add(cloud);
    this.fraction = -1; // apply on the next frame
  }

  remove(cloud: Thinnable): void {
    this.clouds.delete(cloud);
  }

  /** The current frame is drawn thinned (so not worth caching). */
  get moving(): boolean {
    return this.movingNow;
  }

  get pointTotal(): number {
    let n = 0;
    for (const c of this.clouds) n += c.pointCount;
    return n;
  }

  /**
   * Before drawing a frame at `now`: `motion` says the camera moved or playback runs.
   * Sets each cloud's draw range; true when that changed what a still image would hold.
   */
  begin(now: number, motion: boolean): boolean {
    if (motion) {
      this.settled = false;
      clearTimeout(this.timer);
      this.timer = setTimeout(() => {
        this.settled = true;
        this.requestRender();
      }, SETTLE_MS);
    }
    const moving = this.enabled && !this.settled;
    this.movingNow = moving;
    const last = this.last;
    // Back-to-back moving frames: the time between them is what one such frame costs.
    if (moving && last?.moving) this.budget.record(last.points, Math.max(now - last.at, last.workMs));
    this.budget.setTotal(this.pointTotal);
    const total = this.budget.pointTotal;
    const fraction = total === 0 ? 1 : this.budget.drawCount(moving) / total;
    const changed = fraction !== this.fraction;
    if (changed) for (const c of this.clouds) c.setDrawFraction(fraction);
    this.fraction = fraction;
    this.last = { at: now, points: 0, moving, workMs: 0 };
    return changed;
  }

  /** After the frame's draw calls, `workMs` after its start. */
  end(workMs: number): void {
    const last = this.last;
    if (!last) return;
    let points = 0;
    for (const c of this.clouds) points += c.drawnCount;
    last.points = points;
    last.workMs = workMs;
    this.log.push({ at: last.at, points, moving: last.moving });
    if (this.log.length > LOG_LENGTH) this.log.splice(0, this.log.length - LOG_LENGTH);
  }

  dispose(): void {
    clearTimeout(this.timer);
    this.clouds.clear();
  }
}
