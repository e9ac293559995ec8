"""The numbers a comparison reads from eval results, and their tables.

:func:`headline` picks the compared numbers out of one ``anima eval --json`` result,
:func:`summarize` gives each one's mean and spread over seeds (keeping every seed's
value in its place), :func:`summarize_time_to_bar` the same of an until_bar sweep's
times to the bar, :func:`head_to_head` is the markdown of a compare table (columns:
the variants) and :func:`sweep_markdown` the tables of a sweep: one per variant (a
column per evaluation; with until_bar, its time to the bar first), then one
head-to-head per evaluation (and one of the times to the bar);
``benchmarks/results.py table`` prints the compare tables of docs/results/ with it.
"""

from __future__ import annotations

from typing import Iterable

import numpy as np

from anima.evaluate import tracked

GAIT_KEYS = ("contact_correlation", "lead_consistency", "phase_offset", "flight_fraction",
             "step_time_asymmetry", "step_length_asymmetry")

# (key, what it is, format) of the rows a table prints, in this order; other keys
# (another label's tracking error or mean) follow, in their own order
TABLE_ROWS = (
    ("sweep_mean_mae", "speed MAE over the sweep, mean (m/s)", "{:.3f}"),
    ("sweep_worst_mae", "speed MAE over the sweep, worst value (m/s)", "{:.3f}"),
    ("mae/CoMVelX", "speed MAE (m/s)", "{:.3f}"),
    ("fall_rate", "falls (fraction of finished episodes)", "{:.2f}"),
    ("episode_s", "mean episode (s)", "{:.1f}"),
    ("mean/CoMVelX", "forward speed (m/s)", "{:.2f}"),
    ("mean/HeadHeightRelFeet", "head height above the feet (m)", "{:.2f}"),
    ("mean/TorsoUpright", "torso uprightness (cos of tilt)", "{:.2f}"),
    ("mean/ArmAngVelSumMag", "arm angular speed (rad/s, 4 segments)", "{:.1f}"),
    ("mean/AngVelSumMag", "whole-body angular speed (rad/s)", "{:.1f}"),
    ("contact_correlation", "L/R foot-contact correlation", "{:+.2f}"),
    ("phase_offset", "touchdown phase offset (0.5 alternating, 0 together)", "{:.2f}"),
    ("lead_consistency", "lead consistency (1: the same foot lands first every stride)", "{:.2f}"),
    ("flight_fraction", "time with both feet off the ground (fraction)", "{:.2f}"),
    ("step_time_asymmetry", "step-time asymmetry L/R (0: symmetric)", "{:.2f}"),
    ("step_length_asymmetry", "step-length asymmetry L/R (0: symmetric, 2: opposite signs)", "{:.2f}"),
)
OTHER_FORMAT = "{:.3g}"
# (key, what it is, format) of the time-to-bar rows: each trial's figure where it met its bar
TIME_TO_BAR_ROWS = (
    ("step", "decisions to the bar", "{:,.0f}"),
    ("train_min", "training minutes to the bar", "{:.1f}"),
)


def headline(result: dict) -> dict:
    """The numbers a head-to-head compares, from one eval result; its tracking errors
    are None (a table's "–") where it measured none (:func:`anima.evaluate.tracked`)."""
    row = {"fall_rate": result["fall_rate"], "episode_s": result["mean_episode_seconds"]}
    errors = {f"mae/{k}": v["mae"] for k, v in result["tracking"].items()}
    if "sweep" in result:
        errors.update(sweep_worst_mae=result["sweep"]["worst_mae"],
                      sweep_mean_mae=result["sweep"]["mean_mae"])
    row.update(errors if tracked(result) else dict.fromkeys(errors))
    for k, v in (result.get("means") or {}).items():
        row[f"mean/{k}"] = v
    gait = result.get("gait") or {}
    for k in GAIT_KEYS:
        row[k] = gait.get(k)
    return row


