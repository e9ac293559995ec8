"""Time to skill: the decisions and the training wall-clock a preset needs to meet its bar.

    python benchmarks/time_to_bar.py PRESET [--seed S] [--every N] [--max-steps M]
        [--run-dir DIR] [--set training.FIELD=VALUE ...] [--episodes E] [--seconds T] [--json]

trains PRESET (presets/PRESET.yaml, a variant in benchmarks/variants/PRESET.yaml, or a
spec file ending in .yaml, judged by its file name) and, every N decisions (500,000),
evaluates the checkpoint as ``anima eval RUN --sweep LABEL`` does (LABEL: the preset's
steered scalar, :func:`anima.bars.sweep_label`; 16 ten-second episodes) and judges it
with the bar of docs/results.md (:func:`anima.bars.judge`; a preset without a bar is
refused before it trains). It stops at the first evaluation that meets the bar, or at M
decisions (10,000,000), and reports the decisions and the training wall-clock at that
evaluation, the evaluations' time apart, and the machine's cores. Exit 0: met; 1: not
met; 2: a usage error.

The measurement is :func:`anima.time_to_bar.measure` (its docstring says how it
trains): the training is the one ``anima train --steps M`` does, cut at each evaluation
point, with the learning rate decaying linearly over M (M is part of what is
measured); the training clock stops during the evaluations.

A benchmark run resumes: run the same command again and it continues from RUN's newest
checkpoint and its log, RUN/time_to_bar.jsonl (one JSON object a line, each appended
whole and synced: "start" per process, "checkpoint" with the training clock at each
checkpoint, "eval" per evaluation). A finished run only prints its report.
``--set training.learning_rate=0.001`` (dotted paths into the spec's YAML form, as in a
sweep file) measures other learner settings; an ``anima sweep`` file with ``until_bar``
measures every trial so (docs/sweeps.md).
"""

import argparse
import json
import sys
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))  # results.py beside this file

import results  # noqa: E402

from anima.cli import _positive_float, _positive_int  # noqa: E402  (the CLI's argument types)
from anima.errors import UsageError  # noqa: E402
from anima.time_to_bar import (  # noqa: E402
    EPISODES, EVERY, MAX_STEPS, SECONDS, Trial, load_spec, measure, report_line)

EXIT_USAGE = 2


def spec_file(name: str) -> tuple[str, Path]:
    """(bar name, spec file) of PRESET; UsageError naming the places looked in."""
    if name.endswith((".yaml", ".yml")):
        path = Path(name)
        if not path.is_file():
            raise UsageError(f"{name}: no such spec file")
        return path.stem, path
    path = results.spec_path(name)
    if not path.is_file():
        raise UsageError(f"unknown preset {name!r}: no presets/{name}.yaml or "
                         f"benchmarks/variants/{name}.yaml")
    return name, path


def parse_set(text: str) -> tuple[str, object]:
    """``training.learning_rate=0.001`` -> ("training.learning_rate", 0.001) (a YAML value)."""
    from anima.sweep.file import parse_path

    key, eq, value = text.partition("=")
    try:
        parse_path(key)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected PATH=VALUE with a dotted path "
                                         "such as training.learning_rate=0.001") from None
    if not eq:
        raise argparse.ArgumentTypeError(f"{text!r}: expected PATH=VALUE")
    return key, yaml.safe_load(value)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not usage + error
        raise UsageError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="time_to_bar.py", description=__doc__.splitlines()[0])
    p.add_argument("preset")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--every", type=_positive_int, default=EVERY,
                   help="decisions between evaluations (500,000)")
    p.add_argument("--max-steps", type=_positive_int, default=MAX_STEPS,
                   help="decisions at most; the learning rate decays over them (10,000,000)")
    p.add_argument("--give-up", type=_positive_int, default=None,
                   help="decisions after which an unmet bar ends the measurement (the "
                        "learning rate still decays over --max-steps)")
    p.add_argument("--run-dir", default=None,
                   help="run directory (runs/time-to-bar/PRESET-sSEED); resumed if it holds a run")
    p.add_argument("--set", type=parse_set, action="append", default=[], metavar="PATH=VALUE",
                   help="override a spec field, e.g. training.learning_rate=0.001")
    p.add_argument("--episodes", type=_positive_int, default=EPISODES)
    p.add_argument("--seconds", type=_positive_float, default=SECONDS)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        from anima.evaluate import SETTLE_S

        if args.give_up is not None and args.give_up > args.max_steps:
            raise UsageError(f"--give-up: must be at most --max-steps ({args.max_steps:,}); "
                             f"got {args.give_up:,}")
        if args.seconds <= SETTLE_S:
            raise UsageError(f"--seconds: must be more than {SETTLE_S:g} s (tracking errors "
                             f"count after the first {SETTLE_S:g} s of an episode)")
        name, path = spec_file(args.preset)
        trial = Trial(name, path, args.seed, args.every, args.max_steps, dict(args.set),
                      args.episodes, args.seconds, give_up=args.give_up)
        seed = "" if args.seed is None else f"-s{args.seed}"
        run_dir = Path(args.run_dir) if args.run_dir else (
            results.ROOT / "runs" / "time-to-bar" / f"{name}{seed}")
        load_spec(trial)  # a bad --set is refused before anything runs
        out = measure(trial, run_dir, progress=lambda line: print(line, file=sys.stderr,
                                                                  flush=True))
    except UsageError as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("interrupted: the same command resumes from the last checkpoint", file=sys.stderr)
        return 130
    print(json.dumps(out, indent=2) if args.json else report_line(out))
    return 0 if out["met"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
