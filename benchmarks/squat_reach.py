"""How low the squat preset's Walker can take its pelvis, and at what cost in balance.

    python benchmarks/squat_reach.py [presets/squat.yaml] [--heights 0.40 0.44 ...] [--starts 40]

A kinematic bound for the squat preset (docs/results.md). It builds the preset's model
(its initial pose and locks, as training does) and, for each pelvis height, finds the
sagittal, left/right-symmetric pose within the joint ranges that keeps the centre of
mass horizontally closest to the feet (CoMHorDistToFeet), subject to what the locks
hold: each translation-locked foot keeps its origin (the ankle) at its initial point,
each rotation-locked body keeps its initial pitch; and no part of the body goes below
the ground. It also reports the lowest pelvis reachable at all. No dynamics, no torque
limits: a bound on what a policy can do, not a prediction of what it will do.
Several random starts of SLSQP, best kept.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import mujoco
import numpy as np
from scipy.optimize import minimize

from anima import spec as spec_lib
from anima.physics.model import build, character_geoms, geom_low_points

ROOT = Path(__file__).resolve().parent.parent
# sagittal DoFs, both sides alike
SIDE_DOFS = ("thigh_flex", "shin_flex", "foot_flex", "upper_arm_flex", "forearm_flex")
TRUNK_DOFS = ("spine_flex", "chest_flex", "head_flex")


class Reach:
    """x = (root x, root z, root pitch, the side DoFs, the trunk DoFs) -> the pose's numbers."""

    def __init__(self, spec):
        char = spec.character_desc
        self.m, lay = build(char, scene="flat", pose_deg=spec.initial_pose, locks=spec.locks)
        self.d = mujoco.MjData(self.m)
        m, d = self.m, self.d
        self.jnt = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
        self.body = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)
        self.root = self.body(char.root)
        self.feet = [self.body(f"{s}_foot") for s in ("left", "right")]
        self.geoms = character_geoms(m, [self.body(b) for b in char.bodies])
        d.qpos[:] = lay.qpos0
        mujoco.mj_kinematics(m, d)
        kinds = dict(spec.locks or {})
        self.pinned = {}  # body -> its origin's initial point; one of each mirrored pair
        for b, k in kinds.items():
            point = d.xpos[self.body(b)].copy()
            if "translation" in k and not any(np.allclose(point[[0, 2]], q[[0, 2]])
                                              for q in self.pinned.values()):
                self.pinned[self.body(b)] = point
        # a rotation-locked body under a rotation-locked parent (the head under the
        # chest) keeps its joints at their initial angles, as the built model does
        parent = lambda b: mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY,
                                             m.body_parentid[self.body(b)])
        frozen = {b for b, k in kinds.items()
                  if "rotation" in k and "rotation" in kinds.get(parent(b), ())}
        self.pitched = {self.body(b): self._pitch(self.body(b))
                        for b, k in kinds.items() if "rotation" in k and b not in frozen}
        self.root_qpos = d.qpos[:7].copy()

        def trunk_range(n):
            j = self.jnt(n)
            if mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.jnt_bodyid[j]) in frozen:
                q = float(d.qpos[m.jnt_qposadr[j]])
                return (q, q)
            return tuple(m.jnt_range[j])

        self.bounds = [(-1.0, 1.0), (0.0, 1.5), (-np.pi / 2, np.pi / 2)] + \
            [tuple(m.jnt_range[self.jnt("left_" + n)]) for n in SIDE_DOFS] + \
            [trunk_range(n) for n in TRUNK_DOFS]

    def _pitch(self, b) -> float:
        xmat = self.d.xmat[b]
        return float(np.arctan2(xmat[2], xmat[8]))  # R[0,2], R[2,2]

    def pose(self, x):
        m, d = self.m, self.d
        d.qpos[:] = 0.0
        d.qpos[:7] = self.root_qpos
        d.qpos[0], d.qpos[2] = x[0], x[1]
        d.qpos[3:7] = [np.cos(x[2] / 2), 0.0, np.sin(x[2] / 2), 0.0]
        for side in ("left", "right"):
            for n, v in zip(SIDE_DOFS, x[3:8]):
                d.qpos[m.jnt_qposadr[self.jnt(f"{side}_{n}")]] = v
        for n, v in zip(TRUNK_DOFS, x[8:]):
            d.qpos[m.jnt_qposadr[self.jnt(n)]] = v
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)

    def pelvis_z(self, x) -> float:
        self.pose(x)
        return float(self.d.xpos[self.root][2])

    def com_offset(self, x) -> float:
        """Horizontal (x) distance of the centre of mass from the feet's midpoint."""
        self.pose(x)
        feet_x = np.mean([self.d.xpos[f][0] for f in self.feet])
        return float(self.d.subtree_com[self.root][0] - feet_x)

    def locks(self, x) -> np.ndarray:
        """Zero where the pose keeps every lock: pinned origins (x, z), held pitches."""
        self.pose(x)
        out = [self.d.xpos[b][[0, 2]] - p[[0, 2]] for b, p in self.pinned.items()]
        out += [[self._pitch(b) - p] for b, p in self.pitched.items()]
        return np.concatenate(out) if out else np.zeros(0)

    def clearance(self, x) -> float:
        """The character's lowest point (>= 0: nothing below the ground)."""
        self.pose(x)
        return float(geom_low_points(self.m, self.d, self.geoms)[:, 2].min())

    def solve(self, objective, height: float | None, starts: int, rng):
        cons = [{"type": "eq", "fun": self.locks},
                {"type": "ineq", "fun": self.clearance}]
        if height is not None:
            cons.append({"type": "eq", "fun": lambda x: self.pelvis_z(x) - height})
        best = None
        for _ in range(starts):
            x0 = np.array([rng.uniform(lo, hi) for lo, hi in self.bounds])
            r = minimize(objective, x0, bounds=self.bounds, constraints=cons, method="SLSQP",
                         options={"maxiter": 400})
            if r.success and (best is None or r.fun < best.fun):
                best = r
        return best


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("spec", nargs="?", default=str(ROOT / "presets" / "squat.yaml"))
    p.add_argument("--heights", type=float, nargs="+", default=[0.40, 0.44, 0.48, 0.52, 0.56, 0.70])
    p.add_argument("--starts", type=int, default=40)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    try:
        spec = spec_lib.load(args.spec)
    except (OSError, spec_lib.SpecError) as err:
        print(f"error: {args.spec}: {err}", file=sys.stderr)
        return 2
    reach, rng = Reach(spec), np.random.default_rng(args.seed)
    low = reach.solve(reach.pelvis_z, None, args.starts, rng)
    if low is None:
        print(f"error: no pose keeps the locks of {args.spec} (tried {args.starts} starts)",
              file=sys.stderr)
        return 1
    print(f"lowest pelvis the locks and joint ranges allow: {reach.pelvis_z(low.x):.3f} m "
          f"(CoM {reach.com_offset(low.x):+.3f} m from the feet)")
    print("| pelvis height (m) | CoM off the feet, at least (m) |")
    print("| ---: | ---: |")
    for h in args.heights:
        r = reach.solve(lambda x: reach.com_offset(x) ** 2, h, args.starts, rng)
        print(f"| {h:.2f} | {'unreachable' if r is None else f'{abs(reach.com_offset(r.x)):.3f}'} |",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
