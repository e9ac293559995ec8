"""``anima sweep``: the sweep file's rules and expansion, the table, finished trials
skipped, and a real Ray cluster that loses a worker mid-trial."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import jax
import numpy as np
import pytest

from anima import interrupts
from anima import policy as policy_lib
from anima import spec as spec_lib
from anima.cli import main
from anima.errors import UsageError
from anima.ppo import checkpoint
from anima.sweep import file as sweep_file
from anima.sweep import runner, table, trial

from _runs import deterministic, metrics_rows

ROOT = Path(__file__).parent.parent
PRESET = (ROOT / "presets" / "velocity-run.yaml").read_text()
# a tiny learner: 8 characters x 8 steps per iteration, 16 x 16 units
TINY = ("set:\n  training: {preset: fast, envs: 8, unroll: 8, batch_size: 32, "
        "hidden: [16, 16], epochs: 2}\n")


def _write(tmp_path, text: str, name: str = "sweep.yaml") -> Path:
    (tmp_path / "run.yaml").write_text(PRESET)
    path = tmp_path / name
    path.write_text(text)
    return path


def _sweep(tmp_path, body: str, head: str = "spec: run.yaml\nsteps: 2048\n") -> Path:
    return _write(tmp_path, head + body)


# -- the file: expansion ----------------------------------------------------------

def test_a_grid_and_variants_cross_with_the_seeds(tmp_path):
    path = _sweep(tmp_path, TINY + """seeds: 2
vary:
  rewards[0].tol_max: [1.5, 2.5]
variants:
  - {symmetry.arms: S}
  - {name: anti, symmetry.arms: A, symmetry.forearms: A}
""")
    plan = sweep_file.load(path)
    assert [v.name for v in plan.variants] == [
        "run--arms=S--tol_max=1.5", "run--arms=S--tol_max=2.5",
        "run--anti--tol_max=1.5", "run--anti--tol_max=2.5"]
    assert [t.name for t in plan.trials][:3] == [
        "run--arms=S--tol_max=1.5-s0", "run--arms=S--tol_max=1.5-s1", "run--arms=S--tol_max=2.5-s0"]
    assert len(plan.trials) == 8 and {t.seed for t in plan.trials} == {0, 1}
    anti = plan.variants[3].spec
    assert anti.rewards[0].tol_max == 2.5
    assert anti.symmetry["arms"] == "A" and anti.symmetry["forearms"] == "A"
    assert anti.symmetry["thighs"] == "none"
    assert plan.variants[0].spec.symmetry["arms"] == "S"
    assert anti.training.envs == 8 and anti.training.hidden == (16, 16)  # set: on every trial
    assert plan.variants[3].values == {"symmetry.arms": "A", "symmetry.forearms": "A",
                                       "rewards[0].tol_max": 2.5}


def test_several_specs_without_variations_are_named_by_their_files(tmp_path):
    (tmp_path / "other.yaml").write_text(PRESET.replace("max: 3.0", "max: 2.0"))
    path = _write(tmp_path, "specs: [run.yaml, other.yaml]\nsteps: 100\nseeds: [3, 5]\n")
    plan = sweep_file.load(path)
    assert [t.name for t in plan.trials] == ["run-s3", "run-s5", "other-s3", "other-s5"]
    assert plan.variants[1].spec.realtime_info[0].max == 2.0
    assert plan.variants[0].values == {}


def test_a_flow_mapping_takes_quoted_paths_and_trial_names_follow_the_pattern(tmp_path):
    path = _sweep(tmp_path, 'vary: {"training.gamma": [0.9, 0.95]}\n'
                            'trial_name: "{spec}-g{variant}-{seed}"\n')
    names = [t.name for t in sweep_file.load(path).trials]
    assert names == ["run-grun--gamma=0.9-0", "run-grun--gamma=0.95-0"]


def test_the_same_last_key_twice_names_the_full_paths(tmp_path):
    path = _sweep(tmp_path, "vary:\n  rewards[0].tol_max: [1.0]\n"
                            "  realtime_info[0].error_reward.tol_max: [1.5]\n")
    assert sweep_file.load(path).variants[0].name == \
        "run--rewards0.tol_max=1--realtime_info0.error_reward.tol_max=1.5"


def test_eval_options_and_labels(tmp_path):
    path = _sweep(tmp_path, """evals:
  - {sweep: CoMVelX}
  - {push: 200}
  - {push: 400, push_duration: 0.2, episodes: 8}
  - {name: held, set: {CoMVelX: 1.5}, without_locks: true}
