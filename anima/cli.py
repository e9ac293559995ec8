"""The ``anima`` command; docs/using.md documents each subcommand and the run directory.

Every user mistake gets one line naming the field and the rule on stderr and
exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from anima.errors import UsageError
from anima.limits import MAX_ENVS, MAX_FRAMES, MAX_SEED, MAX_STEPS

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not usage + error
        raise UsageError(f"{self.prog}: {message}")


def _load_spec(path: str):
    from anima import spec as spec_lib

    try:
        return spec_lib.load(Path(path))
    except spec_lib.SpecError as err:
        raise UsageError(f"{path}: {err}") from None


def cmd_labels(args) -> int:
    from anima import labels

    rows = [{"name": l.name, "kind": l.kind, "unit": l.unit, "description": l.description,
             "roles": list(l.roles)} for l in labels.REGISTRY.values()]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    width = max(len(r["name"]) for r in rows)
    for r in rows:
        unit = f"[{r['unit']}]" if r["unit"] else ""
        roles = f" (roles: {', '.join(r['roles'])})" if r["roles"] else ""
        print(f"{r['name']:<{width}}  {r['kind']:<8}  {unit:<8}  {r['description']}{roles}")
    return 0


def cmd_check(args) -> int:
    spec = _load_spec(args.spec)
    if (args.backend or spec.physics.backend) == "mjx":
        from anima.physics import mjx

        problems = mjx.spec_problems(spec)
        if problems:
            raise UsageError(f"{args.spec}: physics.backend mjx: {problems[0]}")
    from anima import spec as spec_lib

    report = spec_lib.check_report(spec)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    for w in report["warnings"]:
        print(f"warning: {w}", file=sys.stderr)
    print(f"{args.spec}: ok")
    print(f"  obs_dim {report['obs_dim']}, action_dim {report['action_dim']}"
          f" (full {report['full_action_dim']}), scene {report['scene']}")
    print("  rewards:")
    for r in report["rewards"]:
        auto = "  (auto)" if r["auto"] else ""
        print(f"    {r['name']:<22} {r['objective']:<8} {r['label']} tol {r['tol_min']}..{r['tol_max']}"
              f"  p {r['priority']}{auto}")
    for key in ("realtime_info", "realtime_positions"):
        for item in report[key]:
            print(f"  {key}: {item['label']} {item['min']}..{item['max']} {item['generation']}")
    sym = {k: v for k, v in report["symmetry"].items() if v != "none"}
    print(f"  symmetry: {sym or 'none'}")
    if mirror := report.get("mirror"):
        print(f"  mirror: augment {'on' if mirror['augment'] else 'off'}, loss weight {mirror['loss']:g}")
    print(f"  locks: {report['locks'] or 'none'}")
    if fade := report.get("lock_fade"):
        when = fade["when"]
        how = (f"from step {fade['start']:,} once {when['term']} is satisfied in "
               f"{when['satisfied']:.0%} of an iteration's decisions, over {fade['over']:,} steps"
               if when else f"from step {fade['start']:,}")
        print(f"  lock fade: strength 1 -> 0 {how}; 0 from step {fade['end']:,} "
              "(eval, play, render: without locks)")
    if pert := report.get("perturbations"):
        print(f"  perturbations (training): {_perturbation_text(pert)}")
    return 0


def _perturbation_text(pert: dict) -> str:
    """The check report's perturbations in one line."""
    span = lambda r, unit: f"{r[0]:g}{unit}" if r[0] == r[1] else f"{r[0]:g}..{r[1]:g}{unit}"  # noqa: E731
    parts = []
    if push := pert.get("push"):
        parts.append(f"pushes {span(push['force'], ' N')} for {span(push['duration'], ' s')} every "
                     f"{span(push['interval'], ' s')} on {', '.join(push['bodies'])}")
    for key, value in (pert.get("randomize") or {}).items():
        if value is not None:
            parts.append(f"{key} x{span(value, '')}")
    return "; ".join(parts)


def cmd_bench(args) -> int:
    from anima import bench

    result = bench.run(nsims=tuple(args.nsim), seconds=args.seconds, spec_path=args.spec,
                       presets=() if args.no_train else ("walker", "fast"))
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(bench.format_table(result))
    return 0


def _delegate(module: str):
    """A command implemented in ``anima.<module>.cli(args) -> int`` (imported when run)."""
    def run(args) -> int:
        import importlib

        return importlib.import_module(f"anima.{module}").cli(args)
    return run


def _assignment(text: str) -> tuple[str, float | tuple[float, float, float]]:
    """LABEL=VALUE, or LABEL=X,Y,Z for a position."""
    label, sep, value = text.partition("=")
    try:
        if not sep or not label:
            raise ValueError
        numbers = tuple(float(v) for v in value.split(","))
        if len(numbers) not in (1, 3):
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be LABEL=VALUE or LABEL=X,Y,Z with numbers (got {text!r})") from None
    if not all(math.isfinite(n) for n in numbers):
        raise argparse.ArgumentTypeError(f"must be finite numbers (got {text!r})")
    return label, numbers[0] if len(numbers) == 1 else numbers


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number (got {text!r})") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be positive (got {value})")
    return value


