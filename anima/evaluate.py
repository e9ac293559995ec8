"""``anima eval``: a trained policy's metrics (docs/using.md), and helpers that
``play`` and ``render`` share: ``--set`` holds and a run's environment.

The policy acts deterministically (``clip(mean, -1, 1)``) in ``--episodes``
simulations stepped together, each for ``--seconds`` of simulated time from a
fixed seed; an episode that ends early (a fall, the episode length) restarts at
once and is counted. Tracking errors count after :data:`SETTLE_S` into each
episode. ``--set LABEL=VALUE`` holds a real-time target fixed for the whole
run (a position's coordinates one at a time: ``LeftHand.z=1.4``); tracking
errors are then measured against the held value. ``--push F`` measures robustness:
every 2 s of each episode the root body gets F newtons for ``--push-duration``
(0.1 s) from a random horizontal direction, and the fall rate is the one under pushes
(the spec's own ``perturbations``, a training matter, are never applied here).
"""

from __future__ import annotations

import json
import sys
from typing import Iterable, Mapping

import numpy as np

from anima.errors import UsageError

SETTLE_S = 1.0
SEED = 0
PUSH_INTERVAL_S = 2.0  # --push: one push every this many seconds
PUSH_DURATION_S = 0.1  # --push-duration's default
CONTRACT_KEYS = ("episodes", "mean_episode_seconds", "fall_rate", "tracking", "rewards")


# -- --set ------------------------------------------------------------------

def _ranges(spec) -> dict[str, tuple[float, float]]:
    """Every settable name (scalar labels, position labels' coordinates) -> its trained range."""
    out = {}
    for item in spec.realtime_info:
        if item.generation != "random_during_episode":  # min/max are relative offsets there
            out[item.label] = (item.min, item.max)
    for item in spec.realtime_positions:
        for c, lo, hi in zip("xyz", item.min, item.max):
            if item.generation != "random_during_episode":
                out[f"{item.label}.{c}"] = (lo, hi)
    return out


def parse_holds(spec, assignments: Iterable[tuple[str, object]] | None,
                warn=None) -> dict[str, object]:
    """``--set`` pairs (label, value) -> ``Env.hold_targets``'s {channel or label: value}.

    A scalar label takes a number; a position label takes three numbers, or one
    coordinate at a time as ``LABEL.x`` / ``.y`` / ``.z``. Anything else is a
    one-line :class:`UsageError` naming the run's real-time labels. A value
    outside the range the policy was trained on is allowed, with a warning.
    """
    scalars = [i.label for i in spec.realtime_info]
    positions = [p.label for p in spec.realtime_positions]
    labels = scalars + positions
    known = (f"its real-time labels: {', '.join(labels)}" if labels
             else "this run has no real-time items")
    ranges = _ranges(spec)
    warn = warn or (lambda msg: print(f"warning: {msg}", file=sys.stderr))
    holds: dict[str, object] = {}
    for label, value in assignments or ():
        base, dot, coord = label.rpartition(".") if "." in label else (label, "", "")
        if label in scalars:
            if np.ndim(value) != 0:
                raise UsageError(f"--set {label}: a scalar takes one number")
            holds[label] = float(value)
        elif label in positions:
            vec = np.atleast_1d(np.asarray(value, float))
            if vec.shape != (3,):
                raise UsageError(f"--set {label}: a position takes x, y and z: {label}=X,Y,Z, or "
                                 f"one at a time as {label}.x=X {label}.y=Y {label}.z=Z")
            for c, v in zip("xyz", vec):
                holds[f"{label}.{c}"] = float(v)
        elif dot and base in positions and coord in ("x", "y", "z"):
            if np.ndim(value) != 0:
                raise UsageError(f"--set {label}: a coordinate takes one number")
            holds[label] = float(value)
        else:
            raise UsageError(f"--set {label}: not a real-time item of this run ({known})")
    for name, value in holds.items():
        lo, hi = ranges.get(name, (-np.inf, np.inf))
        if not lo <= value <= hi:
            warn(f"--set {name}={value:g} is outside the trained range {lo:g}..{hi:g}")
    return holds


