"""MJX throughput on JAX's default device (a GPU when there is one): what
``benchmarks/gpu.sh`` prints between the device and the training run.

Three figures per number of characters, each after its compilation:

- ``physics``: raw MJX physics steps/s (simulations × substeps / wall time),
  :meth:`anima.physics.mjx.Physics.step` alone under random PD targets at full
  strength, diverged simulations reset, 16 control steps per jitted scan;
- ``env``: decisions/s of the whole device environment step under random
  actions (physics + info, targets, rewards, terminations, resets,
  observations: :meth:`anima.train.device.DeviceEnv.step`), one scan of 16;
- ``train``: decisions/s end to end of one training iteration (the rollout
  scan, then the PPO update) with the spec's learner settings at that many
  characters, the first (compiling) iteration left out.

With ``--cpu-baseline``, the same physics and env figures of the CPU backend
(``mujoco.batch``, all cores) are measured in the same run, for ratios.
Usage::

    python benchmarks/gpu.py [--spec presets/velocity-run.yaml] [--nsim 4096 16384]
                             [--seconds 5] [--iterations 3] [--cpu-baseline] [--json]
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from pathlib import Path

if __package__ in (None, ""):  # run as a script from a checkout
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from anima import spec as spec_lib  # noqa: E402
from anima import env as env_lib  # noqa: E402
from anima.train import device  # noqa: E402
from anima.ppo.learner import Learner, resolve  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SCAN = 16  # control steps per jitted call


def _rate(fn, units: float, seconds: float) -> float:
    """units/s of ``fn`` (blocking), after one compiling call and one warm-up."""
    jax.block_until_ready(fn())
    jax.block_until_ready(fn())
    n, start = 0, time.perf_counter()
    while True:
        jax.block_until_ready(fn())
        n += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return n * units / elapsed


def physics_rate(dev: device.DeviceEnv, seconds: float) -> float:
    phys, lay, b = dev.physics, dev.tables.layout, dev.nsim
    lo, hi = jnp.asarray(lay.dof_range[:, 0]), jnp.asarray(lay.dof_range[:, 1])
    full = jnp.ones((b, len(lay.torque_limit)))
    qpos0 = jnp.broadcast_to(jnp.asarray(lay.qpos0, jnp.float32), (b, lay.nq))
    qvel0 = jnp.zeros((b, lay.nv))

    @jax.jit
    def run(data, key):
        def body(data, k):
            targets = jax.random.uniform(k, (b, lo.size), minval=lo, maxval=hi)
            data, diverged = phys.step(data, targets, full)
            return phys.reset(data, diverged, qpos0, qvel0), None
        return jax.lax.scan(body, data, jax.random.split(key, SCAN))[0]

    state = {"data": jax.jit(dev.init)(0).data, "key": jax.random.PRNGKey(0)}

    def call():
        state["key"], k = jax.random.split(state["key"])
        state["data"] = run(state["data"], k)
        return state["data"].qpos

    return _rate(call, b * SCAN * phys.substeps, seconds)


def env_rate(dev: device.DeviceEnv, action_dim: int, seconds: float) -> float:
    b = dev.nsim

    @jax.jit
    def run(carry, key):
        def body(carry, k):
            action = jax.random.uniform(k, (b, action_dim), minval=-1.0, maxval=1.0)
            return dev.step(carry, action)[0], None
        return jax.lax.scan(body, carry, jax.random.split(key, SCAN))[0]

    state = {"carry": jax.jit(dev.init)(0), "key": jax.random.PRNGKey(1)}

    def call():
        state["key"], k = jax.random.split(state["key"])
        state["carry"] = run(state["carry"], k)
        return state["carry"].obs

    return _rate(call, b * SCAN, seconds)


def train_rate(dev: device.DeviceEnv, spec, iterations: int) -> tuple[float, dict]:
    cfg = resolve(spec.training, envs=dev.nsim)
    learner = Learner(cfg, dev.tables.obs_dim, dev.tables.action_dim)
    state = learner.init(cfg.seed)
    collect = jax.jit(functools.partial(device.collect, dev, learner, cfg.unroll))
    carry = jax.jit(dev.init)(cfg.seed)
    times = []
    for _ in range(iterations + 1):
        t0 = time.perf_counter()
        carry, data, _ = collect(state, carry)
        state, metrics = learner.update(state, data, np.float32(cfg.learning_rate))
        jax.block_until_ready(metrics)
        times.append(time.perf_counter() - t0)
    return cfg.buffer_size / float(np.mean(times[1:])), {
        "envs": cfg.envs, "unroll": cfg.unroll, "hidden": list(cfg.hidden),
        "minibatches": cfg.minibatches, "epochs": cfg.epochs, "first_iteration_s": times[0]}


def cpu_rates(spec, nsim: int, seconds: float) -> dict:
    from anima import bench

    r = bench.measure(spec, nsim, seconds=seconds)
    return {"physics_steps_per_s": r["physics_steps_per_s"], "env_steps_per_s": r["env_steps_per_s"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--spec", default=str(ROOT / "presets" / "velocity-run.yaml"))
    ap.add_argument("--nsim", type=int, nargs="+", default=[4096, 16384])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--iterations", type=int, default=3)
    ap.add_argument("--training", default=None, help="training preset override (walker|fast)")
    ap.add_argument("--cpu-baseline", action="store_true")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    spec = spec_lib.load(Path(args.spec))
    if args.training:
        spec = spec.model_copy(update={"training": spec.training.model_copy(
            update={"preset": args.training})})
    tables = env_lib.tables(spec)
    out = {"device": str(jax.devices()[0]), "platform": jax.devices()[0].platform,
           "spec": Path(args.spec).name, "sizes": []}
    for n in args.nsim:
        t0 = time.perf_counter()
        dev = device.DeviceEnv(tables, n)
        row = {"nsim": n}
        row["physics_steps_per_s"] = physics_rate(dev, args.seconds)
        row["env_steps_per_s"] = env_rate(dev, tables.action_dim, args.seconds)
        row["train_steps_per_s"], row["train_config"] = train_rate(dev, spec, args.iterations)
        if args.cpu_baseline:
            row["cpu"] = cpu_rates(spec, n, args.seconds)
        row["wall_s"] = time.perf_counter() - t0
        out["sizes"].append(row)
        if not args.json:
            cpu = row.get("cpu")
            extra = (f"   [CPU mujoco.batch: physics {cpu['physics_steps_per_s']:,.0f}/s, "
                     f"env {cpu['env_steps_per_s']:,.0f}/s]" if cpu else "")
            print(f"nsim {n:>6}: physics {row['physics_steps_per_s']:>12,.0f} steps/s   "
                  f"physics+features {row['env_steps_per_s']:>10,.0f} decisions/s   "
                  f"training {row['train_steps_per_s']:>10,.0f} decisions/s   "
                  f"({row['wall_s']:.0f} s){extra}", flush=True)
    if args.json:
        print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

