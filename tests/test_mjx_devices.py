"""The MJX collector over every local device (data parallel, anima.train.device.Devices).

On the CPU, XLA shows two host devices when told so before JAX starts
(``--xla_force_host_platform_device_count=2``), so each training here runs in a
subprocess of its own. The character is two arms on a ball (tests/data/arms/), small
enough that jaxlib factors its mass matrices in place: jaxlib 0.10.2's batched LAPACK
kernels split a large batch over XLA's intra-op thread pool and wait for it, and with as
many forced devices as cores each device holds one pool thread in such a wait, so a
Walker at 32 characters per device over 2 cores deadlocks (seen in gdb: both pool
threads in ``ParallelBatchMap``). A GPU factors on the GPU (docs/training.md).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
import pytest

from anima import evaluate, policy
from anima.errors import UsageError
from anima.physics import mjx as mjx_lib
from anima.ppo import networks
from anima.train.device import Devices

pytestmark = pytest.mark.skipif(mjx_lib.import_error() is not None,
                                reason=str(mjx_lib.import_error()))

SPEC = Path(__file__).parent / "data" / "arms" / "spec.yaml"  # 32 characters x 8 steps
ENVS, UNROLL, ITERATIONS = 32, 8, 2
DECISIONS = ENVS * UNROLL * ITERATIONS
COMPARED = ("Environment/Cumulative Reward", "Tracking/CoMVelX", "Losses/Value Loss",
            "Losses/Policy Loss", "Policy/Entropy")

TRAIN = f"""
import json, sys
import jax
from anima import spec, train
out = train.train(spec.load(sys.argv[1]), sys.argv[2], steps={DECISIONS},
                  report_steps={ENVS * UNROLL}, progress=print)
print(json.dumps({{"devices": len(jax.local_devices()), "step": out["step"]}}))
"""


def _train(run: Path, devices: int) -> dict:
    env = {**os.environ, "JAX_PLATFORMS": "cpu",
           "XLA_FLAGS": f"--xla_force_host_platform_device_count={devices}"}
    res = subprocess.run([sys.executable, "-c", TRAIN, str(SPEC), str(run)], env=env,
                         capture_output=True, text=True, timeout=1800)
    assert res.returncode == 0, res.stderr[-3000:]
    assert f"on {devices} cpu device(s)" in res.stdout, res.stdout
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_two_devices_train_as_one_within_float_tolerance(tmp_path):
    """The same seed on one device and split over two: after two iterations, the same
    reports, parameters and actions, to float32 rounding (the devices sum in another
    order; :func:`_carries_signal` says which weights that rounding moves more)."""
    one, two = _train(tmp_path / "one", 1), _train(tmp_path / "two", 2)
    assert (one["devices"], two["devices"]) == (1, 2)
    assert one["step"] == two["step"] == DECISIONS
    rows = {k: [json.loads(ln) for ln in (tmp_path / k / "metrics.jsonl").read_text().splitlines()]
            for k in ("one", "two")}
    assert len(rows["one"]) == len(rows["two"]) == ITERATIONS
    for a, b in zip(rows["one"], rows["two"]):
        for key in COMPARED:  # None: no episode ended yet, in either
            assert a[key] == (None if b[key] is None else pytest.approx(b[key], rel=1e-3, abs=1e-5)), key
    one_policy, two_policy = (policy.load(tmp_path / k) for k in ("one", "two"))
    signal = _carries_signal(one_policy.normalizer)
    worst = max(_largest_difference(one_policy.params, two_policy.params, signal).values())
    print(f"\nlargest parameter difference, one device against two: {worst:.2e}")
    assert worst < 1e-5
    env = evaluate.make_env(one_policy, 8)
    obs = env.reset()
    for _ in range(20):
        actions = one_policy.act(obs)
        np.testing.assert_allclose(two_policy.act(obs), actions, rtol=0, atol=1e-5)
        obs, *_ = env.step(actions)


def _carries_signal(normalizer) -> np.ndarray:
    """Per observation: whether it varied over the run beyond float32 rounding (std above
    1e-6). One that is zero in exact arithmetic is rounding noise, which differs with the
    order of the devices' sums; normalization scales that noise up, and Adam makes of
    its gradient a step of full size, so the first-layer weights it feeds differ by up to
    a learning-rate step between the runs while acting on an input of about zero."""
    prior = networks.normalizer_init(normalizer.mean.shape[0])
    var, count = np.asarray(normalizer.var, np.float64), float(normalizer.count)
    seen = (var * count - float(prior.var[0]) * float(prior.count)) / (count - float(prior.count))
    return seen > 1e-12


def _largest_difference(params, other, signal) -> dict:
    """Per parameter: the largest difference, over the first layers' weights of the
    observations that carry signal and over every other parameter whole."""
    out = {}
    for (path, a), b in zip(jax.tree_util.tree_flatten_with_path(params)[0], jax.tree.leaves(other)):
        name = jax.tree_util.keystr(path)
        a, b = np.asarray(a), np.asarray(b)
        if name.endswith("['Dense_0']['kernel']"):
            a, b = a[signal], b[signal]
        out[name] = float(np.max(np.abs(a - b)))
    return out

def test_characters_must_split_evenly_over_the_devices():
    class Dev:
        platform = "gpu"

    with pytest.raises(UsageError, match=r"^training\.envs: 63 characters do not split evenly "
                                         r"over the 2 gpu devices; give a multiple of 2$"):
        Devices(63, devices=[Dev(), Dev()])