def summarize(runs: dict[str, list]) -> dict:
    """Per key: mean and spread over the runs with a value, and every run (None where
    that seed has no value, so that each run keeps its seed's place)."""
    summary = {}
    for k, row in runs.items():
        vals = [v for v in row if v is not None]
        if vals:
            summary[k] = {"mean": float(np.mean(vals)), "std": float(np.std(vals)), "runs": row}
    return summary


def summarize_rows(rows: Iterable[dict | None]) -> dict:
    """:func:`summarize` of headline rows, one per seed (None: that seed has none)."""
    rows = list(rows)
    keys = sorted({k for r in rows if r for k in r})
    return summarize({k: [r.get(k) if r else None for r in rows] for k in keys})


def summarize_time_to_bar(runs: list[dict | None]) -> dict:
    """Each seed's time to the bar (:func:`anima.sweep.trial.time_to_bar`; None: the
    trial did not finish) and, over the seeds that met it, the mean and spread of the
    decisions ("step") and the training minutes ("train_min") to it."""
    met = [r if r is not None and r["met"] else None for r in runs]
    return {"bar": next((r["bar"] for r in runs if r is not None), None),
            "met": sum(r is not None for r in met),
            "finished": sum(r is not None for r in runs),
            **summarize({"step": [None if r is None else r["step"] for r in met],
                         "train_min": [None if r is None else r["train_s"] / 60 for r in met]}),
            "runs": [None if r is None else {k: r[k] for k in ("met", "step", "train_s",
                                                               "trained_to")} for r in runs]}


def bar_verdict(run: dict) -> str:
    """One trial's time to the bar in words."""
    if run["trained_to"] is None:
        return "no evaluation yet"
    if run["met"]:
        return (f"met its bar at {run['step']:,} decisions, "
                f"{run['train_s'] / 60:.1f} min of training")
    return (f"bar not met by {run['trained_to']:,} decisions, "
            f"{run['train_s'] / 60:.1f} min of training")


def bar_cell(summary: dict, key: str, fmt: str) -> str:
    """"mean ± std (each seed's)" of a time-to-bar row: a seed that did not meet the bar
    reads "not met by N" (decisions) or "not met in M" (minutes), one that did not
    finish "–"; the mean is "–" when no seed met it."""
    def one(run: dict | None) -> str:
        if run is None:
            return "–"
        if not run["met"]:
            return (f"not met by {run['trained_to']:,}" if key == "step"
                    else f"not met in {fmt.format(run['train_s'] / 60)}")
        return fmt.format(run["step"] if key == "step" else run["train_s"] / 60)

    stat = summary.get(key)
    mean = "–" if stat is None else f"{fmt.format(stat['mean'])} ± {fmt.format(stat['std'])}"
    return f"{mean} ({', '.join(one(r) for r in summary['runs'])})"


def rows_of(summaries: Iterable[dict]) -> list[tuple[str, str, str]]:
    """(key, what, format) of every row that some summary has: TABLE_ROWS' order, then
    the other keys in sorted order."""
    summaries = list(summaries)
    have = {k for s in summaries for k in s}
    known = [r for r in TABLE_ROWS if r[0] in have]
    named = {r[0] for r in TABLE_ROWS}
    return known + [(k, k, OTHER_FORMAT) for k in sorted(have - named)]


def cell(row: dict | None, fmt: str) -> str:
    """"mean ± std (each run)", or "–" without a value."""
    if row is None:
        return "–"
    runs = ", ".join("–" if v is None else fmt.format(v) for v in row["runs"])
    return f"{fmt.format(row['mean'])} ± {row['std']:.2g} ({runs})"


