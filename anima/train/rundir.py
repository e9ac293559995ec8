"""The run directory of a training: a fresh one, or the checkpoint a resume starts from.

A run directory holds ``spec.yaml`` (the snapshot trained on), ``checkpoints/``
(the last few, atomic, checksummed: :mod:`anima.ppo.checkpoint`), TensorBoard
event files, ``metrics.jsonl`` and, while it trains, ``train.lock`` (its one
writer: :mod:`anima.train.lock`). A checkpoint holds the policy (what
:func:`anima.policy.load` reads), the learner's state, the collector's state
(``"env"``), the report sums (``"stats"``) and the ``"run"`` record: the
settings trained with and the backend that trained it.

A run killed at any moment resumes: from its newest valid checkpoint (newer
invalid ones set aside, named in one line each), or from step 0 when it was
killed before its first (said in one line); the temporary files of a write
the kill interrupted are removed.
"""

from __future__ import annotations

import contextlib
import dataclasses
from pathlib import Path
from typing import Callable

import numpy as np
import yaml

from anima import spec as spec_lib
from anima.errors import UsageError
from anima.ppo import checkpoint
from anima.ppo.learner import Config, resolve
from anima.train import lock

BACKEND_NAMES = {"cpu": "CPU", "mjx": "mjx"}
PLUGIN_DIR = "plugins"  # where a run keeps copies of its spec's plugin files


@dataclasses.dataclass(frozen=True)
class Start:
    """Where a training starts: at ``step`` decisions, from ``tree`` (the newest valid
    checkpoint when resuming, else None), with the settings ``cfg``."""

    step: int
    tree: dict | None
    cfg: Config


@contextlib.contextmanager
def held(run_dir: Path, resume: bool):
    """``run_dir`` made (for a fresh run) and locked for the block; UsageError (one line)
    if it cannot be trained into, or another ``anima train`` holds it."""
    if resume:
        check_resumable(run_dir)
    else:
        check_fresh(run_dir)
    checkpoint.make_dir(run_dir)
    with lock.held(run_dir):
        yield


def start(run_dir: Path, spec, backend: str, resume: bool, *, steps: int | None,
          envs: int | None, seed: int | None, note: Callable[[str], None]) -> Start:
    """Check ``run_dir`` (held: :func:`held`) for a fresh run or a resume and remove the
    temporary files an interrupted write left; UsageError (one line) if it cannot start.
    ``note`` says what a resume skipped."""
    if resume:  # checked again under the lock: another writer may have been at work since
        check_resume(run_dir, spec)
    else:
        check_fresh(run_dir)
    for folder in (run_dir, run_dir / "checkpoints"):
        checkpoint.remove_temporaries(folder)
    if not resume:
        return _first_step(spec, steps, envs, seed)
    try:
        step, tree = checkpoint.load_latest(run_dir / "checkpoints", warn=note, set_aside=True)
    except checkpoint.CheckpointError as err:  # killed before its first checkpoint
        note(f"{err}: starting {run_dir} over from step 0")
        return _first_step(spec, steps, envs, seed)
    trained_on = backend_of(tree)
    if trained_on != backend:
        raise UsageError(f"{run_dir} was trained on the {BACKEND_NAMES[trained_on]} backend: "
                         f"resume it with --backend {trained_on}")
    run = tree["run"]
    for name, given in (("envs", envs), ("seed", seed)):
        if given is not None and given != int(run[name]):
            raise UsageError(f"--{name} {given} differs from the run's {int(run[name])}; "
                             f"resume without --{name}, or start a new --run-dir")
    cfg = resolve(spec.training, steps=int(run["steps"]) if steps is None else steps,
                  envs=int(run["envs"]), seed=int(run["seed"]))
    if "config" in run:  # the settings trained with
        cfg = stored_config(cfg, run["config"])
    if step > cfg.iterations * cfg.buffer_size:
        raise UsageError(f"--steps {cfg.steps} is below the run's {step} steps done")
    return Start(step, _upgraded(tree), cfg)


def _first_step(spec, steps: int | None, envs: int | None, seed: int | None) -> Start:
    return Start(0, None, resolve(spec.training, steps=steps, envs=envs, seed=seed))


def check_fresh(run_dir: Path) -> None:
    """A fresh run needs an empty folder, or none. Its lock and temporary files do not
    count: a run killed before it wrote its ``spec.yaml`` starts again as it was."""
    if run_dir.exists() and (not run_dir.is_dir() or any(
            p.name != lock.NAME and not checkpoint.TEMPORARY.search(p.name)
            for p in run_dir.iterdir())):
        raise UsageError(f"{run_dir} is not empty: pass --resume to continue its training, "
                         "or choose a new --run-dir")


