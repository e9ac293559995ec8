"""The spec: what a user declares, loaded once into frozen, typed models.

A spec is a YAML file (see ``presets/`` for examples)::

    character: walker
    realtime_info:
      - {label: CoMVelX, min: 0.0, max: 3.0, generation: sweep}
    rewards:
      - {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 1.5, priority: 0.3}
    symmetry: {thighs: A, shins: A}

:func:`load`, :func:`loads` and :func:`from_dict` validate everything at the
edge and raise :class:`SpecError` with one line naming the field and the rule
(``rewards[1].tol_max: must be greater than tol_min (got 0.5 <= 2.0)``);
nothing downstream re-checks the spec. The models store normalized values
(symmetry for every limb pair, locks as canonical tuples, poses resolved to
DoF angles); derived things such as the reward terms are computed from them
(:meth:`Spec.reward_terms`), never stored. :func:`dump` writes YAML that loads
back to an equal spec, in the user's structure rather than every default.

Validation order: the top level's keys, then each section in the order of
the file format (character, plugins, scene, physics, poses, initial_pose,
realtime_info, realtime_positions, rewards, symmetry, locks, termination,
training), then the checks across sections; the first error is reported.

The modules, one job each: :mod:`~anima.spec.errors` (SpecError and its
messages), :mod:`~anima.spec.values` (the value types of fields),
:mod:`~anima.spec.resolve` (the rules that need the character, the scenes, the
labels or files), :mod:`~anima.spec.models` (the models),
:mod:`~anima.spec.terms` (the derived reward terms), :mod:`~anima.spec.lint`
(the warnings), :mod:`~anima.spec.yaml_format` (the YAML dialect),
:mod:`~anima.spec.io` (load and dump) and :mod:`~anima.spec.report` (what
``anima check`` reports).
"""

from anima.spec.errors import SpecError
from anima.spec.io import dump, from_dict, load, loads, relocated, to_dict
from anima.spec.models import (
    ErrorReward,
    Physics,
    RealtimeInfo,
    RealtimePosition,
    Reward,
    Scene,
    Spec,
    Termination,
    Training,
)
from anima.spec.report import check_report
from anima.spec.terms import RewardTerm
from anima.spec.values import GENERATIONS
from anima.spec.yaml_format import read_yaml

__all__ = [
    "GENERATIONS", "ErrorReward", "Physics", "RealtimeInfo", "RealtimePosition", "Reward",
    "RewardTerm", "Scene", "Spec", "SpecError", "Termination", "Training",
    "check_report", "dump", "from_dict", "load", "loads", "read_yaml", "relocated", "to_dict",
]
