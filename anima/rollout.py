"""Run a policy in an :class:`anima.env.Env` and collect DESIGN §6's eval metrics."""

from __future__ import annotations

import time
from typing import Callable

import numpy as np


def hold_pose_action(env) -> np.ndarray:
    """The policy action [A] whose PD targets are the initial pose, at full strength."""
    st = env.static
    pose = env.layout.qpos0[env.layout.dof_qpos_adr]
    unit = (pose - st.dof_lo) / (st.dof_hi - st.dof_lo)
    full = np.concatenate([2.0 * unit - 1.0, np.ones(len(env.spec.character_desc.joints))])
    return st.actions.reduce(full.astype(np.float32))


def run(env, policy: Callable[[np.ndarray], np.ndarray], seconds: float,
        settle_s: float = 1.0, progress: Callable[[str], None] | None = None) -> dict:
    """Step every simulation for ``seconds`` of simulated time under ``policy``.

    Tracking errors count only after ``settle_s`` into each episode. Returns
    {"episodes", "mean_episode_seconds", "fall_rate", "tracking", "rewards",
    "steps", "steps_per_s", "diverged_resets", "tracking_samples"}; episodes still
    running at the end count towards the episode seconds but not as falls.
    ``tracking_samples`` counts the (simulation, step) samples the tracking errors
    average; with none (every episode ended within ``settle_s``) they read 0.
    """
    obs = env.reset()
    n_steps = int(round(seconds / env.ctrl_dt))
    settle = int(round(settle_s / env.ctrl_dt))
    t = np.zeros(env.nsim, int)
    lengths, falls = [], 0
    n_terms, n_items = len(env.term_names), len(env.item_labels)
    term_sum, sat_sum = np.zeros(n_terms), np.zeros(n_terms)
    err_sum, err_n = np.zeros(n_items), 0
    start = time.perf_counter()
    for k in range(n_steps):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        t += 1
        term_sum += info["terms"].sum(0)
        sat_sum += (info["r_norm"] >= 1.0 - 1e-6).sum(0)
        settled = t > settle
        err_sum += info["errors"][settled].sum(0)
        err_n += int(settled.sum())
        done = terminated | truncated
        falls += int(terminated.sum())
        lengths += list(t[done])
        t[done] = 0
        if progress and (k + 1) % max(1, n_steps // 10) == 0:
            rate = (k + 1) * env.nsim / (time.perf_counter() - start)
            progress(f"step {k + 1}/{n_steps}  {rate:,.0f} steps/s  "
                     f"reward {float(reward.mean()):.3f}")
    elapsed = time.perf_counter() - start
    finished = len(lengths)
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
    }