def sweep_values(spec, name: str, n: int) -> np.ndarray:
    """``n`` targets evenly over ``name``'s trained range (``--sweep``), ends included."""
    ranges = _ranges(spec)
    if name not in ranges:
        known = ", ".join(ranges) or "none"
        raise UsageError(f"--sweep {name}: not a real-time scalar or position coordinate with a "
                         f"fixed range in this run (can sweep: {known})")
    lo, hi = ranges[name]
    return np.linspace(lo, hi, n) if n > 1 else np.array([(lo + hi) / 2])


def without_locks_default(spec) -> bool:
    """Whether a run of ``spec`` is evaluated (played, rendered) without its locks when
    nothing says otherwise: yes when its locks faded out in training (``lock_fade``)."""
    return spec.lock_fade is not None and bool(spec.locks)


def unlocked(spec, without_locks: bool | None = None):
    """``spec`` as a run's policy is evaluated with: without its locks (and their fade)
    if ``without_locks`` (None: :func:`without_locks_default`), else as it is."""
    if without_locks is None:
        without_locks = without_locks_default(spec)
    if without_locks and (spec.locks or spec.lock_fade is not None):
        return spec.model_copy(update={"locks": {}, "lock_fade": None})
    return spec


def tracked(result: dict) -> bool:
    """Whether an eval result measured any tracking error: with no tracking samples (every
    episode ended within the settling time) its errors read 0 without measuring anything."""
    return bool(np.any(result.get("tracking_samples", 1)))


def make_env(pol, nsim: int, holds: Mapping[str, float] | None = None, seed: int = SEED,
             record: tuple[str, ...] = (), perturbations=None, without_locks: bool | None = None):
    """The environment of a loaded policy's spec, holding ``holds`` at every reset;
    ``perturbations`` (pushes, :mod:`anima.perturb`) if given."""
    from anima.env import Env

    env = Env(unlocked(pol.spec, without_locks), nsim=nsim, seed=seed, record=record,
              perturbations=perturbations)
    env.hold_targets(dict(holds or {}))
    return env


# -- eval -------------------------------------------------------------------

def evaluate(pol, episodes: int = 16, seconds: float = 10.0,
             holds: Mapping[str, float] | None = None, settle_s: float = SETTLE_S,
             seed: int = SEED, progress=None, sweep: str | None = None,
             push: float | None = None, push_duration: float = PUSH_DURATION_S,
             without_locks: bool | None = None) -> dict:
    """The eval metrics of ``pol`` (a :class:`anima.policy.Policy`), plus details.

    ``episodes`` simulations run in parallel for ``seconds`` each; the result has
    the contract keys and "simulations", "seconds", "settle_s", "seed", "held",
    "step", "steps", "steps_per_s", "diverged_resets", "tracking_samples" (the
    samples the tracking errors average: with none, every episode ended within
    ``settle_s`` and the errors read 0), and the episode metrics of
    :mod:`anima.metrics`: "gait" always, "stairs" / "doors" in those scenes.

    ``sweep`` (a scalar label or ``Label.x``) holds simulation i at the i-th of
    ``episodes`` values spread evenly over the trained range; "sweep" then lists
    per value its tracking MAE (of the swept item), falls and episodes, and the
    worst and mean MAE over the values.

    ``push`` (newtons) pushes every simulation's root body every :data:`PUSH_INTERVAL_S`
    for ``push_duration`` s from a random horizontal direction (the seed's own
    stream: ``push=0`` gives plain eval's numbers); the fall rate is then the fall
    rate under pushes, and "push" says the force, duration, interval, body and the
    pushes applied.
    """
    from anima import metrics
    from anima.episodes import run as run_episodes

    char = pol.spec.character_desc
    pushes = _pushes(char, push, push_duration)

    values = None if sweep is None else sweep_values(pol.spec, sweep, episodes)
    holds = {**(holds or {}), **({} if sweep is None else {sweep: values})}
    if without_locks is None:
        without_locks = without_locks_default(pol.spec)
    env = make_env(pol, episodes, holds, seed, record=metrics.gait_labels(pol.spec),
                   perturbations=pushes, without_locks=without_locks)
    spec, dt = pol.spec, env.ctrl_dt
    try:
        out = run_episodes(env, pol.act, seconds, settle_s=settle_s, progress=progress,
                           episode_metrics=lambda tr, settle: metrics.episode_metrics(
                               tr, spec, dt, settle))
    finally:
        env.close()
    per = out.pop("per_simulation")
    out.update(metrics.summarize(out.pop("episode_rows")))
    if push is not None:
        out["push"] = {"force": float(push), "duration": float(push_duration),
                       "interval": PUSH_INTERVAL_S, "body": char.root,
                       "pushes": env.perturber.pushes}
    if values is not None:
        out["sweep"] = _sweep_result(sweep, values, per, env.item_labels)
        holds[sweep] = "sweep"
    out.update(simulations=episodes, seconds=seconds, settle_s=settle_s, seed=seed,
               held={k: (v if isinstance(v, str) else float(v)) for k, v in holds.items()},
               step=pol.step,
               locks=("none" if not pol.spec.locks else "removed" if without_locks else "held"),
               locks_faded=pol.spec.lock_fade is not None)
    return out


