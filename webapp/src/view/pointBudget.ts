/**
 * How many points to draw while the view moves: a frame-time budget controller (pure).
 *
 * Fed the measured time of each moving frame and how many points it drew, it proposes the
 * count that would have met the target (points × target / time) and follows the median of
 * the last few proposals, at most ×1.5 up or ×0.5 down per frame. Under a linear cost model
 * (fixed overhead + cost per point) this converges to the count that meets the target, or
 * to the floor when even the overhead alone is over it. At rest the whole cloud is drawn.
 */
export interface BudgetOptions {
  /** Frame time to stay under while moving, in ms. */
  targetMs: number;
  /** Never draw fewer points than this while moving (unless the cloud is smaller). */
  floor: number;
  /** The first moving frame's count (default: the floor). */
  initial?: number;
}

const WINDOW = 3;
const MAX_GROWTH = 1.5;
const MAX_SHRINK = 0.5;
/** Within this fraction of the target a proposal changes nothing (no jitter). */
const DEADBAND = 0.1;

export class PointBudget {
  private total = 0;
  private budget: number;
  private readonly proposals: number[] = [];

  constructor(readonly options: BudgetOptions) {
    this.budget = Math.max(options.floor, options.initial ?? options.floor);
  }

  /** How many points the cloud holds (drawn in full at rest). */
  setTotal(total: number): void {
    this.total = Math.max(0, Math.floor(total));
  }

  get pointTotal(): number {
    return this.total;
  }

  /** The count to draw: the budget while moving, everything at rest. */
  drawCount(moving: boolean): number {
    if (!moving) return this.total;
    return Math.min(this.total, Math.round(this.budget));
  }

  /** One moving frame drew `drawn` points in `ms`. */
  record(drawn: number, ms: number): void {
    if (!(drawn > 0) || !(ms > 0) || !Number.isFinite(ms)) return;
    const ratio = this.options.targetMs / ms;
    const proposal = Math.abs(1 - ratio) < DEADBAND ? drawn : drawn * ratio;
    this.proposals.push(proposal);
    if (this.proposals.length > WINDOW) this.proposals.shift();
    const sorted = [...this.proposals].sort((a, b) => a - b);
    const wanted = sorted[Math.floor(sorted.length / 2)]!;
    const current = Math.min(this.budget, Math.max(this.total, this.options.floor));
    const next = Math.min(current * MAX_GROWTH, Math.max(current * MAX_SHRINK, wanted));
    // Above the total there is nothing more to draw: keep the budget from running away.
    this.budget = Math.max(this.options.floor, Math.min(next, Math.max(this.total, this.options.floor)));
  }
}
