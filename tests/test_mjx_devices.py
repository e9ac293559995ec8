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

from anima import policy
from anima.errors import UsageError
from anima.physics import mjx as mjx_lib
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
    """The same seed on one device and split over two: the same reports and parameters
    after two iterations, to float32 rounding (the devices sum in another order)."""
    one, two = _train(tmp_path / "one", 1), _train(tmp_path / "two", 2)
    assert (one["devices"], two["devices"]) == (1, 2)
    assert one["step"] == two["step"] == DECISIONS
    rows = {k: [json.loads(ln) for ln in (tmp_path / k / "metrics.jsonl").read_text().splitlines()]
            for k in ("one", "two")}
    assert len(rows["one"]) == len(rows["two"]) == ITERATIONS
    for a, b in zip(rows["one"], rows["two"]):
        for key in COMPARED:  # None: no episode ended yet, in either
            assert a[key] == (None if b[key] is None else pytest.approx(b[key], rel=1e-3, abs=1e-5)), key
    p1, p2 = (jax.tree.leaves(policy.load(tmp_path / k).params) for k in ("one", "two"))
    worst = max(float(np.max(np.abs(np.asarray(x) - np.asarray(y)))) for x, y in zip(p1, p2))
    print(f"\nlargest parameter difference, one device against two: {worst:.2e}")
    assert worst < 1e-4


def test_characters_must_split_evenly_over_the_devices():
    class Dev:
        platform = "gpu"

    with pytest.raises(UsageError, match=r"^training\.envs: 63 characters do not split evenly "
                                         r"over the 2 gpu devices; give a multiple of 2$"):
        Devices(63, devices=[Dev(), Dev()])