""")
    evals = sweep_file.load(path).sweep.evals
    assert [e.label for e in evals] == ["sweep CoMVelX", "push 200 N", "push 400 N 0.2 s, 8x10s",
                                        "held"]
    assert evals[1].options() == {"episodes": 16, "seconds": 10.0, "sweep": None, "seed": 0,
                                  "push": 200.0, "push_duration": 0.1, "without_locks": None,
                                  "set": {}}
    assert evals[3].options()["set"] == {"CoMVelX": 1.5}
    assert trial.eval_key(evals[0].options()) != trial.eval_key(evals[1].options())


# -- the file: one-line errors naming the field, exit 2 ---------------------------

BAD = [
    ("vary:\n  rewards[3].tol_max: [1.0]\n", "vary.rewards[3].tol_max: the base spec has 1 reward"),
    ("vary:\n  rewards[0].tol_mxa: [1.0]\n",
     "vary.rewards[0].tol_mxa: unknown key (did you mean 'tol_max'?)"),
    ("vary:\n  rewards[0].tol_max: [0.0]\n",
     "vary.rewards[0].tol_max: must be greater than tol_min (got 0.0 <= 0.0) (trial run--tol_max=0)"),
    ("vary:\n  rewards[0].tol_max: 1.0\n",
     "vary.rewards[0].tol_max: must be a list of the values to try (got 1.0)"),
    ("vary:\n  rewards[0].tol_max: []\n", "vary.rewards[0].tol_max: must list at least one value"),
    ("vary:\n  symmetry.arms: [S, X]\n", "vary.symmetry.arms: "),
    ("vary:\n  training.seed: [1, 2]\n", "vary.training.seed: the sweep's seeds: sets it"),
    ("set:\n  training.steps: 5\n", "set.training.steps: the sweep's steps: sets it"),
    ("vary:\n  locks[0]: [1]\n", "vary.locks[0]: the base spec has no locks"),
    ("vary:\n  character.size: [1]\n", "vary.character.size: character is not a mapping"),
    ("vary:\n  a..b: [1]\n", "vary.a..b: not a field path"),
    ("variants:\n  - {}\n", "variants[0]: must set at least one field"),
    ("variants:\n  - {name: a b, training.gamma: 0.9}\n", "variants[0].name: must be a name"),
    ("variants:\n  - {name: a, training.gamma: 0.9}\n  - {name: a, training.gamma: 0.8}\n",
     "variants[1].name: variants[0] has this name too"),
    ("evals:\n  - {sweep: Foo}\n", "evals[0].sweep: not a real-time scalar"),
    ("evals:\n  - {set: {Foo: 1}}\n", "evals[0].set.Foo: not a real-time item of this run"),
    ("evals:\n  - {episodes: 0}\n", "evals[0].episodes: must be in [1, 65,536] (got 0)"),
    ("evals:\n  - {push: -1}\n", "evals[0].push: must be >= 0 (got -1.0)"),
    ("evals:\n  - {pushh: 1}\n", "evals[0].pushh: unknown key (did you mean 'push'?)"),
    ("evals:\n  - {push: 200}\n  - {push: 200}\n", "evals[1].name: two evals are named 'push 200 N'"),
    ("evals: []\n", "evals: must list at least one evaluation"),
    ("seeds: [1, 1]\n", "seeds[1]: lists seed 1 twice"),
    ("seeds: 0\n", "seeds: a count of seeds must be in [1, 10,000]"),
    ("trial_name: '{variant}'\n", "trial_name: must hold {seed}"),
    ("trial_name: '{name}-{seed}'\n", "trial_name: may use only the placeholders"),
    ("trial_name: 'a/{seed}'\n", "trial_name: is a directory name, not a path"),
    ("vary:\n  training.gamma: [0.9, 0.95]\ntrial_name: '{spec}-{seed}'\n",
     "trial_name: trials run--gamma=0.9 seed 0 and run--gamma=0.95 seed 0 would share"),
    ("stepz: 4\n", "stepz: unknown key (did you mean 'steps'?)"),
    ("backend: gpu\n", "backend: must be one of 'cpu', 'mjx' (got 'gpu')"),
]


@pytest.mark.parametrize("body, message", BAD)
def test_a_broken_rule_is_one_line_naming_the_field(tmp_path, capsys, body, message):
    path = _sweep(tmp_path, body)
    assert main(["sweep", str(path), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"error: {path}: {message}"), err


@pytest.mark.parametrize("text, message", [
    ("steps: 10\n", "spec: give the base spec as spec: FILE"),
    ("spec: run.yaml\nspecs: [run.yaml]\nsteps: 10\n", "specs: give the base spec"),
    ("spec: run.yaml\n", "steps: required key missing"),
    ("spec: nope.yaml\nsteps: 10\n", "spec: no such file 'nope.yaml'"),
    ("specs: [run.yaml, run.yaml]\nsteps: 10\n", "specs[1]: lists 'run.yaml' twice"),
    ("specs: [run.yaml, sub/run.yaml]\nsteps: 10\n", "specs[1]: two base specs are named 'run'"),
    ("spec: bad.yaml\nsteps: 10\n", "spec: bad.yaml: rewards[0].tol_max: must be greater"),
    ("- 1\n", "the top level must be a mapping"),
    ("spec: run.yaml\nsteps: [\n", "invalid YAML"),
])
def test_the_file_as_a_whole(tmp_path, capsys, text, message):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "run.yaml").write_text(PRESET)
    (tmp_path / "bad.yaml").write_text(
        PRESET.replace("tol_min: 0.0, tol_max: 2.0", "tol_min: 3.0, tol_max: 2.0"))
    path = _write(tmp_path, text)
    assert main(["sweep", str(path), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {path}: {message}"), err


def test_dry_run_lists_the_trials(tmp_path, capsys):
    path = _sweep(tmp_path, "seeds: 2\n")
    assert main(["sweep", str(path), "--dry-run", "--storage", str(tmp_path / "s")]) == 0
    out = capsys.readouterr().out
    assert "2 trials of 2,048 steps" in out and "run-s1: run, seed 1: new" in out
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("path", sorted((ROOT / "benchmarks" / "sweeps").glob("*.yaml")),
                         ids=lambda p: p.stem)
def test_the_repositorys_sweep_files_are_valid(path, tmp_path, capsys):
    """docs/results.md and docs/benchmarks.md run these: each one and its specs check."""
    argv = ["sweep", str(path), "--dry-run", "--storage", str(tmp_path / "s"),
            "--runs", str(tmp_path / "runs")]
    assert main(argv) == 0, capsys.readouterr().err
    assert " ok: " in capsys.readouterr().out


# -- the table --------------------------------------------------------------------

def _result(fall, mae, corr=None, speed=1.0):
    return {"fall_rate": fall, "mean_episode_seconds": 10 * (1 - fall),
            "tracking": {"CoMVelX": {"mae": mae}}, "means": {"CoMVelX": speed},
            "sweep": {"worst_mae": 2 * mae, "mean_mae": mae},
            "gait": {"contact_correlation": corr, "lead_consistency": None}}


def test_headline_and_summary_by_hand():
    row = table.headline(_result(0.25, 0.5, corr=-0.4))
    assert row == {"fall_rate": 0.25, "episode_s": 7.5, "mae/CoMVelX": 0.5,
                   "sweep_worst_mae": 1.0, "sweep_mean_mae": 0.5, "mean/CoMVelX": 1.0,
                   "contact_correlation": -0.4, "lead_consistency": None, "phase_offset": None,
                   "flight_fraction": None, "step_time_asymmetry": None,
                   "step_length_asymmetry": None}
    s = table.summarize_rows([table.headline(_result(0.0, 0.2, -0.5)), None,
                              table.headline(_result(0.5, 0.4))])
    assert s["fall_rate"] == {"mean": 0.25, "std": 0.25, "runs": [0.0, None, 0.5]}
    assert s["contact_correlation"] == {"mean": -0.5, "std": 0.0, "runs": [-0.5, None, None]}
    assert "lead_consistency" not in s  # no seed has one
    assert table.cell(s["fall_rate"], "{:.2f}") == "0.25 ± 0.25 (0.00, –, 0.50)"


def test_an_eval_with_no_tracking_samples_has_no_tracking_error_in_the_table():
    untracked = {**_result(1.0, 0.0), "tracking_samples": 0}  # every episode ended within 1 s
    row = table.headline(untracked)
    assert row["mae/CoMVelX"] is None and row["sweep_worst_mae"] is None
    assert row["fall_rate"] == 1.0
    s = table.summarize_rows([table.headline({**_result(0.0, 0.2), "tracking_samples": 640}), row])
    assert s["sweep_mean_mae"] == {"mean": 0.2, "std": 0.0, "runs": [0.2, None]}


# -- finished trials: skipped, and runs trained elsewhere adopted -------------------

def _trained(run_dir: Path, spec_path: Path, steps: int) -> None:
    """A run directory as ``benchmarks/results.py compare`` leaves one: spec.yaml, a
    checkpoint, ``done`` holding the steps (an untrained policy stands in)."""
    pol = policy_lib.init(spec_lib.load(spec_path), hidden=(16, 16), seed=0)
    policy_lib.save(run_dir, pol)
    (run_dir / "done").write_text(f"{steps}\n")


def test_finished_trials_are_read_not_run(tmp_path, capsys):
    """Runs trained by results.py compare (runs/results/compare/NAME-sK) count as trials:
    with their evaluations cached, the sweep writes its table without starting Ray."""
    path = _sweep(tmp_path, "seeds: 2\nevals:\n  - {sweep: CoMVelX}\n",
                  head="spec: run.yaml\nsteps: 6000000\n")
    runs = tmp_path / "compare"
    plan = sweep_file.load(path)
    options = plan.sweep.evals[0].options()
    for seed, (fall, mae) in enumerate([(0.2, 0.3), (0.4, 0.1)]):
        run = runs / f"run-s{seed}"
        _trained(run, tmp_path / "run.yaml", 6_000_000)
        (run / "evals").mkdir()
        (run / "evals" / f"{trial.eval_key(options)}.json").write_text(json.dumps(
            {"options": options, "step": 0, "result": _result(fall, mae)}))
    storage = tmp_path / "s"
    assert main(["sweep", str(path), "--storage", str(storage), "--runs", str(runs)]) == 0
    out = capsys.readouterr().out
    assert "2 of 2 trials already finished" in out and "Ray" not in out
    tab = json.loads((storage / "table.json").read_text())
    cells = tab["variants"]["run"]["evals"]["sweep CoMVelX"]
    assert cells["fall_rate"]["runs"] == [0.2, 0.4]
    assert cells["sweep_mean_mae"]["mean"] == pytest.approx(0.2)
    assert cells["sweep_mean_mae"]["std"] == pytest.approx(0.1)
    assert "| falls (fraction of finished episodes) | 0.30 ± 0.1 (0.20, 0.40) |" in \
        (storage / "table.md").read_text()


def test_a_run_of_another_spec_or_more_steps_is_refused(tmp_path):
    path = _sweep(tmp_path, "", head="spec: run.yaml\nsteps: 1000\n")
    (tmp_path / "other.yaml").write_text(PRESET.replace("max: 3.0", "max: 2.0"))
    plan = sweep_file.load(path)
    _trained(tmp_path / "a" / "run-s0", tmp_path / "other.yaml", 1000)
    with pytest.raises(UsageError, match=r"^trial run-s0: .*spec.yaml differs from the given "
                                         r"spec in 'realtime_info'"):
        runner.prepare(plan, tmp_path / "s", tmp_path / "a")
    _trained(tmp_path / "b" / "run-s0", tmp_path / "run.yaml", 2000)
    with pytest.raises(UsageError, match="was trained to 2,000 steps, more than the sweep's"):
        runner.prepare(plan, tmp_path / "s", tmp_path / "b")


def test_a_cached_eval_counts_only_for_the_newest_checkpoint(tmp_path):
    run = tmp_path / "run"
    (tmp_path / "run.yaml").write_text(PRESET)
    _trained(run, tmp_path / "run.yaml", 10)
    options = sweep_file.Eval().options()
    (run / "evals").mkdir()
    cache = run / "evals" / f"{trial.eval_key(options)}.json"
    cache.write_text(json.dumps({"options": options, "step": 0, "result": {"x": 1}}))
    assert trial.cached_eval(run, options) == {"x": 1}
    assert trial.cached_eval(run, {**options, "seed": 1}) is None
    cache.write_text(json.dumps({"options": options, "step": 64, "result": {"x": 1}}))
    assert trial.cached_eval(run, options) is None


# -- a real Ray cluster -------------------------------------------------------------

CLUSTER_SWEEP = TINY + """seeds: 2
vary:
  symmetry.arms: [none, A]