def check_resumable(run_dir: Path) -> None:
    if not (run_dir / "spec.yaml").is_file():
        raise UsageError(f"{run_dir}: nothing to resume (no spec.yaml); drop --resume to start a run")


def check_resume(run_dir: Path, spec) -> None:
    """The given spec is the one the run trained on: its snapshot, plugin files and all."""
    check_resumable(run_dir)
    spec_file = run_dir / "spec.yaml"
    kept, files = snapshot(spec, run_dir)
    stored = yaml.safe_load(spec_file.read_text()) or {}
    given = yaml.safe_load(spec_lib.dump(kept)) or {}
    if (key := _first_difference(stored, given)) is not None:
        raise UsageError(f"{spec_file} differs from the given spec in '{key}': resume with the "
                         "spec the run was trained on, or start a new --run-dir")
    for name, source in files.items():
        copy = run_dir / name
        if copy.is_file() and copy.read_bytes() != source.read_bytes():
            raise UsageError(f"plugin {source} changed since {run_dir} started (the run keeps "
                             f"the one it trained with in {copy}): resume with that one, or "
                             "start a new --run-dir")


def snapshot(spec, run_dir: Path) -> tuple:
    """The spec as a run keeps it, so that the run directory alone plays, evaluates and
    resumes: its poses written inline, its plugin files copied into ``plugins/`` (the
    second value: name in the run directory -> source file), its character descriptor
    named relative to the run directory."""
    files: dict[str, Path] = {}
    plugins = []
    for i, ref in enumerate(spec.plugins):
        if not ref.endswith(".py"):  # a module name: importable wherever the run is used
            plugins.append(ref)
            continue
        source = (Path(spec.base_dir) / ref).resolve()
        name = f"{PLUGIN_DIR}/{source.name}"
        if name in files:
            name = f"{PLUGIN_DIR}/{i}_{source.name}"
        files[name] = source
        plugins.append(name)
    kept = spec_lib.relocated(spec, run_dir).model_copy(
        update={"plugins": tuple(plugins), "poses_file": None})
    return kept, files


def _first_difference(stored: dict, given: dict) -> str | None:
    for key in sorted(set(stored) | set(given)):
        if stored.get(key) != given.get(key):
            return key
    return None


def write_snapshot(run_dir: Path, spec) -> None:
    """``spec.yaml`` (:func:`snapshot`) and the plugin files it names, written atomically."""
    kept, files = snapshot(spec, run_dir)
    checkpoint.make_dir(run_dir)
    for name, source in files.items():
        checkpoint.make_dir((run_dir / name).parent)
        checkpoint.write_atomic(run_dir / name, source.read_bytes())
    checkpoint.write_atomic(run_dir / "spec.yaml", spec_lib.dump(kept).encode())


def run_record(cfg: Config, lr_scale: float, backend: str) -> dict:
    """The checkpoint's "run" entry: what a resume checks and restores."""
    tree = dataclasses.asdict(cfg)
    tree["hidden"] = np.asarray(cfg.hidden, np.int32)
    return {"steps": cfg.steps, "envs": cfg.envs, "seed": cfg.seed, "config": tree,
            "lr_scale": lr_scale, "backend": backend}


def backend_of(tree: dict) -> str:
    """The backend that wrote a checkpoint. Its "run" record names it; checkpoints
    written before it did are told by their environment state (the MJX one is the
    device carry, "device")."""
    named = tree["run"].get("backend")
    if named is not None:
        return str(named)
    return "mjx" if "device" in tree["env"] else "cpu"


def _upgraded(tree: dict) -> dict:
    """A CPU checkpoint in today's layout: the host collector's state holds its
    observations and running episodes, which checkpoints written before it did kept
    beside it ("obs") and in the report sums ("stats")."""
    env, stats = tree["env"], tree["stats"]
    if "device" in env or "ep_return" in env:
        return tree
    env = {**env, "obs": tree["obs"], "ep_return": stats["ep_return"],
           "ep_length": stats["ep_length"]}
    return {**tree, "env": env}


def stored_config(cfg: Config, stored: dict) -> Config:
    """``cfg`` with the settings a run was trained with (all but ``steps``), so that a
    changed preset default cannot silently alter, or break, a resumed run."""
    kinds = {f.name: f.type for f in dataclasses.fields(Config)}
    cast = {"int": int, "float": float, "bool": bool, "str": str}
    kept = {k: (tuple(int(h) for h in np.asarray(v)) if k == "hidden" else cast[kinds[k]](v))
            for k, v in stored.items() if k in kinds and k != "steps"}
    return dataclasses.replace(cfg, **kept)
