// One slider row's logic, apart from the DOM: the range a slider offers (the item's
// min..max, widened to take in a target or measured value outside it: a walking
// character's position leaves any fixed box), and whether the slider follows the
// simulation's target or the person's hand.

export const USER_HOLD_MS = 400; // after a touch, frames do not move the slider for this long

export class SliderModel {
  lo: number;
  hi: number;
  private touched = -Infinity;

  /** ``step``: the slider's step; a widened range keeps its ends on the grid of
   * ``min + k * step``, so the item's own min and max stay reachable values. */
  constructor(readonly min: number, readonly max: number, readonly step = 0) {
    this.lo = Math.min(min, max);
    this.hi = Math.max(min, max);
    if (this.hi - this.lo < 1e-9) {
      this.lo -= 0.5;
      this.hi += 0.5;
    }
  }

  private snap(v: number, up: boolean): number {
    if (!(this.step > 0)) return v;
    const k = (v - this.min) / this.step;
    return this.min + (up ? Math.ceil(k - 1e-9) : Math.floor(k + 1e-9)) * this.step;
  }

  /** Widen the range to include ``v`` (with a tenth of the span to spare); true if it changed. */
  include(v: number | null): boolean {
    if (v === null || !Number.isFinite(v)) return false;
    const pad = 0.1 * (this.hi - this.lo);
    let changed = false;
    if (v < this.lo) {
      this.lo = this.snap(v - pad, false);
      changed = true;
    }
    if (v > this.hi) {
      this.hi = this.snap(v + pad, true);
      changed = true;
    }
    return changed;
  }

  /** The person moved the slider at ``now`` (ms). */
  touch(now: number): void {
    this.touched = now;
  }

  /** Whether a frame may move the slider to the simulation's target at ``now``. */
  follows(now: number, dragging: boolean): boolean {
    return !dragging && now - this.touched > USER_HOLD_MS;
  }
}
