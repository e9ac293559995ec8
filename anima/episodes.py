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
    n_steps = int(round(seconds / env.ctrl_dt))
    meter = _Meter(env, n_steps, int(round(settle_s / env.ctrl_dt)), episode_metrics)
    obs = env.reset()
    start = time.perf_counter()
    for k in range(n_steps):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        meter.record(k, terminated, truncated, info)
        if progress and (k + 1) % max(1, n_steps // 10) == 0:
            rate = (k + 1) * env.nsim / (time.perf_counter() - start)
            progress(f"step {k + 1}/{n_steps}  {rate:,.0f} steps/s  "
                     f"reward {float(reward.mean()):.3f}")
    return meter.result(time.perf_counter() - start)


class _Meter:
    """The sums :func:`run` reports, step by step."""

    def __init__(self, env, n_steps: int, settle: int, episode_metrics):
        b, n_terms, n_items = env.nsim, len(env.term_names), len(env.item_labels)
        self.env, self.n_steps, self.settle = env, n_steps, settle
        self.t = np.zeros(b, int)              # control steps into each episode
        self.lengths: list[int] = []           # of the episodes that ended
        self.falls = 0
        self.term_sum, self.sat_sum = np.zeros(n_terms), np.zeros(n_terms)
        self.err_sum, self.err_n = np.zeros(n_items), 0
        self.sim_err, self.sim_n = np.zeros((b, n_items)), np.zeros(b)
        self.sim_falls, self.sim_eps = np.zeros(b, int), np.zeros(b, int)
        self.episode_metrics = episode_metrics
        self.rec = (np.zeros((n_steps, b, len(env.record_names)), np.float32)
                    if episode_metrics else None)
        self.first = np.zeros(b, int)  # step index where each simulation's episode began
        self.rows: list[dict] = []

    def record(self, k: int, terminated, truncated, info) -> None:
        """Step ``k``'s outcome (before its resets, as Env.step reports it)."""
        self.t += 1
        self.term_sum += info["terms"].sum(0)
        self.sat_sum += rewards.satisfied(info["r_norm"]).sum(0)
        settled = self.t > self.settle
        self.err_sum += info["errors"][settled].sum(0)
        self.err_n += int(settled.sum())
        self.sim_err += np.where(settled[:, None], info["errors"], 0.0)
        self.sim_n += settled
        done = terminated | truncated
        self.falls += int(terminated.sum())
        self.sim_falls += terminated
        self.sim_eps += done
        self.lengths += list(self.t[done])
        self.t[done] = 0
        if self.rec is not None:
            self.rec[k] = info["recorded"]
            for sim in np.flatnonzero(done):
                self._close(sim, k + 1)
                self.first[sim] = k + 1

    def _close(self, sim: int, end: int) -> None:
        names = self.env.record_names
        trace = {n: self.rec[self.first[sim]:end, sim, j] for j, n in enumerate(names)}
        self.rows.append(self.episode_metrics(trace, self.settle))

    def result(self, elapsed: float) -> dict:
        env, t, n_steps = self.env, self.t, self.n_steps
        if self.rec is not None:
            for sim in np.flatnonzero(self.first < n_steps):  # episodes cut off by the end
                self._close(sim, n_steps)
        whole = t == n_steps  # never ended: ran the whole evaluation without a fall
        self.sim_eps += whole
        finished = len(self.lengths) + int(whole.sum())
        all_lengths = self.lengths + list(t[t > 0])
        samples = n_steps * env.nsim
        return {
            "episodes": finished,
            "mean_episode_seconds": (float(np.mean(all_lengths) * env.ctrl_dt)
                                     if all_lengths else 0.0),
            "fall_rate": self.falls / finished if finished else 0.0,
            "tracking": {lab: {"mae": float(self.err_sum[i] / max(self.err_n, 1))}
                         for i, lab in enumerate(env.item_labels)},
            "rewards": {name: {"mean": float(self.term_sum[i] / samples),
                               "satisfied": float(self.sat_sum[i] / samples)}
                        for i, name in enumerate(env.term_names)},
            "steps": samples,
            "steps_per_s": samples / elapsed,
            "diverged_resets": env.diverged_resets,
            "tracking_samples": self.err_n,
            "per_simulation": {"tracking": self.sim_err / np.maximum(self.sim_n, 1)[:, None],
                               "tracking_samples": self.sim_n, "falls": self.sim_falls,
                               "episodes": self.sim_eps},
            "episode_rows": self.rows,
        }