def _pushes(char, push: float | None, push_duration: float):
    """The perturbations of ``--push`` (None without it); one-line refusals."""
    from anima.perturb import eval_pushes

    if push is not None and not (push >= 0 and np.isfinite(push)):
        raise UsageError(f"--push: must be a finite force >= 0 N (got {push:g})")
    if not push_duration > 0:
        raise UsageError(f"--push-duration: must be > 0 s (got {push_duration:g})")
    return None if push is None else eval_pushes(char, push, push_duration, PUSH_INTERVAL_S)


def _sweep_result(sweep: str, values, per: dict, item_labels) -> dict:
    """Per swept value: the swept item's tracking MAE, falls and episodes; worst and mean."""
    mae = per["tracking"][:, item_labels.index(sweep.split(".")[0])]
    return {
        "label": sweep, "values": [float(v) for v in values],
        "mae": [float(m) for m in mae],
        "falls": [int(f) for f in per["falls"]],
        "episodes": [int(e) for e in per["episodes"]],
        "worst_mae": float(mae.max()),
        "mean_mae": float(mae.mean()),
    }


def format_table(result: dict) -> str:
    """The human-readable form of an :func:`evaluate` result (``anima eval`` without --json)."""
    lines = _summary_lines(result)
    if result.get("gait"):
        lines += _gait_lines(result["gait"])
    lines += _scene_lines(result)
    lines += _tracking_lines(result)
    lines += _reward_lines(result["rewards"])
    if "sweep" in result:
        lines += _sweep_lines(result["sweep"], result["settle_s"])
    return "\n".join(lines)


def _locks_line(result: dict) -> str:
    if result["locks"] == "held":
        return "  locks                 held, as in training"
    why = ("they faded out in training; --with-locks keeps them" if result.get("locks_faded")
           else "--without-locks")
    return f"  locks                 removed ({why})"


def _summary_lines(result: dict) -> list[str]:
    push = result.get("push")
    return [
        f"policy step {result['step']:,}: {result['simulations']} simulations x "
        f"{result['seconds']:g} s (seed {result['seed']})",
        *([_locks_line(result)] if result.get("locks", "none") != "none" else []),
        *([f"  pushes                {push['force']:g} N for {push['duration']:g} s every "
           f"{push['interval']:g} s on the {push['body']}, random horizontal directions "
           f"({push['pushes']} pushes)"] if push else []),
        f"  episodes finished     {result['episodes']}",
        f"  mean episode length   {result['mean_episode_seconds']:.2f} s",
        f"  fall rate             {result['fall_rate']:.1%}" + (" under pushes" if push else ""),
    ]


def _gait_lines(gait: dict) -> list[str]:
    """Contact correlation, lead, flight, phase offset and the footfall diagram."""
    if "pair_correlations" in gait:
        return _many_feet_lines(gait)
    corr = gait["contact_correlation"]
    lead = gait["lead_consistency"]
    lines = [
        "  foot contact L/R corr " + ("n/a" if corr is None else f"{corr:+.2f}")
        + f" ({gait['gait_episodes']} episodes), lead consistency "
        + ("n/a" if lead is None else f"{lead:.2f} ({gait['leading_foot'] or 'none'} leads, "
                                      f"{gait['touchdown_pairs']} pairs)")
        + f", flight {gait['flight_fraction']:.1%}"]
    if gait["phase_offset"] is not None:
        lines.append(f"  touchdown phase       {gait['phase_offset']:.2f} of a stride apart "
                     f"(0.5 alternating, 0 together; {gait['phase_strides']} strides)")
    if gait.get("steps_counted"):
        show = lambda x: "n/a" if x is None else f"{x:.1%}"  # noqa: E731
        lines.append(f"  step asymmetry L/R    time {show(gait['step_time_asymmetry'])}, length "
                     f"{show(gait['step_length_asymmetry'])} ({gait['steps_counted']} steps)")
    ff = gait["footfalls"]
    if ff["left"]:  # empty when every episode ended within the settling time
        lines.append(f"  footfalls             # on the ground, . in the air, one mark per "
                     f"{ff['step_s']:g} s ({len(ff['left']) * ff['step_s']:g} s after settling)")
        lines.append(f"    L {ff['left']}")
        lines.append(f"    R {ff['right']}")
    return lines


