"""Run directories survive what ends a training: kill -9 at any moment, a checkpoint
torn or corrupted, a full disk, a second writer. docs/reliability.md ("Run
directories") names the promise each test checks."""

import errno
import json
import os
import random
import signal
import socket
import struct
import subprocess
import sys
import time

import jax
import pytest
import test_train

from anima import policy
from anima import spec as spec_lib
from anima import train
from anima.cli import main
from anima.errors import UsageError
from anima.ppo import checkpoint
from anima.train import lock, logger, rundir

compilation_cache = test_train.compilation_cache  # its fixture: compiled code shared on disk

# 4 characters × 8 steps = 32 decisions per iteration, a learner of 8 units
TINY = {**test_train.REACH, "training": {"preset": "fast", "envs": 4, "unroll": 8,
                                         "batch_size": 16, "hidden": [8], "epochs": 1}}
ITERATION = 32
QUIET = dict(report_steps=64, progress=lambda line: None)


def _spec_file(tmp_path):
    path = tmp_path / "spec.yaml"
    path.write_text(spec_lib.dump(spec_lib.from_dict(TINY)))
    return path


def _report_steps(run_dir):
    return [json.loads(ln)["step"] for ln in (run_dir / "metrics.jsonl").read_text().splitlines()]


def _leftovers(run_dir):
    """What an interrupted write or a dead writer could leave behind."""
    return [p.name for d in (run_dir, run_dir / "checkpoints") if d.is_dir() for p in d.iterdir()
            if checkpoint.TEMPORARY.search(p.name) or p.name == lock.NAME]


# -- kill -9 at random moments, resumed each time --------------------------------------

TOTAL = 100 * ITERATION

# `anima train` as the command line runs it, with reports every 2 iterations and
# checkpoints every 5 or every second, whichever comes first. HANG_IN_CHECKPOINT makes
# the next checkpoint write stop halfway (its temporary file half written) and say so,
# for the test to kill it there.
CHILD = """
import os, sys, time
from anima.cli import main
from anima.ppo import checkpoint
from anima.train import runner

runner.train.__kwdefaults__.update(report_steps=64, checkpoint_steps=160, checkpoint_seconds=1.0)
if os.environ.get("HANG_IN_CHECKPOINT"):
    write = checkpoint._write_durably
    def hang(tmp, data):
        if not tmp.name.endswith(f".ckpt.tmp{os.getpid()}"):
            return write(tmp, data)
        with open(tmp, "wb") as f:
            f.write(data[: len(data) // 2])
        print("writing", tmp.name, flush=True)
        time.sleep(600)
    checkpoint._write_durably = hang
sys.exit(main(sys.argv[1:]))
"""


class Child:
    """An ``anima train`` subprocess, its output in files the test polls."""

    def __init__(self, tmp_path, n, spec_file, run_dir, hang_in_checkpoint=False):
        self.run_dir = run_dir
        self.out, self.err = tmp_path / f"out{n}.txt", tmp_path / f"err{n}.txt"
        argv = ["train", str(spec_file), "--run-dir", str(run_dir), "--steps", str(TOTAL)]
        if (run_dir / "spec.yaml").is_file():  # a run to resume (a kill before it has none)
            argv.append("--resume")
        env = {**os.environ, "JAX_PLATFORMS": "cpu",
               "JAX_COMPILATION_CACHE_DIR": jax.config.jax_compilation_cache_dir,
               "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0"}
        if hang_in_checkpoint:
            env["HANG_IN_CHECKPOINT"] = "1"
        with open(self.out, "w") as out, open(self.err, "w") as err:
            self.proc = subprocess.Popen([sys.executable, "-c", CHILD, *argv], stdout=out,
                                         stderr=err, env=env)

    def wait_for(self, done, timeout=300.0):
        deadline = time.monotonic() + timeout
        while not done():
            assert self.proc.poll() is None, self.err.read_text()
            assert time.monotonic() < deadline, self.err.read_text()
            time.sleep(0.05)

    def printed(self, start):
        """Whether a line of its output starts with ``start``."""
        return any(ln.startswith(start) for ln in self.out.read_text().splitlines())

    def kill(self):
        assert self.proc.poll() is None, "finished before the kill: " + self.err.read_text()
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait()


