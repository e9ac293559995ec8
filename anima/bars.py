"""The bars of docs/results.md: what a preset's evaluation must show for its skill to
count as learned.

A preset is measured as docs/results.md measures it: ``anima eval RUN --sweep LABEL``
(LABEL: :func:`sweep_label`, the steered scalar; 16 ten-second episodes). :func:`judge`
gives the verdict on one such result; :func:`problem` says, before anything trains,
why the runs of a spec could not be judged under a bar's name.

The bar is chosen by the swept label, then by the preset's name: every evaluation that
sweeps CoMVelX is held to the speed bar (a quadruped's to its own), whatever its name;
the others by name (``squat``, ``hands``, ``stairs``, ``doors``, ``quadruped-trot``,
``quadruped-bound``) or by its start (``path...``, ``biped...``, ``kangaroo...``).
``gallop...`` is judged by eye; any other name has no bar.
"""

from __future__ import annotations

from typing import Callable

from anima.evaluate import tracked

# (the bar, the measured figure, met?: None where docs/results.md judges by eye)
Verdict = tuple[str, str, bool | None]


def sweep_label(spec) -> str | None:
    """The spec's first steered scalar with a fixed range (``eval --sweep``), if any."""
    return next((item.label for item in spec.realtime_info
                 if item.generation != "random_during_episode"), None)


def judge(name: str, result: dict, spec) -> Verdict:
    """The verdict of preset ``name``'s bar on an ``anima eval --json`` result. ``spec``
    is the preset's (the speed bar reads its CoMVelX range). An evaluation without
    tracking samples (every episode ended within the settling time: its errors read 0)
    meets no bar."""
    bar, measured, ok = _bar_of(name, (result.get("sweep") or {}).get("label"))(result, spec)
    if ok and not tracked(result):
        return bar, f"{measured}; no tracking samples (every episode ended early)", False
    return bar, measured, ok


def problem(name: str, spec) -> str | None:
    """Why the runs of ``spec``, measured as docs/results.md measures them, could not
    meet the bar of ``name`` (None: they can): a phrase to follow the name ("'gallop'
    has no bar to meet: ...")."""
    bar = _bar_of(name, sweep_label(spec))
    if bar is _runs_forward:
        return ("has no bar in docs/results.md (bars: any spec whose evaluation sweeps "
                "CoMVelX; squat, hands, stairs, doors, quadruped-trot, quadruped-bound; "
                "path..., biped..., kangaroo...)")
    if bar is _gallop:
        return "has no bar to meet: docs/results.md judges it by eye"
    need = _NEEDS.get(bar)
    return need(spec) if need else None


# -- the bars: (eval result, the preset's spec) -> Verdict -----------------------------

def _speed(r: dict, spec) -> Verdict:
    w = r["sweep"]["worst_mae"]
    top = _top_speed(spec)
    ok = w <= 0.4 and r["fall_rate"] <= 1 / 3 and r["sweep"]["values"][-1] >= top
    return f"every speed 0..{top:g} m/s within 0.4 m/s MAE, falls <= 1/3", \
        f"worst {w:.2f} m/s, mean {r['sweep']['mean_mae']:.2f} ({_within(r['sweep'], 0.4)})", ok


def _quadruped_speed(r: dict, spec) -> Verdict:
    """Every held speed within 25% of itself or 0.3 m/s, whichever is larger; falls <= 1/3."""
    sweep = r["sweep"]
    allowed = [max(0.25 * v, 0.3) for v in sweep["values"]]
    within = [m <= a for m, a in zip(sweep["mae"], allowed)]
    worst = max(m / a for m, a in zip(sweep["mae"], allowed))
    ok = all(within) and r["fall_rate"] <= 1 / 3
    return "every speed within 25% of itself or 0.3 m/s, falls <= 1/3", \
        (f"worst {worst:.2f} of its allowance, mean MAE {sweep['mean_mae']:.2f} m/s "
         f"({sum(within)}/{len(within)} values within)"), ok


def _trot(r: dict, spec) -> Verdict:
    pairs = (r.get("gait") or {}).get("pair_correlations")
    if not pairs:
        return _runs_forward(r, spec)
    diag = [pairs["toe_front_left|toe_back_right"], pairs["toe_front_right|toe_back_left"]]
    return "diagonal feet in phase: both diagonal contact correlations >= +0.5", \
        _pair_figures(pairs), all(c is not None and c >= 0.5 for c in diag)


def _bound(r: dict, spec) -> Verdict:
    pairs = (r.get("gait") or {}).get("pair_correlations")
    if not pairs:
        return _runs_forward(r, spec)
    lateral = [pairs["toe_front_left|toe_front_right"], pairs["toe_back_right|toe_back_left"]]
    return "twin feet together: front and hind pair contact correlations >= +0.5", \
        _pair_figures(pairs), all(c is not None and c >= 0.5 for c in lateral)


def _squat(r: dict, spec) -> Verdict:
    w = r["sweep"]["worst_mae"]
    return "pelvis height within 0.08 m over 0.4..1.0 m", \
        f"mean {r['sweep']['mean_mae']:.3f} m, worst {w:.3f} ({_within(r['sweep'], 0.08)})", w <= 0.08


