// Rate limiting for slider messages: at most one send per interval per key, the latest
// value always delivered (a trailing send after the interval), so a slider dragged fast
// sends ~20 messages/s and its final position is never lost.

export interface Clock {
  now(): number; // ms
  setTimeout(fn: () => void, ms: number): unknown;
  clearTimeout(handle: unknown): void;
}

export const realClock: Clock = {
  now: () => performance.now(),
  setTimeout: (fn, ms) => setTimeout(fn, ms),
  clearTimeout: (h) => clearTimeout(h as ReturnType<typeof setTimeout>),
};

export class KeyedThrottle<V> {
  private last = new Map<string, number>();
  private pending = new Map<string, V>();
  private timers = new Map<string, unknown>();

  constructor(
    private readonly send: (key: string, value: V) => void,
    readonly intervalMs = 50,
    private readonly clock: Clock = realClock,
  ) {}

  /** Offer the newest value for ``key``: sent now if the key's interval has passed, else
   * kept and sent when it does (replacing any value kept before). */
  push(key: string, value: V): void {
    const now = this.clock.now();
    const last = this.last.get(key);
    if (last === undefined || now - last >= this.intervalMs) {
      this.cancel(key);
      this.last.set(key, now);
      this.send(key, value);
      return;
    }
    this.pending.set(key, value);
    if (!this.timers.has(key)) {
      const wait = this.intervalMs - (now - last);
      this.timers.set(key, this.clock.setTimeout(() => this.fire(key), wait));
    }
  }

  /** Send every kept value now. */
  flush(): void {
    for (const key of [...this.pending.keys()]) this.fire(key);
  }

  /** Drop a kept value of ``key`` (e.g. the target was released). */
  cancel(key: string): void {
    const t = this.timers.get(key);
    if (t !== undefined) this.clock.clearTimeout(t);
    this.timers.delete(key);
    this.pending.delete(key);
  }

  dispose(): void {
    for (const key of [...this.timers.keys()]) this.cancel(key);
  }

  private fire(key: string): void {
    const t = this.timers.get(key);
    if (t !== undefined) this.clock.clearTimeout(t);
    this.timers.delete(key);
    if (!this.pending.has(key)) return;
    const v = this.pending.get(key) as V;
    this.pending.delete(key);
    this.last.set(key, this.clock.now());
    this.send(key, v);
  }
}