evals:
  - {episodes: 2, seconds: 1.0, sweep: CoMVelX}
checkpoint_steps: 512
report_steps: 256
"""


def test_the_eta_counts_an_until_bar_trial_to_its_give_up(tmp_path, monkeypatch):
    """Three trials of 10M steps, two given up at 2M, one of those done at 1M (its bar
    met); 1M of each trained in 100 s of this session leaves 1M + 9M, 333 s at that
    rate."""
    def record(name, give_up):
        run = tmp_path / name
        run.mkdir()
        return trial.Record(name, 0, 10_000_000, "spec.yaml", str(run), str(tmp_path / "log"),
                            str(tmp_path / f"{name}.json"), (), 500_000, 600.0, 20_000,
                            until_bar=None if give_up is None else {"give_up": give_up})

    records = [record("screened", 2_000_000), record("plain", None), record("met", 2_000_000)]
    monkeypatch.setattr(runner.time, "monotonic", lambda: 0.0)  # the session's start
    progress = runner.Progress(records, say=print)
    for rec in records:
        (Path(rec.run_dir) / "metrics.jsonl").write_text(json.dumps({"step": 1_000_000}) + "\n")
    progress.done.add("met")
    assert progress._eta(100.0) == "5m33s"


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_the_driver_even_when_sigint_was_ignored(signum):
    """A sweep started in the background (``&``) inherits an ignored SIGINT; both signals
    still reach the driver as KeyboardInterrupt, and its old handlers come back after.
    Before Ray starts, SIGINT is let through, for the processes Ray starts."""
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with pytest.raises(KeyboardInterrupt):
            with interrupts.stopped_by_signals():
                os.kill(os.getpid(), signum)
                time.sleep(5)  # the handler raises first
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        interrupts.let_sigint_through()  # before Ray starts its processes
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, before)


@pytest.fixture
def trial_env(tmp_path, monkeypatch):
    """Ray's nodes on the loopback address (runner.LOCAL_ONLY, read when ray is first
    imported), and the trials' processes sharing compiled code on disk (they inherit the
    environment): every trial compiles the same functions."""
    monkeypatch.setenv(runner.LOCAL_ONLY, "0")
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "jax-cache"))
    monkeypatch.setenv("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")
    monkeypatch.setenv("JAX_PLATFORMS", "cpu")
    import ray._private.ray_constants as constants

    monkeypatch.setattr(constants, "ENABLE_RAY_CLUSTER", False)  # if ray was imported before


KILL_BY_STEP = 1024  # a trial is killed with at least 1,024 of its 2,048 steps to go


def _killer(runs: Path, seen: dict, stop: threading.Event):
    """Once a trial has a checkpoint and is still training, kill -9 the Ray worker
    running it (the parent of its training process, named in its train.lock). The
    training process is held (SIGSTOP) while its newest checkpoint is read and its
    worker killed, so that however fast it trains, it is killed well before its last
    step (a checkpoint at most KILL_BY_STEP), and it sees its parent gone from there."""
    import psutil

    while not stop.is_set():
        for run in sorted(runs.glob("*")):
            try:
                text = (run / "train.lock").read_text().split()
            except OSError:
                continue
            if len(text) < 2 or not text[1].isdigit():
                continue
            try:
                training = psutil.Process(int(text[1]))
                training.suspend()
            except psutil.NoSuchProcess:
                continue
            try:
                steps = [int(p.stem.split("_")[1]) for p in (run / "checkpoints").glob("*.ckpt")]
                if not steps or max(steps) > KILL_BY_STEP:
                    continue
                worker = training.parent()
                seen.update(trial=run.name, checkpoint=max(steps), worker=worker.pid,
                            worker_name=" ".join(worker.cmdline()[:1]))
                os.kill(worker.pid, signal.SIGKILL)
                return
            except psutil.NoSuchProcess:
                continue
            finally:
                with contextlib.suppress(psutil.NoSuchProcess):
                    training.resume()
        time.sleep(0.2)


@pytest.mark.slow
def test_a_cluster_that_loses_a_worker_gives_the_table_of_trials_run_one_by_one(
        tmp_path, trial_env):
    """Two worker nodes of one CPU each run four trials; the worker of one is killed
    mid-trial after its first checkpoint. The trial is retried, resumes from its
    checkpoint (its report rows continue, equal to an uninterrupted run's), and the
    table equals that of the same sweep run one trial at a time on a local runtime."""
    from ray.cluster_utils import Cluster

    path = _sweep(tmp_path, CLUSTER_SWEEP)
    plan = sweep_file.load(path)
    records = runner.prepare(plan, tmp_path / "cluster")
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
    assert cluster.address.startswith("127.0.0.1:"), cluster.address
    seen, stop, lines = {}, threading.Event(), []
    try:
        for _ in range(2):
            cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        killer = threading.Thread(target=_killer, args=(tmp_path / "cluster" / "trials", seen, stop))
        killer.start()
        t0 = time.monotonic()
        results, failed = runner.run(records, address=cluster.address, progress_s=5,
                                     say=lines.append)
        cluster_s = time.monotonic() - t0
    finally:
        stop.set()
        cluster.shutdown()
    assert not failed, failed
    assert seen, "no trial was killed: " + "\n".join(lines)
    assert sorted(results) == sorted(r.name for r in records)
    runner.write_table(tmp_path / "cluster", runner.table(plan, results, failed))

    killed = tmp_path / "cluster" / "trials" / seen["trial"]
    log = (tmp_path / "cluster" / "logs" / f"{seen['trial']}.log").read_text()
    resumed = [int(line.split(" at step ")[1].split()[0].replace(",", ""))
               for line in log.splitlines() if line.startswith("resuming ")]
    assert len(resumed) == 1 and seen["checkpoint"] <= resumed[0] < 2048, log
    assert json.loads((tmp_path / "cluster" / "state" / f"{seen['trial']}.json").read_text()
                      )["attempt"] == 2
    assert any(f"{seen['trial']}: attempt 2" in line for line in lines), lines
    assert trial.done_steps(killed) == 2048
    rows = metrics_rows(killed)
    assert [r["step"] for r in rows] == list(range(256, 2049, 256))

    t0 = time.monotonic()
    one_by_one = subprocess.run(
        [sys.executable, "-m", "anima.cli", "sweep", str(path), "--storage",
         str(tmp_path / "serial"), "--trials-at-once", "1"],
        capture_output=True, text=True, timeout=1200)
    serial_s = time.monotonic() - t0
    assert one_by_one.returncode == 0, one_by_one.stderr[-2000:]
    assert "started a local Ray runtime: 1 trial(s) at once" in one_by_one.stdout
    serial_rows = metrics_rows(tmp_path / "serial" / "trials" / seen["trial"])
    assert [deterministic(r) for r in rows] == [deterministic(r) for r in serial_rows]
    for rec in records:  # every trial's final parameters, bit for bit
        a = checkpoint.load_latest(Path(rec.run_dir) / "checkpoints")
        b = checkpoint.load_latest(tmp_path / "serial" / "trials" / rec.name / "checkpoints")
        assert a[0] == b[0] == 2048
        leaves = [jax.tree_util.tree_leaves(t["params"]) for _, t in (a, b)]
        assert all(np.array_equal(x, y) for x, y in zip(*leaves)), rec.name
    assert json.loads((tmp_path / "cluster" / "table.json").read_text()) == \
        json.loads((tmp_path / "serial" / "table.json").read_text())
    assert (tmp_path / "cluster" / "table.md").read_text() == \
        (tmp_path / "serial" / "table.md").read_text()
    print(f"\nkilled {seen} ; resumed at {resumed[0]}; cluster {cluster_s:.0f} s, "
          f"one by one {serial_s:.0f} s")