def _before_its_first_checkpoint(child, rng):
    """As soon as its snapshot is written (it has not checkpointed yet)."""
    child.wait_for(lambda: (child.run_dir / "spec.yaml").is_file())
    assert not checkpoint.list_steps(child.run_dir / "checkpoints")


def _while_it_trains(child, rng):
    """Within 2 s of its first report."""
    child.wait_for(lambda: child.printed("step "))
    time.sleep(rng.uniform(0.0, 2.0))


def _in_a_checkpoint_write(child, rng):
    """Its temporary file half written (HANG_IN_CHECKPOINT)."""
    child.wait_for(lambda: child.printed("writing"))
    assert list((child.run_dir / "checkpoints").glob("*.ckpt.tmp*"))


def _any_time(child, rng):
    """Within 4 s of its start: importing, compiling or training."""
    time.sleep(rng.uniform(0.0, 4.0))


KILLS = (_before_its_first_checkpoint, _while_it_trains, _in_a_checkpoint_write, _any_time,
         _while_it_trains)


def _every_checkpoint_loads(run_dir):
    for step in checkpoint.list_steps(run_dir / "checkpoints"):
        checkpoint.read(checkpoint.path_for(run_dir / "checkpoints", step))


@pytest.mark.slow
def test_killed_five_times_at_random_moments_the_run_still_completes(tmp_path):
    spec_file, run = _spec_file(tmp_path), tmp_path / "run"
    rng = random.Random(17)
    for n, moment in enumerate(KILLS, 1):
        hang = moment is _in_a_checkpoint_write
        child = Child(tmp_path, n, spec_file, run, hang_in_checkpoint=hang)
        moment(child, rng)
        child.kill()
        _every_checkpoint_loads(run)  # a kill never leaves a torn checkpoint
    last = Child(tmp_path, len(KILLS) + 1, spec_file, run)
    assert last.proc.wait(timeout=600) == 0, last.err.read_text()
    errs = [(tmp_path / f"err{n}.txt").read_text() for n in range(1, len(KILLS) + 2)]
    tracebacks = [f"err{n}.txt:\n{err}" for n, err in enumerate(errs, 1) if "Traceback" in err]
    assert not tracebacks, tracebacks[0]
    assert "no valid checkpoint: starting" in errs[1]  # the run killed before its first
    assert checkpoint.list_steps(run / "checkpoints")[-1] == TOTAL
    assert policy.load(run).step == TOTAL
    _every_checkpoint_loads(run)
    assert not list((run / "checkpoints").glob("*" + checkpoint.CORRUPT))
    assert _report_steps(run) == list(range(64, TOTAL + 1, 64))  # none missing, none twice
    assert _leftovers(run) == []


# -- a run killed before its first checkpoint ---------------------------------------------

