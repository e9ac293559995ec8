"""The seed's Walker (ML-Agents' Walker), rebuilt in MJCF at human proportions.

16 bodies, 13 actuated joints, 26 DoFs; hands are fixed to the forearms.
Joint ranges are ML-Agents' (degrees); the seed's X axis (flexion) is our y,
its Y (twist) our z, its Z (lateral bend) our x. For the limbs, the second DoF
of the thigh and of the upper arm is abduction (about x).
"""

from anima.characters import HERE, Character, Dof, Joint

Y, NY, X, Z = (0.0, 1.0, 0.0), (0.0, -1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)


def _trunk(name: str, limit: float) -> Joint:
    return Joint(
        name,
        (
            Dof(f"{name}_flex", Y, (-20.0, 20.0), +1),
            Dof(f"{name}_twist", Z, (-20.0, 20.0), -1),
            Dof(f"{name}_bend", X, (-15.0, 15.0), -1),
        ),
        torque_limit=limit, kp=limit * 2.0, kv=limit * 0.1,
    )


def _side(side: str) -> tuple[Joint, ...]:
    def dof(joint: str, dof_name: str, axis, lo: float, hi: float, mirror: int) -> Dof:
        # the right side uses the same axis with the mirrored range [-hi, -lo]
        # for DoFs that flip under the mirror; ranges here are symmetric or flexions
        if side == "right" and mirror < 0:
            lo, hi = -hi, -lo
        return Dof(f"{side}_{joint}_{dof_name}", axis, (lo, hi), mirror)

    def joint(name: str, dofs, limit: float, kp: float = 2.0, kv: float = 0.1) -> Joint:
        # kp, kv: gains per N·m of torque limit
        return Joint(f"{side}_{name}", tuple(dofs), torque_limit=limit, kp=limit * kp,
                     kv=limit * kv)

    return (
        joint("thigh", [dof("thigh", "flex", Y, -90, 60, +1),
                        dof("thigh", "abduct", X, -40, 40, -1)], 300.0),
        joint("shin", [dof("shin", "flex", Y, 0, 120, +1)], 250.0),
        joint("foot", [dof("foot", "flex", Y, -20, 20, +1),
                       dof("foot", "invert", X, -20, 20, -1),
                       dof("foot", "twist", Z, -20, 20, -1)], 120.0,
              # stiff ankles: two ankles must out-stiffen gravity's toppling torque
              # (about m·g·h_com = 70·9.81·0.99 ≈ 680 N·m/rad) to stand on PD alone
              kp=5.0),
        joint("upper_arm", [dof("upper_arm", "flex", NY, -60, 120, +1),
                            dof("upper_arm", "abduct", X, -100, 100, -1)], 100.0),
        joint("forearm", [dof("forearm", "flex", NY, 0, 160, +1)], 80.0),
    )


_JOINTS = (
    _trunk("spine", 250.0),
    _trunk("chest", 200.0),
    Joint("head", (Dof("head_flex", NY, (-30.0, 10.0), +1),
                   Dof("head_twist", Z, (-20.0, 20.0), -1)),
          torque_limit=60.0, kp=120.0, kv=6.0),
    *_side("left"),
    *_side("right"),
)

WALKER = Character(
    name="walker",
    mjcf=HERE / "walker.xml",
    root="pelvis",
    bodies=(
        "pelvis", "spine", "chest", "head",
        "left_thigh", "left_shin", "left_foot",
        "right_thigh", "right_shin", "right_foot",
        "left_upper_arm", "left_forearm", "left_hand",
        "right_upper_arm", "right_forearm", "right_hand",
    ),
    joints=_JOINTS,
    limb_pairs={
        "thighs": ("left_thigh", "right_thigh"),
        "shins": ("left_shin", "right_shin"),
        "feet": ("left_foot", "right_foot"),
        "arms": ("left_upper_arm", "right_upper_arm"),
        "forearms": ("left_forearm", "right_forearm"),
    },
    ground_ok=frozenset({"left_foot", "right_foot"}),
    roles={
        "pelvis": "pelvis", "chest": "chest", "head": "head",
        "left_hand": "left_hand", "right_hand": "right_hand",
        "left_foot": "left_foot", "right_foot": "right_foot",
    },
    poses={
        "stand": {},
        "crouch": {
            "left_thigh_flex": -45.0, "right_thigh_flex": -45.0,
            "left_shin_flex": 80.0, "right_shin_flex": 80.0,
            "left_foot_flex": -20.0, "right_foot_flex": -20.0,
            "spine_flex": 15.0, "chest_flex": 10.0,
        },
        "arms_forward": {
            "left_upper_arm_flex": 90.0, "right_upper_arm_flex": 90.0,
        },
        "run_ready": {
            "left_thigh_flex": -25.0, "right_thigh_flex": 10.0,
            "left_shin_flex": 30.0, "right_shin_flex": 20.0,
            "left_upper_arm_flex": -20.0, "right_upper_arm_flex": 20.0,
            "left_forearm_flex": 70.0, "right_forearm_flex": 70.0,
            "spine_flex": 5.0,
        },
    },
)
