"""Reproduce the seed's chapter 5 (docs/results.md): train, evaluate and plot presets.

    python benchmarks/results.py train NAME [NAME ...] [--steps N] [--runs DIR]
    python benchmarks/results.py eval  NAME [NAME ...] [--runs DIR] [--out docs/results]
    python benchmarks/results.py plot  NAME [NAME ...] [--runs DIR] [--out docs/results]
    python benchmarks/results.py ship  NAME [NAME ...] [--runs DIR]
    python benchmarks/results.py report NAME [NAME ...] [--out docs/results]
    python benchmarks/results.py table docs/results/compare-NAME1-NAME2.json

``train`` runs ``anima train presets/NAME.yaml --run-dir RUNS/NAME`` (resuming
when the run directory has a checkpoint) and appends the wall time, steps and
cores to RUNS/NAME/wall.jsonl. ``eval`` runs ``anima eval`` with the preset's
measurement (a sweep of the steered scalar where the preset has one,
see :func:`sweep_label`) over 16 ten-second episodes and writes OUT/NAME.json.
``plot`` draws OUT/NAME.png from metrics.jsonl (reward, episode length, each
tracking error, each reward term's satisfied fraction). ``ship`` copies the run's
newest checkpoint, spec and metrics into ``presets/NAME/`` (a run directory
``anima play`` and the studio open without training). NAME is a preset, or
a head-to-head variant in benchmarks/variants/NAME.yaml. ``table`` prints a compare
JSON (docs/results/compare-*.json) as a markdown table: mean ± standard deviation
over the seeds, then each run. Head-to-heads (several presets, several seeds) are
``anima sweep`` files in benchmarks/sweeps/ (docs/sweeps.md).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ANIMA = [sys.executable, "-m", "anima.cli"]

def spec_path(name: str) -> Path:
    """presets/NAME.yaml, or benchmarks/variants/NAME.yaml for a head-to-head variant."""
    preset = ROOT / "presets" / f"{name}.yaml"
    variant = ROOT / "benchmarks" / "variants" / f"{name}.yaml"
    return variant if variant.exists() and not preset.exists() else preset


def sweep_label(name: str) -> str | None:
    """The preset's first steered scalar with a fixed range (``eval --sweep``), if any."""
    from anima import bars
    from anima import spec as spec_lib

    return bars.sweep_label(spec_lib.load(spec_path(name)))


def _run_dir(args, name: str) -> Path:
    return Path(args.runs) / name


def cmd_train(args) -> int:
    for name in args.names:
        run = _run_dir(args, name)
        start = time.time()
        rc = _train_one(name, run, args.steps, args.seed)
        run.mkdir(parents=True, exist_ok=True)
        with open(run / "wall.jsonl", "a") as f:
            f.write(json.dumps({"started": start, "wall_s": time.time() - start, "rc": rc,
                                "steps_arg": args.steps, "cores": os.cpu_count()}) + "\n")
        if rc != 0:
            return rc
    return 0


