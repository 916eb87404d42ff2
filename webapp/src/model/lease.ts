/**
 * Keeping an open task reserved while the worker edits it, and only then.
 *
 * The server reserves an open assignment's task for ``lease_s`` after the editor's last
 * sign of activity; an abandoned tab must not hold it for ever. So the editor renews the
 * lease (``POST /assignments/{id}/heartbeat``) on a timer, and only when the worker did
 * something (a pointer, a key, the wheel) since the last renewal.
 */

/** The checks' period: a third of the lease (so two can fail), from 20 s to 5 min. */
export function heartbeatIntervalMs(leaseS: number): number {
  return Math.min(5 * 60_000, Math.max(20_000, (leaseS * 1000) / 3));
}

export class LeaseKeeper {
  private lastActivity = Number.NEGATIVE_INFINITY;
  private lastRenewal: number;

  constructor(
    readonly leaseS: number,
    now: number,
  ) {
    this.lastRenewal = now; // loading the task renewed it
  }

  get intervalMs(): number {
    return heartbeatIntervalMs(this.leaseS);
  }

  noteActivity(now: number): void {
    this.lastActivity = Math.max(this.lastActivity, now);
  }

  /** Whether to renew now: the worker was active since the last renewal. */
  due(): boolean {
    return this.lastActivity > this.lastRenewal;
  }

  renewed(now: number): void {
    this.lastRenewal = now;
  }
}
