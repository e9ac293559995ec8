"""Adversarial actions at scale: every DoF target flipping between its limits each
control step at full strength, N simulations for S seconds of simulated time, on one
character; counts the non-finite observations and rewards (must be 0) and the
divergences (each reset at once).

    python benchmarks/adversarial.py [--character walker] [--sims 1024] [--seconds 600]
        [--state FILE] [--save-every STEPS]

The issue's scale (1024 simulations x 10 minutes) is hours of a 2-core machine, so the
run saves its whole state (the environment's exact state, the action signs, the
counts) to ``--state`` (runs/adversarial-CHARACTER-SIMSxSECONDS.pkl) every
``--save-every`` control steps: the same command continues where it stopped, as if
never interrupted. A finished run prints its result again.
"""

from __future__ import annotations

import argparse
import pickle
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from anima import spec as spec_lib  # noqa: E402
from anima.env import Env  # noqa: E402
from anima.ppo.checkpoint import write_atomic  # noqa: E402

SAVE_EVERY = 2000  # control steps between saved states (50 s of simulated time)


def flipping_env(character: str, sims: int) -> tuple[Env, np.ndarray]:
    """The environment (episodes of 10 s, no early termination) and which action slots
    are strengths (held at +1: full strength)."""
    spec = spec_lib.from_dict({
        "character": character,
        "realtime_info": [{"label": "CoMVelX", "min": 0.0, "max": 1.0}],
        "termination": {"ground_contact": False, "head_below": None, "max_seconds": 10.0}})
    env = Env(spec, sims, seed=0)
    strength = np.array([n.endswith("_strength") for n in env.static.actions.names])
    return env, strength


def fresh(env: Env) -> dict:
    """The run's state before its first step."""
    obs = env.reset()
    sign = np.random.default_rng(0).choice([-1.0, 1.0], size=(env.nsim, env.action_dim))
    return {"step": 0, "sign": sign.astype(np.float32), "elapsed_s": 0.0,
            "bad_obs": int((~np.isfinite(obs)).sum()), "bad_reward": 0}


def save(path: Path, env: Env, run: dict) -> None:
    write_atomic(path, pickle.dumps({"run": run, "env": env.get_state()}))


def load(path: Path, env: Env, settings: dict) -> dict:
    saved = pickle.loads(path.read_bytes())
    if saved["run"]["settings"] != settings:
        raise SystemExit(f"error: {path} holds a run of {saved['run']['settings']}, not "
                         f"{settings}: give another --state")
    env.reset()
    env.set_state(saved["env"])
    return saved["run"]


def report(run: dict, env: Env, steps: int) -> str:
    s = run["settings"]
    return (f"{s['character']}: {s['sims']} simulations x {s['seconds']:g} s simulated "
            f"({steps * s['sims']:,} control steps) in {run['elapsed_s']:.0f} s: "
            f"{run['bad_obs']} non-finite observation values, {run['bad_reward']} non-finite "
            f"rewards, {env.diverged_resets} divergences reset")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--character", default="walker")
    ap.add_argument("--sims", type=int, default=1024)
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument("--state", type=Path, default=None)
    ap.add_argument("--save-every", type=int, default=SAVE_EVERY)
    args = ap.parse_args(argv)
    settings = {"character": args.character, "sims": args.sims, "seconds": args.seconds}
    path = args.state or ROOT / "runs" / (
        f"adversarial-{args.character}-{args.sims}x{args.seconds:g}.pkl")
    env, strength = flipping_env(args.character, args.sims)
    steps = int(args.seconds / env.ctrl_dt)
    if path.exists():
        run = load(path, env, settings)
        print(f"continuing {path} at step {run['step']:,}/{steps:,}", flush=True)
    else:
        run = {**fresh(env), "settings": settings}
        path.parent.mkdir(parents=True, exist_ok=True)
    start = began = time.perf_counter()
    first = run["step"]
    while run["step"] < steps:
        run["sign"] = -run["sign"]
        obs, reward, *_ = env.step(np.where(strength, 1.0, run["sign"]).astype(np.float32))
        run["bad_obs"] += int((~np.isfinite(obs)).sum())
        run["bad_reward"] += int((~np.isfinite(reward)).sum())
        run["step"] += 1
        if run["step"] % args.save_every == 0 or run["step"] == steps:
            now = time.perf_counter()
            run["elapsed_s"] += now - start
            start = now
            save(path, env, run)
            rate = (run["step"] - first) / (now - began)  # this process's steps per second
            eta = f", ETA {(steps - run['step']) / rate / 60:.0f} min"
            print(f"step {run['step']:,}/{steps:,}  diverged resets {env.diverged_resets}, "
                  f"non-finite {run['bad_obs']} obs / {run['bad_reward']} rewards{eta}",
                  flush=True)
    print(report(run, env, steps), flush=True)
    return 0 if run["bad_obs"] == 0 and run["bad_reward"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