def cmd_eval(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in args.names:
        result = _eval_cached(name, _run_dir(args, name), args.episodes)
        if result is None:
            return 1
        walls = _run_dir(args, name) / "wall.jsonl"
        if walls.exists():
            rows = [json.loads(line) for line in walls.read_text().splitlines() if line.strip()]
            result["training_wall_s"] = sum(r["wall_s"] for r in rows)
            result["training_cores"] = rows[-1]["cores"]
        elif (_run_dir(args, name) / "metrics.jsonl").exists():  # a sweep's trial: no wall.jsonl
            last = (_run_dir(args, name) / "metrics.jsonl").read_text().splitlines()[-1]
            result["training_wall_s"] = json.loads(last)["elapsed_s"]
            result["training_cores"] = os.cpu_count()
        (out / f"{name}.json").write_text(json.dumps(result, indent=2) + "\n")
        print(f"{name}: wrote {out / (name + '.json')}")
    return 0


def series(rows: list[dict], key: str):
    pts = [(r["step"], r[key]) for r in rows if key in r and r[key] is not None]
    return [p[0] for p in pts], [p[1] for p in pts]


def cmd_plot(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in args.names:
        path = _run_dir(args, name) / "metrics.jsonl"
        rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
        keys = rows[-1].keys() if rows else ()
        panels = [("Environment/Cumulative Reward", "reward per episode"),
                  ("Environment/Episode Length", "episode length (steps)")]
        panels += [(k, k.split("/", 1)[1] + " error") for k in keys if k.startswith("Tracking/")]
        sat = [k for k in keys if k.startswith("Rewards/") and k.endswith("/satisfied")]
        fig, axes = plt.subplots(1, len(panels) + (1 if sat else 0),
                                 figsize=(3.2 * (len(panels) + (1 if sat else 0)), 2.6))
        axes = list(axes) if hasattr(axes, "__len__") else [axes]
        for ax, (key, title) in zip(axes, panels):
            x, y = series(rows, key)
            ax.plot([v / 1e6 for v in x], y, lw=1.2)
            ax.set_title(title, fontsize=9)
            ax.set_xlabel("steps (M)", fontsize=8)
            ax.tick_params(labelsize=7)
        if sat:
            ax = axes[-1]
            for key in sat:
                x, y = series(rows, key)
                ax.plot([v / 1e6 for v in x], y, lw=1.0, label=key.split("/")[1])
            ax.set_title("satisfied fraction per term", fontsize=9)
            ax.set_xlabel("steps (M)", fontsize=8)
            ax.set_ylim(-0.02, 1.02)
            ax.tick_params(labelsize=7)
            ax.legend(fontsize=6)
        fig.suptitle(name, fontsize=10)
        fig.tight_layout()
        fig.savefig(out / f"{name}.png", dpi=90)
        plt.close(fig)
        print(f"{name}: wrote {out / (name + '.png')}")
    return 0


def cmd_ship(args) -> int:
    """Copy a trained run into presets/NAME/: spec.yaml, metrics.jsonl, one checkpoint."""
    for name in args.names:
        run = _run_dir(args, name)
        ckpts = sorted((run / "checkpoints").glob("*.ckpt"))
        if not ckpts:
            print(f"{name}: no checkpoint in {run}", file=sys.stderr)
            return 2
        dest = ROOT / "presets" / name
        tmp = dest.with_name(dest.name + ".tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        (tmp / "checkpoints").mkdir(parents=True)
        shutil.copy2(run / "spec.yaml", tmp / "spec.yaml")
        shutil.copy2(run / "metrics.jsonl", tmp / "metrics.jsonl")
        shutil.copy2(ckpts[-1], tmp / "checkpoints" / ckpts[-1].name)
        shutil.rmtree(dest, ignore_errors=True)
        tmp.rename(dest)
        size = sum(p.stat().st_size for p in dest.rglob("*") if p.is_file())
        print(f"{name}: shipped {ckpts[-1].name} to {dest} ({size / 1e6:.1f} MB)")
    return 0


def _train_one(name: str, run: Path, steps, seed) -> int:
    cmd = ANIMA + ["train", str(spec_path(name)), "--run-dir", str(run)]
    if steps:
        cmd += ["--steps", str(steps)]
    if seed is not None:
        cmd += ["--seed", str(seed)]
    if (run / "checkpoints").is_dir() and any((run / "checkpoints").iterdir()):
        cmd.append("--resume")
    print("+", " ".join(cmd), flush=True)
    return subprocess.call(cmd)


def _eval_cached(name: str, run: Path, episodes: int) -> dict | None:
    """``_eval_one``, kept in RUN/eval.json and reused while no newer checkpoint or
    ``done`` marker exists (a copied run keeps its evaluation)."""
    cached = run / "eval.json"
    marks = [p.stat().st_mtime for p in [run / "done", *(run / "checkpoints").glob("*.ckpt")]
             if p.exists()]
    if cached.exists() and cached.stat().st_mtime >= max(marks, default=0.0):
        res = json.loads(cached.read_text())
        if res.get("simulations", episodes) == episodes:
            return res
    res = _eval_one(name, run, episodes)
    if res is not None:
        cached.write_text(json.dumps(res, indent=2) + "\n")
    return res


def _eval_one(name: str, run: Path, episodes: int) -> dict | None:
    cmd = ANIMA + ["eval", str(run), "--episodes", str(episodes), "--seconds", "10", "--json"]
    if sweep_label(name):
        cmd += ["--sweep", sweep_label(name)]
    print("+", " ".join(cmd), flush=True)
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        print(res.stderr, file=sys.stderr)
        return None
    return json.loads(res.stdout)


# (key, what it is, format) of the rows ``table`` prints, in this order
def cmd_table(args) -> int:
    """A markdown head-to-head table (mean ± std over seeds, then each run) from a compare JSON."""
    from anima.sweep.table import head_to_head

    print(head_to_head(json.loads(Path(args.names[0]).read_text())))
    return 0


def cmd_report(args) -> int:
    """A markdown table of every preset with an eval JSON in OUT, each judged by its bar
    (:func:`anima.bars.judge`)."""
    from anima import bars
    from anima import spec as spec_lib

    out = Path(args.out)
    print("| preset | steps | training wall (cores) | bar | measured | falls | episode s | verdict |")
    print("| --- | ---: | --- | --- | --- | ---: | ---: | --- |")
    for name in args.names:
        path = out / f"{name}.json"
        if not path.exists():
            print(f"| {name} | – | not trained yet | | | | | |")
            continue
        r = json.loads(path.read_text())
        what, measured, ok = bars.judge(name, r, spec_lib.load(spec_path(name)))
        wall = r.get("training_wall_s")
        wall_s = f"{wall / 60:.0f} min ({r.get('training_cores')})" if wall else "?"
        verdict = {True: "meets the bar", False: "falls short", None: "see text"}[ok]
        print(f"| {name} | {r['step']:,} | {wall_s} | {what} | {measured} | "
              f"{r['fall_rate']:.0%} | {r['mean_episode_seconds']:.1f} | {verdict} |")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    for cmd, fn in (("train", cmd_train), ("eval", cmd_eval), ("plot", cmd_plot),
                    ("ship", cmd_ship), ("report", cmd_report), ("table", cmd_table)):
        q = sub.add_parser(cmd)
        q.add_argument("names", nargs="+")
        q.add_argument("--runs", default=str(ROOT / "runs" / "results"))
        q.add_argument("--out", default=str(ROOT / "docs" / "results"))
        q.add_argument("--steps", type=int, default=None)
        q.add_argument("--seed", type=int, default=None)
        q.add_argument("--episodes", type=int, default=16)
        q.set_defaults(func=fn)
    args = p.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main())