@pytest.mark.slow
def test_a_run_killed_before_its_first_checkpoint_resumes_from_step_0(tmp_path, capsys):
    spec_file, run = _spec_file(tmp_path), tmp_path / "run"
    rundir.write_snapshot(run, spec_lib.from_dict(TINY))  # what the kill left
    (run / "metrics.jsonl").write_text(json.dumps({"step": 64}) + "\n")
    (run / lock.NAME).write_text("pid 999999999 on elsewhere\n")
    argv = ["train", str(spec_file), "--run-dir", str(run), "--steps", "64"]
    assert main(argv) == 2
    assert "pass --resume" in capsys.readouterr().err  # what to run instead
    assert main([*argv, "--resume"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no valid checkpoint: starting" in err and "step 0" in err
    assert checkpoint.list_steps(run / "checkpoints") == [64]
    assert _report_steps(run) == [64]  # the killed attempt's report dropped
    assert _leftovers(run) == []


@pytest.mark.slow
def test_a_run_killed_before_its_snapshot_starts_afresh(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / lock.NAME).write_text("pid 999999999 on elsewhere\n")
    (run / "spec.yaml.tmp12345").write_text("characte")  # its write cut short
    assert main(["train", str(_spec_file(tmp_path)), "--run-dir", str(run), "--steps", "32"]) == 0
    assert checkpoint.list_steps(run / "checkpoints") == [32]
    assert _leftovers(run) == []


@pytest.mark.slow
def test_a_checkpoint_is_written_every_checkpoint_seconds(tmp_path):
    run = tmp_path / "run"
    train.train(spec_lib.from_dict(TINY), run, steps=4 * ITERATION, checkpoint_steps=10**9,
                checkpoint_seconds=0.0, keep=10, **QUIET)
    assert checkpoint.list_steps(run / "checkpoints") == [32, 64, 96, 128]


# -- metrics.jsonl torn by a kill -----------------------------------------------------------

@pytest.mark.slow
def test_a_torn_last_line_of_metrics_is_dropped_in_one_line(tmp_path, capsys):
    spec, run = spec_lib.from_dict(TINY), tmp_path / "run"
    train.train(spec, run, steps=128, checkpoint_steps=128, **QUIET)
    with open(run / "metrics.jsonl", "a") as f:
        f.write('{"step": 192, "Environment/Cumul')  # a kill mid-write
    capsys.readouterr()
    out = train.train(spec, run, steps=192, resume=True, **QUIET)
    assert out["step"] == 192
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "metrics.jsonl" in err and "torn" in err
    assert _report_steps(run) == [64, 128, 192]


# -- the newest checkpoint truncated or corrupted ------------------------------------------

def _truncated(data: bytes) -> bytes:
    return data[: len(data) // 2]


def _flipped(data: bytes) -> bytes:
    i = len(data) - 100
    return data[:i] + bytes([data[i] ^ 0xFF]) + data[i + 1:]


@pytest.mark.slow
@pytest.mark.parametrize("damage", [_truncated, _flipped], ids=["truncated", "corrupted"])
def test_a_damaged_newest_checkpoint_is_named_and_the_previous_one_resumed(tmp_path, capsys,
                                                                            damage):
    spec_file, run = _spec_file(tmp_path), tmp_path / "run"
    train.train(spec_lib.from_dict(TINY), run, steps=128, checkpoint_steps=64, **QUIET)
    newest = checkpoint.path_for(run / "checkpoints", 128)
    newest.write_bytes(damage(newest.read_bytes()))
    capsys.readouterr()
    assert main(["train", str(spec_file), "--run-dir", str(run), "--resume", "--steps", "192"]) == 0
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and newest.name in err, err
    assert "at step 64 " in out  # the previous checkpoint
    assert checkpoint.list_steps(run / "checkpoints") == [64, 192]
    assert (run / "checkpoints" / (newest.name + checkpoint.CORRUPT)).is_file()  # kept aside
    assert policy.load(run).step == 192


# -- a full disk ----------------------------------------------------------------------------

@pytest.mark.slow
def test_a_full_disk_stops_in_one_line_and_the_run_resumes_once_freed(tmp_path, monkeypatch):
    spec, run = spec_lib.from_dict(TINY), tmp_path / "run"
    write = checkpoint._write_durably

    def disk_full_after_the_first_checkpoint(tmp, data):
        if ".ckpt" in tmp.name and checkpoint.list_steps(run / "checkpoints"):
            with open(tmp, "wb") as f:
                f.write(data[:100])  # as far as the space went
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        write(tmp, data)

    monkeypatch.setattr(checkpoint, "_write_durably", disk_full_after_the_first_checkpoint)
    with pytest.raises(UsageError) as caught:
        train.train(spec, run, steps=192, checkpoint_steps=64, **QUIET)
    message = str(caught.value)
    assert "\n" not in message and "No space left on device" in message
    assert "step 64 is intact" in message and "--resume" in message
    assert checkpoint.list_steps(run / "checkpoints") == [64]
    checkpoint.read(checkpoint.path_for(run / "checkpoints", 64))  # intact
    assert _leftovers(run) == []
    monkeypatch.undo()  # space freed
    out = train.train(spec, run, resume=True, checkpoint_steps=64, **QUIET)
    assert out["step"] == 192 and not out["stopped"]
    assert _report_steps(run) == [64, 128, 192]


@pytest.mark.slow
@pytest.mark.parametrize("code, problem", [
    (errno.ENOSPC, "No space left on device: its checkpoint of step 64 is intact; free space, "
                   "then continue with --resume"),
    (errno.EIO, "Input/output error"),
], ids=["ENOSPC", "EIO"])
def test_a_failed_event_file_write_stops_in_one_line_naming_it(tmp_path, monkeypatch, capsys,
                                                               code, problem):
    """TensorBoard's event file fails after the first checkpoint: `anima train` says so in
    one line naming the file, exit 2 (it was a traceback in tensorboardX's writer thread,
    then a hang)."""
    run = tmp_path / "run"
    add_scalar = logger.EventFile.add_scalar

    def failing_after_the_first_checkpoint(self, *args):
        if checkpoint.list_steps(run / "checkpoints"):
            raise OSError(code, os.strerror(code))
        add_scalar(self, *args)

    monkeypatch.setattr(logger.EventFile, "add_scalar", failing_after_the_first_checkpoint)
    for key, value in (("report_steps", 64), ("checkpoint_steps", 64)):
        monkeypatch.setitem(train.runner.train.__kwdefaults__, key, value)
    argv = ["train", str(_spec_file(tmp_path)), "--run-dir", str(run), "--steps", "192"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    (events,) = run.glob("events.out.tfevents.*")
    assert err == f"error: {events}: {problem}\n"
    assert checkpoint.list_steps(run / "checkpoints") == [64]


def _events(path):
    """The events of a TensorBoard event file, each record's two CRCs checked."""
    from tensorboardX.proto.event_pb2 import Event
    from tensorboardX.record_writer import masked_crc32c

    data, events = path.read_bytes(), []
    while data:
        (n,), (length_crc,) = struct.unpack("<Q", data[:8]), struct.unpack("<I", data[8:12])
        body, (body_crc,) = data[12:12 + n], struct.unpack("<I", data[12 + n:16 + n])
        assert length_crc == masked_crc32c(data[:8]) and body_crc == masked_crc32c(body)
        events.append(Event.FromString(body))
        data = data[16 + n:]
    return events


def test_the_event_file_holds_what_tensorboardX_wrote(tmp_path):
    """The run's event file, now written in the training's thread, holds the events
    tensorboardX's SummaryWriter wrote: the scalars (tags as it cleans them) and, on a
    resume, the restart that hides the events past the resumed step."""
    from tensorboardX import SummaryWriter

    row = {"step": 96, "wall_time": 1234.5, "Perf/steps_per_s": 10.0, "Loss/value": None,
           "Environment/Cumulative Reward": 0.5, "iteration": 3}
    ours, theirs = tmp_path / "ours", tmp_path / "theirs"
    ours.mkdir()
    log = logger.Logger(ours, 64, True, progress=lambda line: None, note=print)
    log.write(row, 192)
    log.close()
    writer = SummaryWriter(str(theirs), purge_step=64)
    for k, v in row.items():
        if "/" in k and v is not None:
            writer.add_scalar(k, v, row["step"], walltime=row["wall_time"])
    writer.close()

    def essence(events):
        return ([(e.step, e.wall_time, v.tag, v.simple_value) for e in events
                 for v in e.summary.value],
                [(e.step, e.session_log.status) for e in events if e.HasField("session_log")],
                events[0].file_version)

    (mine,), (reference,) = ours.glob("events.out.tfevents.*"), theirs.glob("events.out.tfevents.*")
    assert essence(_events(mine)) == essence(_events(reference))
    assert essence(_events(mine))[0][1][2] == "Environment/Cumulative_Reward"


def test_a_resume_in_the_same_second_keeps_the_earlier_attempts_events(tmp_path, monkeypatch):
    """Two attempts that start in the same second (a run killed at once and resumed): the
    second writes a file of its own, and the first's events are all still there."""
    monkeypatch.setattr(logger.time, "time", lambda: 1234.5)
    row = {"step": 64, "wall_time": 1234.5, "Perf/steps_per_s": 10.0}
    for start, resumed in ((0, False), (64, True)):
        log = logger.Logger(tmp_path, start, resumed, progress=lambda line: None, note=print)
        log.write({**row, "step": start + 64}, 192)
        log.close()
    first, second = sorted(tmp_path.glob("events.out.tfevents.*"), key=lambda p: len(p.name))
    assert second.name == first.name + ".1"
    assert [e.step for e in _events(first) if e.summary.value] == [64]
    assert [e.step for e in _events(second) if e.summary.value] == [128]


def test_a_failed_atomic_write_keeps_the_old_content_and_no_temporary_file(tmp_path, monkeypatch):
    path = tmp_path / "spec.yaml"
    checkpoint.write_atomic(path, b"old")

    def full(tmp, data):
        tmp.write_bytes(data[:1])
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(checkpoint, "_write_durably", full)
    with pytest.raises(OSError):
        checkpoint.write_atomic(path, b"new")
    assert path.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["spec.yaml"]


def test_stale_temporary_files_are_found_and_removed(tmp_path):
    for name in ("step_000000000064.ckpt.tmp4242", "step_000000000064.tmp77", "notes.txt",
                 "step_000000000064.ckpt"):
        (tmp_path / name).write_text("x")
    removed = checkpoint.remove_temporaries(tmp_path)
    assert sorted(p.name for p in removed) == ["step_000000000064.ckpt.tmp4242",
                                               "step_000000000064.tmp77"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "step_000000000064.ckpt"]


# -- one writer per run directory ----------------------------------------------------------

def test_a_second_train_on_a_held_run_dir_is_refused_in_one_line(tmp_path, capsys):
    run = tmp_path / "run"
    argv = ["train", str(_spec_file(tmp_path)), "--run-dir", str(run)]
    holder = f"pid {os.getpid()} on {socket.gethostname()}"
    run.mkdir()
    with lock.held(run):
        assert (run / lock.NAME).read_text() == holder + "\n"
        assert main(argv) == 2  # a fresh start
        rundir.write_snapshot(run, spec_lib.from_dict(TINY))
        assert main([*argv, "--resume"]) == 2
    refusal = (f"error: {run} is being trained by {holder}: wait for it or stop it, "
               "or choose another --run-dir")
    assert capsys.readouterr().err.splitlines() == [refusal, refusal]
    assert not (run / lock.NAME).exists()  # removed by its holder


HOLD = """
import sys, time
from anima.train import lock
with lock.held(sys.argv[1]):
    print("held", flush=True)
    time.sleep(600)
"""


@pytest.mark.slow
def test_the_lock_of_a_process_killed_9_is_taken_over(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(tmp_path)], stdout=subprocess.PIPE,
                              text=True, env={**os.environ, "JAX_PLATFORMS": "cpu"})
    try:
        assert holder.stdout.readline() == "held\n"
        with pytest.raises(UsageError, match=f"being trained by pid {holder.pid} on "):
            with lock.held(tmp_path):
                pass
    finally:
        holder.kill()
        holder.wait()
    assert (tmp_path / lock.NAME).read_text().startswith(f"pid {holder.pid} ")  # left behind
    with lock.held(tmp_path):  # taken over
        now = (tmp_path / lock.NAME).read_text()
    assert now == f"pid {os.getpid()} on {socket.gethostname()}\n"
