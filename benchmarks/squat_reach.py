"""How far the Walker's centre of mass must leave its feet to squat to a pelvis height.

    python benchmarks/squat_reach.py [--heights 0.40 0.44 ...] [--pose crouch] [--starts 40]

A kinematic bound for the squat preset (docs/results.md): for each pelvis height it
finds the sagittal, left/right-symmetric pose within the joint ranges that keeps the
centre of mass horizontally closest to the feet (CoMHorDistToFeet), with both feet
flat on the ground and the chest within 5 degrees of its pitch in the preset's initial
pose (the preset locks the chest's rotation there: 25 degrees forward in `crouch`).
No dynamics, no torque limits: a bound on what the policy must accept, not a
prediction of what it will do. Several random starts of SLSQP, best kept.
"""
from __future__ import annotations

import argparse

import mujoco
import numpy as np
from scipy.optimize import minimize

from anima.characters.walker import WALKER
from anima.physics.model import build

LEG_ARM = ("thigh_flex", "shin_flex", "foot_flex", "upper_arm_flex", "forearm_flex")
TRUNK = ("spine_flex", "chest_flex")
CHEST_SLACK = np.radians(5.0)


class Kinematics:
    """Pose -> (pelvis height above the soles, foot pitch, chest pitch, CoM-x minus feet-x)."""

    def __init__(self):
        self.m = mujoco.MjModel.from_xml_path(str(WALKER.mjcf))
        self.d = mujoco.MjData(self.m)
        m = self.m
        self.jnt = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
        body = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)
        self.pelvis, self.chest = body("pelvis"), body("chest")
        self.feet = (body("left_foot"), body("right_foot"))
        self.sole_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] in self.feet]
        # x = root pitch, then the leg and arm flexions (both sides), then the trunk
        self.bounds = [(-np.pi / 2, np.pi / 2)] + \
            [tuple(m.jnt_range[self.jnt("left_" + n)]) for n in LEG_ARM] + \
            [tuple(m.jnt_range[self.jnt(n)]) for n in TRUNK]

    def __call__(self, x):
        m, d = self.m, self.d
        d.qpos[:] = 0.0
        d.qpos[3:7] = [np.cos(x[0] / 2), 0.0, np.sin(x[0] / 2), 0.0]
        for side in ("left", "right"):
            for n, v in zip(LEG_ARM, x[1:6]):
                d.qpos[m.jnt_qposadr[self.jnt(f"{side}_{n}")]] = v
        for n, v in zip(TRUNK, x[6:8]):
            d.qpos[m.jnt_qposadr[self.jnt(n)]] = v
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        sole = min(d.geom_xpos[g][2] - self._half_height(g) for g in self.sole_geoms)
        pitch = lambda b: np.arctan2(d.xmat[b][2], d.xmat[b][8])  # R[0,2], R[2,2]
        feet_x = 0.5 * (d.xpos[self.feet[0]][0] + d.xpos[self.feet[1]][0])
        return (d.xpos[self.pelvis][2] - sole, pitch(self.feet[0]), pitch(self.chest),
                d.subtree_com[0][0] - feet_x)

    def _half_height(self, g) -> float:
        size = self.m.geom_size[g]
        return size[0] if self.m.geom_type[g] in (mujoco.mjtGeom.mjGEOM_SPHERE,
                                                  mujoco.mjtGeom.mjGEOM_CAPSULE) else size[2]


def chest_pitch(pose: str) -> float:
    """The chest's pitch (radians, forward positive) in the named initial pose."""
    model, lay = build(WALKER, pose_deg=WALKER.poses[pose])
    d = mujoco.MjData(model)
    d.qpos[:] = lay.qpos0
    mujoco.mj_kinematics(model, d)
    xmat = d.xmat[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "chest")]
    return float(np.arctan2(xmat[2], xmat[8]))


def closest_com(kin: Kinematics, height: float, chest: float, starts: int,
                rng) -> tuple[float, np.ndarray]:
    """The smallest |CoM-x - feet-x| of a pose with the pelvis at `height`, feet flat
    and the chest pitched `chest` radians (within CHEST_SLACK)."""
    cons = [{"type": "eq", "fun": lambda x: kin(x)[0] - height},
            {"type": "eq", "fun": lambda x: kin(x)[1]},
            {"type": "ineq", "fun": lambda x: CHEST_SLACK - abs(kin(x)[2] - chest)}]
    best = None
    for _ in range(starts):
        x0 = np.array([rng.uniform(lo, hi) for lo, hi in kin.bounds])
        r = minimize(lambda x: kin(x)[3] ** 2, x0, bounds=kin.bounds, constraints=cons,
                     method="SLSQP", options={"maxiter": 300})
        if r.success and (best is None or r.fun < best.fun):
            best = r
    if best is None:
        return float("nan"), np.full(8, np.nan)
    return abs(kin(best.x)[3]), best.x


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--heights", type=float, nargs="+", default=[0.40, 0.44, 0.48, 0.55, 0.70])
    p.add_argument("--pose", default="crouch", choices=sorted(WALKER.poses),
                   help="initial pose whose chest pitch the lock holds (squat: crouch)")
    p.add_argument("--starts", type=int, default=40)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    kin, rng = Kinematics(), np.random.default_rng(args.seed)
    chest = chest_pitch(args.pose)
    print(f"chest locked at {np.degrees(chest):.0f} deg forward ({args.pose}), feet flat")
    print("| pelvis height (m) | CoM behind/ahead of the feet, at least (m) |")
    print("| ---: | ---: |")
    for h in args.heights:
        off, _ = closest_com(kin, h, chest, args.starts, rng)
        print(f"| {h:.2f} | {off:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
