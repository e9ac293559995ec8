"""``anima play DIR --headless [--seconds S] [--set LABEL=VALUE ...]``.

One simulation under the deterministic policy at real-time pace (each control
step waits for the wall clock: ``ctrl_dt`` per step), printing each real-time
item's target and current value once a simulated second. The interactive view
is the studio's Play tab (``anima studio``); ``play`` without ``--headless`` is a
usage error that says so.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from anima.errors import UsageError


def _fmt(values) -> str:
    values = np.atleast_1d(values)
    if values.size == 1:
        return f"{float(values[0]):7.3f}"
    return "(" + ", ".join(f"{float(v):6.3f}" for v in values) + ")"


def status_line(env, t: float, targets, values) -> str:
    """``t`` and every real-time item's target and current value (one simulation's channels)."""
    parts, k = [], 0
    for label in env.item_labels:
        n = 3 if label in env.static.position_labels else 1
        parts.append(f"{label} target {_fmt(targets[k:k + n])} current {_fmt(values[k:k + n])}")
        k += n
    return f"{t:6.2f}s  " + ("  |  ".join(parts) if parts else "(no real-time items)")


def play(pol, seconds: float, holds=None, out=None, realtime: bool = True,
         without_locks: bool | None = None) -> dict:
    """Run one simulation for ``seconds`` (``without_locks``: as in
    :func:`anima.evaluate.unlocked`); returns {"steps", "episodes", "falls", "lag_s"}."""
    from anima.evaluate import make_env

    out = out or sys.stdout
    env = make_env(pol, 1, holds, without_locks=without_locks)
    obs = env.reset()
    dt = env.ctrl_dt
    n_steps = int(round(seconds / dt))
    per_report = max(1, int(round(1.0 / dt)))
    episodes = falls = 0
    episode_t = 0
    lag = 0.0
    start = time.perf_counter()
    for k in range(1, n_steps + 1):
        obs, _, terminated, truncated, info = env.step(pol.act(obs))
        episode_t += 1
        if k % per_report == 0 or k == n_steps:
            print(status_line(env, k * dt, info["targets"][0], info["values"][0]), file=out,
                  flush=True)
        if terminated[0] or truncated[0]:
            episodes += 1
            falls += int(terminated[0])
            why = "fell" if terminated[0] else ("diverged" if info["diverged"][0] else "time limit")
            print(f"{k * dt:6.2f}s  episode ended after {episode_t * dt:.2f} s ({why}); restarting",
                  file=out, flush=True)
            episode_t = 0
        if k == 1:  # the first step compiles the jitted code: the clock starts after it
            start = time.perf_counter() - dt
        if realtime:
            ahead = start + k * dt - time.perf_counter()
            if ahead > 0:
                time.sleep(ahead)
            else:
                lag = max(lag, -ahead)
    env.close()
    return {"steps": n_steps, "episodes": episodes, "falls": falls, "lag_s": lag}


def cli(args) -> int:
    from anima import policy as policy_lib
    from anima.evaluate import parse_holds

    if not args.headless:
        raise UsageError("play: the interactive view is the studio's Play tab (`anima studio`); "
                         "use --headless to print targets and values in the terminal")
    pol = policy_lib.load(args.run_dir)
    holds = parse_holds(pol.spec, args.set)
    result = play(pol, args.seconds, holds, without_locks=args.without_locks)
    if result["lag_s"] > 0.1:
        print(f"warning: fell behind real time by up to {result['lag_s']:.2f} s", file=sys.stderr)
    return 0