def _hands(r: dict, spec) -> Verdict:
    track = _tracking(r)
    return "hands within 0.10 m", ", ".join(f"{k} {v:.3f} m" for k, v in track.items()), \
        max(track.values()) <= 0.10


def _path(r: dict, spec) -> Verdict:
    v = next(iter(_tracking(r).values()))
    return "pelvis within 0.5 m of the moving target", f"{v:.2f} m", v <= 0.5


def _biped(r: dict, spec) -> Verdict:
    corr = _correlation(r)
    return "L/R contact correlation <= -0.5", _show(corr), corr is not None and corr <= -0.5


def _kangaroo(r: dict, spec) -> Verdict:
    corr = _correlation(r)
    return "L/R contact correlation >= +0.5", _show(corr), corr is not None and corr >= 0.5


def _gallop(r: dict, spec) -> Verdict:
    lead = (r.get("gait") or {}).get("lead_consistency")
    return "one foot leads consistently", \
        f"lead consistency {'n/a' if lead is None else f'{lead:.2f}'}, corr {_show(_correlation(r))}", None


# stairs and doors: the mean over the episodes, not the best one, must reach the bar
def _stairs(r: dict, spec) -> Verdict:
    n = r["stairs"]["steps_climbed_mean"]
    return "at least 5 steps climbed (episode mean)", \
        f"mean {n:.1f}, best {r['stairs']['steps_climbed_max']}", n >= 5


def _doors(r: dict, spec) -> Verdict:
    n = r["doors"]["openings_passed_mean"]
    return "at least 2 openings passed (episode mean)", \
        f"mean {n:.1f}, best {r['doors']['openings_passed_max']}", n >= 2


def _runs_forward(r: dict, spec) -> Verdict:
    return "runs forward (no bar)", f"CoMVelX {(r.get('means') or {}).get('CoMVelX') or 0:.2f} m/s", None


_BY_NAME = {"quadruped-trot": _trot, "quadruped-bound": _bound, "squat": _squat,
            "hands": _hands, "stairs": _stairs, "doors": _doors}
_BY_START = (("path", _path), ("biped", _biped), ("kangaroo", _kangaroo), ("gallop", _gallop))


def _bar_of(name: str, swept: str | None) -> Callable[[dict, object], Verdict]:
    """The bar of preset ``name`` whose evaluation swept ``swept`` (None: no sweep)."""
    if swept == "CoMVelX":
        return _quadruped_speed if name.startswith("quadruped") else _speed
    if name in _BY_NAME:
        return _BY_NAME[name]
    return next((bar for start, bar in _BY_START if name.startswith(start)), _runs_forward)


# -- what a bar reads, and the spec that gives it --------------------------------------

def _needs_sweep(spec) -> str | None:
    return None if sweep_label(spec) else (
        "judges a sweep of a steered scalar: the spec has none with a fixed range")


def _needs_targets(spec) -> str | None:
    return None if spec.realtime_info or spec.realtime_positions else (
        "judges a tracking error: the spec has no real-time targets")


def _needs_scene(scene: str):
    def need(spec) -> str | None:
        return None if spec.scene.type == scene else (
            f"judges the {scene} scene's episodes: the spec's scene is {spec.scene.type}")
    return need


_NEEDS = {_squat: _needs_sweep, _hands: _needs_targets, _path: _needs_targets,
          _stairs: _needs_scene("stairs"), _doors: _needs_scene("doors")}


# -- the figures ------------------------------------------------------------------------

def _top_speed(spec) -> float:
    """The top of the spec's CoMVelX range (3 m/s for the Walker's velocity-run)."""
    return max(item.max for item in spec.realtime_info if item.label == "CoMVelX")


def _tracking(r: dict) -> dict:
    return {k: v["mae"] for k, v in r["tracking"].items()}


def _correlation(r: dict) -> float | None:
    return (r.get("gait") or {}).get("contact_correlation")


def _show(corr: float | None) -> str:
    return "n/a" if corr is None else f"{corr:+.2f}"


def _within(sweep: dict, bar: float) -> str:
    """The swept values tracked within ``bar``: "k/n values, lo..hi" (the widest run)."""
    ok = [m <= bar for m in sweep["mae"]]
    best, cur = (0, -1), None
    for i, good in enumerate(ok + [False]):
        if good and cur is None:
            cur = i
        if not good and cur is not None:
            if i - cur > best[1] - best[0] + 1:
                best = (cur, i - 1)
            cur = None
    span = (f"{sweep['values'][best[0]]:g}..{sweep['values'][best[1]]:g}"
            if best[1] >= best[0] else "none")
    return f"{sum(ok)}/{len(ok)} values within, widest run {span}"


def _pair_figures(pairs: dict) -> str:
    short = lambda p: p.replace("toe_", "").replace("front_", "F").replace("back_", "H") \
        .replace("left", "L").replace("right", "R")  # noqa: E731
    return ", ".join(f"{short(p).replace('|', '-')} {c:+.2f}" for p, c in pairs.items()
                     if c is not None)
