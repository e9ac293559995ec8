"""Run a policy's episodes in an :class:`anima.env.Env` and measure them: the
metrics ``anima eval`` reports (docs/using.md lists them)."""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from anima import rewards


def run(env, policy: Callable[[np.ndarray], np.ndarray], seconds: float,
        settle_s: float = 1.0, progress: Callable[[str], None] | None = None,
        episode_metrics: Callable[[dict, int], dict] | None = None) -> dict:
    """Step every simulation for ``seconds`` of simulated time under ``policy``.

    Tracking errors count only after ``settle_s`` into each episode. Returns
    {"episodes", "mean_episode_seconds", "fall_rate", "tracking", "rewards",
    "steps", "steps_per_s", "diverged_resets", "tracking_samples"}; episodes still
    running at the end count towards the episode seconds. One that ran the whole
    evaluation counts as an episode without a fall (so that a spec whose episodes
    outlast the evaluation is not read as falling every time); a shorter one, begun
    after an earlier episode ended, is left out of "episodes" and the fall rate.
    ``tracking_samples`` counts the (simulation, step) samples the tracking errors
    average; with none (every episode ended within ``settle_s``) they read 0.
    "per_simulation" holds each simulation's own "tracking" MAE [B, I], "falls" and
    "episodes" (for sweeps that give each simulation its own target).

    ``episode_metrics(trace, settle_steps)``, if given, is called once per episode
    (finished or cut off at the end) with {record name: [T] series} of the env's
    recorded labels (``Env(record=...)``); the rows come back as "episode_rows".
    """
    obs = env.reset()
    n_steps = int(round(seconds / env.ctrl_dt))
    settle = int(round(settle_s / env.ctrl_dt))
    t = np.zeros(env.nsim, int)
    lengths, falls = [], 0
    n_terms, n_items = len(env.term_names), len(env.item_labels)
    term_sum, sat_sum = np.zeros(n_terms), np.zeros(n_terms)
    err_sum, err_n = np.zeros(n_items), 0
    sim_err, sim_n = np.zeros((env.nsim, n_items)), np.zeros(env.nsim)
    sim_falls, sim_eps = np.zeros(env.nsim, int), np.zeros(env.nsim, int)
    names = env.record_names
    rec = np.zeros((n_steps, env.nsim, len(names)), np.float32) if episode_metrics else None
    first = np.zeros(env.nsim, int)  # step index where each simulation's episode began
    rows = []

    def close(sim: int, end: int) -> None:
        trace = {n: rec[first[sim]:end, sim, j] for j, n in enumerate(names)}
        rows.append(episode_metrics(trace, settle))

    start = time.perf_counter()
    for k in range(n_steps):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        t += 1
        term_sum += info["terms"].sum(0)
        sat_sum += rewards.satisfied(info["r_norm"]).sum(0)
        settled = t > settle
        err_sum += info["errors"][settled].sum(0)
        err_n += int(settled.sum())
        sim_err += np.where(settled[:, None], info["errors"], 0.0)
        sim_n += settled
        done = terminated | truncated
        falls += int(terminated.sum())
        sim_falls += terminated
        sim_eps += done
        lengths += list(t[done])
        t[done] = 0
        if rec is not None:
            rec[k] = info["recorded"]
            for sim in np.flatnonzero(done):
                close(sim, k + 1)
                first[sim] = k + 1
        if progress and (k + 1) % max(1, n_steps // 10) == 0:
            rate = (k + 1) * env.nsim / (time.perf_counter() - start)
            progress(f"step {k + 1}/{n_steps}  {rate:,.0f} steps/s  "
                     f"reward {float(reward.mean()):.3f}")
    elapsed = time.perf_counter() - start
    if rec is not None:
        for sim in np.flatnonzero(first < n_steps):  # episodes cut off by the end
            close(sim, n_steps)
    whole = t == n_steps  # never ended: ran the whole evaluation without a fall
    sim_eps += whole
    finished = len(lengths) + int(whole.sum())
    all_lengths = lengths + list(t[t > 0])
    samples = n_steps * env.nsim
    return {
        "episodes": finished,
        "mean_episode_seconds": float(np.mean(all_lengths) * env.ctrl_dt) if all_lengths else 0.0,
        "fall_rate": falls / finished if finished else 0.0,
        "tracking": {lab: {"mae": float(err_sum[i] / max(err_n, 1))}
                     for i, lab in enumerate(env.item_labels)},
        "rewards": {name: {"mean": float(term_sum[i] / samples),
                           "satisfied": float(sat_sum[i] / samples)}
                    for i, name in enumerate(env.term_names)},
        "steps": samples,
        "steps_per_s": samples / elapsed,
        "diverged_resets": env.diverged_resets,
        "tracking_samples": err_n,
        "per_simulation": {"tracking": sim_err / np.maximum(sim_n, 1)[:, None],
                           "tracking_samples": sim_n, "falls": sim_falls, "episodes": sim_eps},
        "episode_rows": rows,
    }