def _many_feet_lines(gait: dict) -> list[str]:
    """Every pair of feet's contact correlation, flight and a footfall line per foot."""
    lines = [f"  foot contact corr     ({gait['gait_episodes']} episodes), "
             f"flight {gait['flight_fraction']:.1%}"]
    lines += [f"    {pair.replace('|', ' / '):<40} " + ("n/a" if c is None else f"{c:+.2f}")
              for pair, c in gait["pair_correlations"].items()]
    ff = gait["feet_footfalls"]
    width = max(map(len, ff), default=0)
    if any(ff.values()):
        lines.append(f"  footfalls             # on the ground, . in the air, one mark per "
                     f"{gait['step_s']:g} s")
        lines += [f"    {foot:<{width}} {marks}" for foot, marks in ff.items()]
    return lines


def _scene_lines(result: dict) -> list[str]:
    """Means after settling, the scene's own counts, diverged resets and held targets."""
    lines = []
    if result.get("means"):
        lines.append("  means after settling  " + ", ".join(
            f"{k} {v:.3f}" for k, v in result["means"].items() if v is not None))
    if "stairs" in result:
        s = result["stairs"]
        lines.append(f"  steps climbed         mean {s['steps_climbed_mean']:.1f}, "
                     f"best {s['steps_climbed_max']}")
    if "doors" in result:
        d = result["doors"]
        lines.append(f"  openings passed       mean {d['openings_passed_mean']:.1f}, "
                     f"best {d['openings_passed_max']}")
    if result["diverged_resets"]:
        lines.append(f"  diverged resets       {result['diverged_resets']}")
    if result["held"]:
        held = ", ".join(f"{k}={v}" if isinstance(v, str) else f"{k}={v:g}"
                         for k, v in result["held"].items())
        lines.append(f"  held targets          {held}")
    return lines


def _tracking_lines(result: dict) -> list[str]:
    if not result["tracking"]:
        return []
    lines = [f"tracking (mean absolute error after {result['settle_s']:g} s):"]
    width = max(len(k) for k in result["tracking"])
    for label, row in result["tracking"].items():
        mae = (f"{row['mae']:.4f}" if result["tracking_samples"] else
               f"n/a (every episode ended within {result['settle_s']:g} s)")
        lines.append(f"  {label:<{width}}  {mae}")
    return lines


def _reward_lines(rewards: dict) -> list[str]:
    if not rewards:
        return []
    width = max(len(k) for k in rewards)
    lines = [f"rewards:  {'term':<{width}}  {'mean':>8}  satisfied"]
    for name, row in rewards.items():
        lines.append(f"          {name:<{width}}  {row['mean']:8.4f}  {row['satisfied']:8.1%}")
    return lines


def _sweep_lines(sweep: dict, settle_s: float) -> list[str]:
    lines = [f"sweep of {sweep['label']} (MAE after {settle_s:g} s, falls):"]
    for v, m, f in zip(sweep["values"], sweep["mae"], sweep["falls"]):
        lines.append(f"  {v:8.3f}  {m:.4f}  {f}")
    lines.append(f"  worst {sweep['worst_mae']:.4f}, mean {sweep['mean_mae']:.4f}")
    return lines


def cli(args) -> int:
    from anima import policy as policy_lib

    pol = policy_lib.load(args.run_dir)
    holds = parse_holds(pol.spec, args.set)
    if args.sweep is not None:
        sweep_values(pol.spec, args.sweep, 1)  # a bad label is a usage error before any work
    result = evaluate(pol, episodes=args.episodes, seconds=args.seconds, holds=holds,
                      sweep=args.sweep, seed=args.seed, push=getattr(args, "push", None),
                      push_duration=getattr(args, "push_duration", PUSH_DURATION_S),
                      without_locks=getattr(args, "without_locks", None))
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(format_table(result))
    return 0