def _int_in(lo: int, hi: int):
    """An argparse type: a whole number in [lo, hi] (the spec's size limits)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number (got {text!r})") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be in [{lo:,}, {hi:,}] (got {value:,})")
        return value
    return parse


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number (got {text!r})") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive finite number (got {text})")
    return value


def _nonnegative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number (got {text!r})") from None
    if not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0 (got {text})")
    return value


def _add_holds_argument(p: argparse.ArgumentParser) -> None:
    """``--set LABEL=VALUE``, repeatable: a real-time target held for the whole run."""
    p.add_argument("--set", type=_assignment, action="append", default=[], metavar="LABEL=VALUE")


def _add_locks_argument(p: argparse.ArgumentParser) -> None:
    """``--without-locks`` or ``--with-locks``: run the policy with the spec's locks removed
    or kept (neither: removed for a run whose locks faded out in training, else kept)."""
    locks = p.add_mutually_exclusive_group()
    locks.add_argument("--without-locks", dest="without_locks", action="store_true", default=None,
                       help="run with the spec's locks removed (the default for a run whose "
                            "locks faded out in training: lock_fade)")
    locks.add_argument("--with-locks", dest="without_locks", action="store_false", default=None,
                       help="keep the spec's locks, even for a run whose locks faded out")


def _add_labels_command(sub) -> None:
    p = sub.add_parser("labels", help="list the info labels")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_labels)


def _add_check_command(sub) -> None:
    p = sub.add_parser("check", help="validate a spec and show what it defines")
    p.add_argument("spec")
    p.add_argument("--json", action="store_true")
    p.add_argument("--backend", choices=("cpu", "mjx"), default=None,
                   help="also check that this backend can simulate the spec "
                        "(default: the spec's physics.backend)")
    p.set_defaults(func=cmd_check)


def _add_bench_command(sub) -> None:
    p = sub.add_parser("bench", help="measure physics and environment throughput")
    p.add_argument("--json", action="store_true")
    p.add_argument("--nsim", type=_int_in(1, MAX_ENVS), nargs="+", default=[256, 1024])
    p.add_argument("--seconds", type=_positive_float, default=3.0,
                   help="measuring time per figure")
    p.add_argument("--spec", default=None, help="spec to measure (default: presets/velocity-run.yaml)")
    p.add_argument("--no-train", action="store_true", help="skip the training throughput")
    p.set_defaults(func=cmd_bench)


def _add_train_command(sub) -> None:
    p = sub.add_parser("train", help="train a spec with PPO into a run directory")
    p.add_argument("spec")
    p.add_argument("--run-dir", required=True)
    p.add_argument("--steps", type=_int_in(1, MAX_STEPS), default=None)
    p.add_argument("--envs", type=_int_in(1, MAX_ENVS), default=None)
    p.add_argument("--seed", type=_int_in(0, MAX_SEED), default=None)
    p.add_argument("--resume", action="store_true")
    p.add_argument("--backend", choices=("cpu", "mjx"), default=None,
                   help="physics backend (default: the spec's physics.backend)")
    p.set_defaults(func=_delegate("train"))


def _add_eval_command(sub) -> None:
    p = sub.add_parser("eval", help="evaluate a trained run (deterministic policy)")
    p.add_argument("run_dir")
    p.add_argument("--episodes", type=_int_in(1, MAX_ENVS), default=16)
    p.add_argument("--seconds", type=_positive_float, default=10.0)
    _add_holds_argument(p)
    p.add_argument("--sweep", default=None, metavar="LABEL",
                   help="hold each simulation at its own target, evenly over LABEL's trained "
                        "range (a scalar, or one coordinate as Label.x); reports tracking per value")
    p.add_argument("--seed", type=_int_in(0, MAX_SEED), default=0,
                   help="the seed of the initial states and targets (default 0): the same seed "
                        "gives the same numbers; another seed checks a result's spread")
    p.add_argument("--push", type=_nonnegative_float, default=None, metavar="F",
                   help="robustness: every 2 s push each simulation's root body with F newtons "
                        "from a random horizontal direction; reports the fall rate under pushes")
    p.add_argument("--push-duration", type=_positive_float, default=0.1, metavar="S",
                   help="how long each --push lasts, seconds (default 0.1; whole control steps)")
    _add_locks_argument(p)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_delegate("evaluate"))


def _add_play_command(sub) -> None:
    p = sub.add_parser("play", help="run a trained policy in real time")
    p.add_argument("run_dir")
    p.add_argument("--headless", action="store_true")
    p.add_argument("--seconds", type=_positive_float, default=10.0)
    _add_holds_argument(p)
    _add_locks_argument(p)
    p.set_defaults(func=_delegate("play"))


def _add_export_command(sub) -> None:
    p = sub.add_parser("export", help="export a trained policy (ONNX, or a web page)")
    p.add_argument("run_dir")
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--onnx", metavar="FILE", help="the policy as ONNX, and FILE.json")
    what.add_argument("--web", metavar="OUT", help="a static web page in the folder OUT")
    p.add_argument("--force", action="store_true", help="--web: replace OUT if not empty")
    p.set_defaults(func=_export)


def _export(args) -> int:
    """--onnx: anima.export; --web: anima.web_export."""
    return _delegate("web_export" if args.web is not None else "export")(args)


def _add_render_command(sub) -> None:
    p = sub.add_parser("render", help="render a trained policy to a video")
    p.add_argument("run_dir")
    p.add_argument("--out", required=True, metavar="FILE.mp4|FILE.png",
                   help="an mp4 video, or a .png strip of --frames frames")
    p.add_argument("--seconds", type=_positive_float, default=10.0)
    p.add_argument("--frames", type=_int_in(1, MAX_FRAMES), default=6, help="frames in a .png strip")
    _add_holds_argument(p)
    _add_locks_argument(p)
    p.set_defaults(func=_delegate("render"))


def _add_studio_command(sub) -> None:
    p = sub.add_parser("studio", help="serve the web studio (the API and the page)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8765)
    p.add_argument("--workspace", default="studio-workspace",
                   help="folder of specs/, poses/ and runs/ (default ./studio-workspace)")
    _add_studio_limits(p)
    p.set_defaults(func=_delegate("studio"))


def _add_studio_limits(p: argparse.ArgumentParser) -> None:
    """``--max-*``: what the studio lets in at once (anima.studio.limits)."""
    from anima.studio import limits

    group = p.add_argument_group("limits", "what the studio lets in (docs/studio.md, "
                                           "\"What the studio lets in\")")
    group.add_argument("--max-trainers", type=_int_in(1, limits.MOST_TRAINERS), default=None,
                       metavar="N", help="trainings running at once, one more is answered 429 "
                                         "(default: the machine's cores)")
    group.add_argument("--max-play-sessions", type=_int_in(1, limits.MOST_PLAY_SESSIONS),
                       default=limits.PLAY_SESSIONS, metavar="N",
                       help="live play sockets open at once, one more is refused with 429 "
                            "(default %(default)s)")
    group.add_argument("--max-body-kb", type=_int_in(1, limits.MOST_BODY_KB),
                       default=limits.MAX_BODY // limits.KIB, metavar="KIB",
                       help="KiB of one request body, a larger one is answered 413 "
                            "(default %(default)s)")
    group.add_argument("--max-message-kb", type=_int_in(1, limits.MOST_MESSAGE_KB),
                       default=limits.MAX_MESSAGE // limits.KIB, metavar="KIB",
                       help="KiB of one WebSocket message, a larger one closes the socket "
                            "(1009) (default %(default)s)")


def _add_sweep_command(sub) -> None:
    p = sub.add_parser("sweep", help="train and evaluate a spec's variants and seeds on Ray "
                                     "(docs/sweeps.md)")
    p.add_argument("sweep_file", metavar="SWEEP.yaml")
    p.add_argument("--address", default=None,
                   help="join this Ray cluster (default: start a local Ray runtime)")
    p.add_argument("--storage", default=None, metavar="DIR",
                   help="the sweep's folder: specs, logs, table; on a cluster a path every "
                        "node reaches (default runs/sweeps/NAME)")
    p.add_argument("--runs", default=None, metavar="DIR",
                   help="where the trials' run directories are (default STORAGE/trials)")
    p.add_argument("--trials-at-once", type=_int_in(1, MAX_ENVS), default=None, metavar="N",
                   help="trials trained at once (default: one per core for a local runtime, "
                        "as many as the cluster's CPUs take with --address)")
    p.add_argument("--cpus-per-trial", type=_positive_float, default=1.0, metavar="C",
                   help="the CPUs Ray reserves for each trial (default 1)")
    p.add_argument("--retries", type=_int_in(0, 100), default=3,
                   help="times a trial whose worker dies is retried, resuming from its "
                        "checkpoint (default 3)")
    p.add_argument("--dry-run", action="store_true",
                   help="validate the sweep file and every trial's spec, list the trials; "
                        "train nothing")
    p.set_defaults(func=_delegate("sweep"))


def _add_character_command(sub) -> None:
    from anima.characters.cli import add_command

    add_command(sub)


# the subcommands, in the order ``anima --help`` lists them
_COMMANDS = (_add_labels_command, _add_check_command, _add_character_command,
             _add_bench_command, _add_train_command, _add_eval_command, _add_play_command,
             _add_export_command, _add_render_command, _add_studio_command,
             _add_sweep_command)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="anima", description="Train and steer physically simulated characters.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add_command in _COMMANDS:
        add_command(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except UsageError as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `anima check x.yaml | head`: the reader left, not an error
        sys.stdout = open(os.devnull, "w")
        return 0
    except OSError as err:  # a path the system refuses (missing, read-only, full): one line
        where = f"{err.filename}: " if err.filename else ""
        print(f"error: {where}{err.strerror or err}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