def head_to_head(table: dict, rows: Iterable[tuple[str, str, str]] = TABLE_ROWS) -> str:
    """A compare table ({"steps", "seeds", "presets": {name: summary}}) in markdown:
    a column per preset (variant), mean ± std over seeds then each run."""
    names = list(table["presets"])
    lines = [f"| {table['steps']:,} decisions, {table['seeds']} seeds | " + " | ".join(names)
             + " |", "| --- |" + " ---: |" * len(names)]
    for key, what, fmt in rows:
        cells = [cell(table["presets"][name].get(key), fmt) for name in names]
        if any(c != "–" for c in cells):
            lines.append(f"| {what} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def compare_table(table: dict, eval_name: str) -> dict:
    """One evaluation of a sweep's table as a compare table (the variants its presets)."""
    return {"steps": table["steps"], "seeds": table["seeds"], "seed_ids": table["seed_ids"],
            "presets": {name: v["evals"].get(eval_name, {})
                        for name, v in table["variants"].items()}}


def variant_markdown(name: str, variant: dict, evals: list[str], steps: int,
                     seed_ids: list[int]) -> str:
    """One variant's table: a row per metric, a column per evaluation."""
    summaries = [variant["evals"].get(e, {}) for e in evals]
    seeds = ", ".join(str(s) for s in seed_ids)
    lines = [f"### {name}", "",
             f"{steps:,} decisions, {'seeds' if len(seed_ids) > 1 else 'seed'} {seeds}: mean ± "
             "standard deviation over the seeds "
             "(each seed's value)" + (f"; not finished: {', '.join(variant['missing'])}"
                                      if variant.get("missing") else ""), ""]
    if "time_to_bar" in variant:
        lines += [time_to_bar_markdown(variant["time_to_bar"]), ""]
    lines += ["| metric | " + " | ".join(evals) + " |", "| --- |" + " ---: |" * len(evals)]
    for key, what, fmt in rows_of(summaries):
        lines.append(f"| {what} | " + " | ".join(cell(s.get(key), fmt) for s in summaries) + " |")
    return "\n".join(lines)


def time_to_bar_markdown(summary: dict) -> str:
    """One variant's time to the bar: its bar, the seeds that met it, and a row per
    :data:`TIME_TO_BAR_ROWS` (the mean ± std over the seeds that met it)."""
    lines = [f"| time to the bar ({summary['bar'] or 'not evaluated'}): met by "
             f"{summary['met']} of {len(summary['runs'])} | mean ± std over those that met it "
             "(each seed's) |", "| --- | ---: |"]
    lines += [f"| {what} | {bar_cell(summary, key, fmt)} |" for key, what, fmt in TIME_TO_BAR_ROWS]
    return "\n".join(lines)


def time_to_bar_head_to_head(table: dict) -> str:
    """The variants' times to the bar side by side (a column per variant)."""
    names = list(table["variants"])
    summaries = [table["variants"][n]["time_to_bar"] for n in names]
    every = table["until_bar"]["every"]
    lines = [f"| {table['steps']:,} decisions at most, an evaluation every {every:,} | "
             + " | ".join(names) + " |", "| --- |" + " ---: |" * len(names),
             "| met the bar (seeds) | " + " | ".join(
                 f"{s['met']} of {len(s['runs'])}" for s in summaries) + " |"]
    lines += [f"| {what} | " + " | ".join(bar_cell(s, key, fmt) for s in summaries) + " |"
              for key, what, fmt in TIME_TO_BAR_ROWS]
    return "\n".join(lines)


def sweep_markdown(table: dict) -> str:
    """The markdown of a sweep's table.json: a table per variant, then (with several
    variants) a head-to-head of the times to the bar (with until_bar) and one per
    evaluation."""
    evals = list(table["evals"])
    out = [f"## Sweep {table['sweep']}", ""]
    for name, variant in table["variants"].items():
        out += [variant_markdown(name, variant, evals, table["steps"], table["seed_ids"]), ""]
    if len(table["variants"]) > 1:
        if "until_bar" in table:
            out += ["### time to the bar: head to head", "", time_to_bar_head_to_head(table), ""]
        for e in evals:
            compare = compare_table(table, e)
            out += [f"### {e}: head to head", "",
                    head_to_head(compare, rows_of(compare["presets"].values())), ""]
    if table.get("failed"):
        out += [f"Failed trials (left out): {', '.join(table['failed'])}", ""]
    return "\n".join(out).rstrip() + "\n"
