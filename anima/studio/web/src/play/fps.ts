// Frames per second measured on the client: arrivals in a sliding window.

export class FpsMeter {
  private times: number[] = [];

  constructor(readonly windowMs = 2000) {}

  /** Record one frame's arrival at ``now`` (ms). */
  tick(now: number): void {
    this.times.push(now);
    this.trim(now);
  }

  /** Frames per second over the window ending at ``now``: (frames - 1) / their time span,
   * 0 with fewer than two frames; frames older than the window are dropped first. */
  rate(now?: number): number {
    if (now !== undefined) this.trim(now);
    const n = this.times.length;
    if (n < 2) return 0;
    const span = this.times[n - 1] - this.times[0];
    return span > 0 ? ((n - 1) * 1000) / span : 0;
  }

  /** Frames counted in the window. */
  get count(): number {
    return this.times.length;
  }

  reset(): void {
    this.times = [];
  }

  private trim(now: number): void {
    const cut = now - this.windowMs;
    let i = 0;
    while (i < this.times.length && this.times[i] < cut) i++;
    if (i) this.times.splice(0, i);
  }
}
