"""The frozen, typed models of a spec: one per section, and :class:`Spec` over them.

Keyword construction takes the YAML form (``Scene(type="stairs", steps=5)``,
``Spec(rewards=[...])``) and raises pydantic's ``ValidationError`` carrying the
rules; :mod:`anima.spec.io` turns its first error into a :class:`SpecError`.
Validation order: the top level's keys, then each section in the order of the
fields of :class:`Spec`, then the checks across sections.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal, Mapping

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationInfo,
    field_validator,
    model_validator,
)

from anima import characters, scenes
from anima.spec import lint, resolve, terms
from anima.spec.errors import computed, fail, hint, num, show
from anima.spec.values import (
    MAX_LAYERS,
    BatchSize,
    Bool,
    Envs,
    Epochs,
    ForceRange,
    Generation,
    LayerSize,
    LockKind,
    NonNegative,
    Number,
    Objective,
    Positive,
    Priority,
    ScaleRange,
    Seed,
    SimDt,
    StepCount,
    Steps,
    Str,
    SymmetryMode,
    TimeRange,
    UnitOpen,
    Vec3,
    check_keys,
    choice,
    none_is_empty,
    sequence,
)

# Defaults of the auto error term of every real-time item (seed §4.5: RTInfoError).
ERROR_TOL_MIN, ERROR_TOL_MAX, ERROR_PRIORITY = 0.2, 2.0, 0.3
MULTIPLE_RTOL = 1e-9  # relative slack on "ctrl_dt is a whole multiple of sim_dt"

SECTIONS = ("character", "plugins", "scene", "physics", "poses", "initial_pose",
            "realtime_info", "realtime_positions", "rewards", "symmetry", "mirror", "locks",
            "lock_fade", "termination", "perturbations", "training")


class _Model(BaseModel):
    """Frozen, no unknown keys (reported with a did-you-mean before anything else)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    @model_validator(mode="before")
    @classmethod
    def _prepare_input(cls, data: Any, info: ValidationInfo) -> Any:
        if isinstance(data, Mapping):
            return cls._prepare(data, info)
        return data

    @classmethod
    def _prepare(cls, data: Mapping, info: ValidationInfo) -> Any:
        check_keys(data, list(cls.model_fields))
        return data


def _check_tolerances(tol_min: float, tol_max: float) -> None:
    if not tol_min < tol_max:
        raise fail(f"must be greater than tol_min (got {num(tol_max)} <= {num(tol_min)})",
                   "tol_max")


class Scene(_Model):
    """The world: a scene type and its options, every option filled in.

    The YAML form is flat (``{type: stairs, step_height: 0.12}``), and so are
    keyword arguments: ``Scene(type="stairs", steps=5)``.
    """

    type: str = "flat"
    options: dict[str, float | int] = Field(default_factory=dict)

    @classmethod
    def _prepare(cls, data: Mapping, info: ValidationInfo) -> Any:
        return resolve.scene_input(data)

    @property
    def defaults(self) -> dict[str, float | int]:
        """This scene type's option defaults."""
        return dict(scenes.SCENES[self.type])


class Physics(_Model):
    sim_dt: SimDt = 0.005  # s, one physics step
    ctrl_dt: Positive = 0.025  # s, one decision: a whole number of physics steps
    backend: Annotated[Literal["cpu", "mjx"], BeforeValidator(choice("cpu", "mjx"))] = "cpu"
    reset_noise_deg: NonNegative = 2.0  # uniform noise on joint angles at reset

    @model_validator(mode="after")
    def _whole_substeps(self) -> Physics:
        ratio = self.ctrl_dt / self.sim_dt
        if round(ratio) < 1 or abs(ratio - round(ratio)) > MULTIPLE_RTOL * ratio:
            raise fail(f"must be a whole multiple of sim_dt (got {num(self.ctrl_dt)} / "
                       f"{num(self.sim_dt)} = {computed(ratio)})", "ctrl_dt")
        return self

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return round(self.ctrl_dt / self.sim_dt)


class ErrorReward(_Model):
    """Overrides for a real-time item's auto error term (minimize the tracking error)."""

    tol_min: Number = ERROR_TOL_MIN
    tol_max: Number = ERROR_TOL_MAX
    priority: Priority = ERROR_PRIORITY

    @model_validator(mode="after")
    def _tolerances(self) -> ErrorReward:
        _check_tolerances(self.tol_min, self.tol_max)
        return self


class _Realtime(_Model):
    _kind: ClassVar[str] = "scalar"
    _who: ClassVar[str] = "realtime_info needs"

    @field_validator("label", mode="after", check_fields=False)
    @classmethod
    def _label_kind(cls, value: str) -> str:
        return resolve.check_label(value, cls._kind, cls._who)

    @field_validator("error_reward", mode="before", check_fields=False)
    @classmethod
    def _error_reward(cls, value: Any) -> Any:
        return none_is_empty(value)


class RealtimeInfo(_Realtime):
    """A scalar steered at run time (seed: RealTimeInfoList)."""

    label: Str
    min: Number
    max: Number  # for random_during_episode, min and max bound the relative offsets
    generation: Generation = "random_at_episode_start"
    period_s: Positive = 10.0  # sweep: one full period of the triangle wave
    interval_s: Positive = 2.0  # random_during_episode: time between offsets
    error_reward: ErrorReward = Field(default_factory=ErrorReward)

    @model_validator(mode="after")
    def _range(self) -> RealtimeInfo:
        if self.max < self.min:
            raise fail(f"must be >= min (got {num(self.max)} < {num(self.min)})", "max")
        return self


class RealtimePosition(_Realtime):
    """A position steered at run time (seed: RealTimePosInfoList), world frame."""

    _kind: ClassVar[str] = "position"
    _who: ClassVar[str] = "realtime_positions need"

    label: Str
    min: Vec3
    max: Vec3
    generation: Generation = "random_at_episode_start"
    horizontal_only: Bool = False  # only the (x, y) projection counts
    period_s: Positive = 10.0
    interval_s: Positive = 2.0
    error_reward: ErrorReward = Field(default_factory=ErrorReward)

    @model_validator(mode="after")
    def _range(self) -> RealtimePosition:
        for i, (lo, hi) in enumerate(zip(self.min, self.max)):
            if hi < lo:
                raise fail(f"must be >= min[{i}] (got {num(hi)} < {num(lo)})", "max", i)
        return self


class Reward(_Model):
    """One conditional reward term (seed §4.5): priority · r_norm²."""

    label: Str
    objective: Objective
    tol_min: Number
    tol_max: Number
    priority: Priority

    @field_validator("label", mode="after")
    @classmethod
    def _label_kind(cls, value: str) -> str:
        return resolve.check_label(value, "scalar", "rewards need")

    @model_validator(mode="after")
    def _tolerances(self) -> Reward:
        _check_tolerances(self.tol_min, self.tol_max)
        return self


class Mirror(_Model):
    """Mirror symmetry (soft, phase-free; :mod:`anima.mirror`): the policy learns to
    answer the mirror of a state with the mirror of its action, every output free.
    ``mirror: true`` is ``{augment: true}``."""

    augment: Bool = True  # add each minibatch's mirror image to it
    loss: NonNegative = 0.0  # weight of the mirror loss on the policy mean

    @model_validator(mode="after")
    def _does_something(self) -> Mirror:
        if not self.augment and self.loss == 0:
            raise fail("is false and loss is 0, so nothing mirrors: set one, or "
                       "remove the section", "augment")
        return self


class FadeTrigger(_Model):
    """When a performance-driven lock fade begins: at the end of the first training
    iteration in which reward term ``term`` was satisfied (its r_norm at 1) in at least
    ``satisfied`` of the iteration's decisions."""

    term: Str  # a reward term's name (a manual term: its label; an auto term: <Label>Error)
    satisfied: UnitOpen  # fraction of the iteration's decisions, (0, 1]


class LockFade(_Model):
    """Locks that fade out in training (``anima train`` only): the locks' strength goes
    from 1 (a full lock) to 0 (no lock), linearly. By steps: from ``start`` to ``end``
    decisions. With ``when``: over ``over`` decisions from the iteration that meets
    the trigger (not before ``start``), and from ``end - over`` at the latest, so that
    strength is 0 from ``end`` on either way. Eval, play and render of such a run run
    without locks."""

    start: StepCount = 0  # decisions before the fade (or its trigger) may begin
    end: Steps  # decisions from which the strength is 0
    when: FadeTrigger | None = None  # None: the fade runs from start to end
    over: Steps | None = None  # with when: the fade's length in decisions

    @model_validator(mode="after")
    def _schedule(self) -> LockFade:
        if self.end <= self.start:
            raise fail(f"must be greater than start (got {self.end} <= {self.start})", "end")
        if self.when is None and self.over is not None:
            raise fail("is only for a fade with when (a fade by steps lasts from start to end)",
                       "over")
        if self.when is not None and self.over is None:
            raise fail("required with when: the fade's length in decisions", "over")
        if self.over is not None and self.over > self.end - self.start:
            raise fail(f"must be <= end - start ({self.end - self.start}), so that the fade can "
                       f"end by end (got {self.over})", "over")
        return self


class Termination(_Model):
    head_below: Number | None = 0.6  # m above the feet's mean height; None: never
    ground_contact: Bool = True  # end when a body outside allowed_contacts touches ground
    # bodies allowed to touch the ground; None (only outside a Spec): the character's
    # ground_ok. A Spec always holds the resolved tuple.
    allowed_contacts: Annotated[tuple[Str, ...], BeforeValidator(sequence)] | None = None
    max_seconds: Positive = 10.0  # episode length (truncation)


class Push(_Model):
    """Random pushes in training: every ``interval`` seconds (drawn per push) a force of
    ``force`` newtons (drawn), in a random horizontal direction, on one of ``bodies``
    (drawn; its centre of mass), held for ``duration`` seconds (drawn, rounded to whole
    control steps, at least one). A number is a fixed value, ``[min, max]`` a range."""

    # the character's bodies; None (only outside a Spec): the character's root
    bodies: Annotated[tuple[Str, ...], BeforeValidator(sequence)] | None = None
    force: ForceRange  # N
    duration: TimeRange = (0.1, 0.1)  # s
    interval: TimeRange = (2.0, 4.0)  # s between the starts of two pushes

    @field_validator("bodies", mode="after")
    @classmethod
    def _some_bodies(cls, value: tuple[str, ...] | None) -> tuple[str, ...] | None:
        if value is not None and not value:
            raise ValueError("must list at least one body (or leave it out: the root)")
        return value


class Randomize(_Model):
    """Per-episode randomization, each simulation drawing its own at every episode
    start: scales of the model's values, uniform in ``[min, max]`` (a number: fixed)."""

    mass: ScaleRange | None = None  # each body's mass and inertia, one draw per body
    friction: ScaleRange | None = None  # every geom's friction, one draw per simulation
    motor_strength: ScaleRange | None = None  # each joint's torque limit, one draw per joint


class Perturbations(_Model):
    """Training under disturbances (``anima train`` only; eval, play and render run the
    nominal model unless ``anima eval --push`` asks for pushes)."""

    push: Push | None = None
    randomize: Randomize | None = None

    @field_validator("randomize", mode="before")
    @classmethod
    def _randomize_input(cls, value: Any) -> Any:
        return None if isinstance(value, Mapping) and not value else value  # {}: none

    @property
    def active(self) -> bool:
        """Whether anything is perturbed at all."""
        r = self.randomize
        return self.push is not None or (r is not None and any(
            v is not None for v in (r.mass, r.friction, r.motor_strength)))


class Training(_Model):
    """Hyperparameters; the trainer owns their meaning and defaults (None: its default)."""

    preset: Annotated[Literal["fast", "walker"], BeforeValidator(choice("fast", "walker"))] = "fast"
    steps: Steps | None = None
    envs: Envs | None = None
    seed: Seed | None = None
    hidden: Annotated[tuple[LayerSize, ...], BeforeValidator(sequence)] | None = None
    learning_rate: Positive | None = None
    entropy_coef: NonNegative | None = None
    clip_epsilon: Positive | None = None
    gae_lambda: UnitOpen | None = None
    gamma: UnitOpen | None = None
    batch_size: BatchSize | None = None
    buffer_size: BatchSize | None = None
    epochs: Epochs | None = None
    unroll: BatchSize | None = None
    normalize: Bool | None = None
    init_mean: Annotated[Literal["pose", "zero"], BeforeValidator(choice("pose", "zero"))] | None = None
    kl_target: NonNegative | None = None
    init_std: UnitOpen | None = None
    clip_value: Bool | None = None

    @field_validator("hidden", mode="after")
    @classmethod
    def _some_layers(cls, value: tuple[int, ...] | None) -> tuple[int, ...] | None:
        if value is not None and not value:
            raise ValueError("must list at least one layer size")
        if value is not None and len(value) > MAX_LAYERS:
            raise ValueError(f"must list at most {MAX_LAYERS} layers (got {len(value)})")
        return value


class Spec(_Model):
    """A validated spec: what to simulate, what to steer, what to reward.

    Build one with :func:`anima.spec.load`, :func:`~anima.spec.loads` or
    :func:`~anima.spec.from_dict` (which raise :class:`SpecError`). Keyword
    construction takes the YAML form too (``Spec(rewards=[...], base_dir=...)``)
    and raises pydantic's ``ValidationError`` carrying the same rules.
    """

    base_dir: Path = Field(default=Path("."), exclude=True)  # resolves plugins and poses files
    character: str = "walker"
    plugins: Annotated[tuple[Str, ...], BeforeValidator(sequence)] = ()
    scene: Scene = Field(default_factory=Scene)
    physics: Physics = Field(default_factory=Physics)
    poses_file: str | None = None  # where `poses` came from, relative to base_dir
    poses: dict[Str, dict[Str, Number]] = Field(default_factory=dict)  # name -> DoF -> degrees
    initial_pose_name: str | None = "stand"  # None: an inline pose
    initial_pose: dict[Str, Number] = Field(default_factory=dict)  # DoF -> degrees; absent: 0
    realtime_info: Annotated[tuple[RealtimeInfo, ...], BeforeValidator(sequence)] = ()
    realtime_positions: Annotated[tuple[RealtimePosition, ...], BeforeValidator(sequence)] = ()
    rewards: Annotated[tuple[Reward, ...], BeforeValidator(sequence)] = ()
    symmetry: dict[str, SymmetryMode] = Field(default_factory=dict)  # every limb pair
    mirror: Mirror | None = None  # None: off
    locks: dict[str, tuple[LockKind, ...]] = Field(default_factory=dict)  # body -> kinds
    lock_fade: LockFade | None = None  # None: the locks hold for the whole run
    termination: Termination = Field(default_factory=Termination)
    perturbations: Perturbations = Field(default_factory=Perturbations)
    training: Training = Field(default_factory=Training)

    # -- from the YAML form to the stored one ------------------------------

    @classmethod
    def _prepare(cls, data: Mapping, info: ValidationInfo) -> Any:
        check_keys(data, [*SECTIONS, "base_dir"])
        # an empty section (a key with nothing under it) is an absent one
        out = {k: v for k, v in data.items() if not (v is None and k in SECTIONS)}
        if info.context and "base_dir" in info.context:
            out["base_dir"] = info.context["base_dir"]
        if isinstance(out.get("poses"), os.PathLike):
            out["poses"] = os.fspath(out["poses"])
        if isinstance(out.get("poses"), str):
            out["poses_file"] = out["poses"]
        pose = out.get("initial_pose", "stand")
        out["initial_pose_name"] = pose if isinstance(pose, str) else None
        if isinstance(pose, str):
            out["initial_pose"] = None  # resolved against the poses once they validated
        out.setdefault("symmetry", {})  # filled for every limb pair
        out.setdefault("termination", {})  # allowed_contacts filled from the character
        return out

    @field_validator("character", mode="before")
    @classmethod
    def _known_character(cls, value: Any, info: ValidationInfo) -> str:
        if not isinstance(value, str):
            raise ValueError(f"must be a string (got {show(value)})")
        resolve.character(value, info.data.get("base_dir", Path(".")))
        return value

    @field_validator("plugins", mode="before")
    @classmethod
    def _one_plugin(cls, value: Any) -> Any:
        return [value] if isinstance(value, str) else value

    @field_validator("plugins", mode="after")
    @classmethod
    def _load_plugins(cls, value: tuple[str, ...], info: ValidationInfo) -> tuple[str, ...]:
        resolve.load_plugins(value, info.data.get("base_dir", Path(".")))
        return value

    @field_validator("poses", mode="before")
    @classmethod
    def _read_poses(cls, value: Any, info: ValidationInfo) -> Any:
        return resolve.poses_input(value, info.data.get("base_dir", Path(".")))

    @field_validator("poses", mode="after")
    @classmethod
    def _check_poses(cls, value: dict, info: ValidationInfo) -> dict:
        if (char := resolve.character_of(info)) is not None:
            resolve.check_poses(value, char)
        return value

    @field_validator("initial_pose", mode="before")
    @classmethod
    def _resolve_initial_pose(cls, value: Any, info: ValidationInfo) -> Any:
        if value is None:  # named: look the name up
            return resolve.named_pose(info.data.get("initial_pose_name"),
                                      resolve.character_of(info), info.data.get("poses"))
        if not isinstance(value, Mapping):
            raise ValueError("must be a pose name or a mapping of DoF name to degrees "
                             f"(got {show(value)})")
        return value

    @field_validator("initial_pose", mode="after")
    @classmethod
    def _check_initial_pose(cls, value: dict, info: ValidationInfo) -> dict:
        if (char := resolve.character_of(info)) is not None:
            resolve.check_pose(value, char)
        return value

    @field_validator("symmetry", mode="before")
    @classmethod
    def _normalize_symmetry(cls, value: Any, info: ValidationInfo) -> Any:
        return resolve.symmetry(value, resolve.character_of(info))

    @field_validator("mirror", mode="before")
    @classmethod
    def _mirror_input(cls, value: Any) -> Any:
        """``true`` turns it on with its defaults, ``false`` off."""
        if value is True:
            return {}
        return None if value is False else value

    @field_validator("locks", mode="before")
    @classmethod
    def _normalize_locks(cls, value: Any, info: ValidationInfo) -> Any:
        return resolve.locks(value, resolve.character_of(info))

    @field_validator("termination", mode="before")
    @classmethod
    def _termination_input(cls, value: Any) -> Any:
        return none_is_empty(value)

    @field_validator("termination", mode="after")
    @classmethod
    def _resolve_contacts(cls, value: Termination, info: ValidationInfo) -> Termination:
        char = resolve.character_of(info)
        if char is None:
            return value
        value = resolve.head_rule(value, char)
        if value.allowed_contacts is None:
            return value.model_copy(update={"allowed_contacts": tuple(sorted(char.ground_ok))})
        resolve.check_contacts(value.allowed_contacts, char)
        return value

    @field_validator("perturbations", mode="after")
    @classmethod
    def _resolve_push_bodies(cls, value: Perturbations, info: ValidationInfo) -> Perturbations:
        char = resolve.character_of(info)
        if char is None or value.push is None:
            return value
        return value.model_copy(update={"push": resolve.push_bodies(value.push, char)})

    @field_validator("scene", mode="before")
    @classmethod
    def _scene_input(cls, value: Any) -> Any:
        return {"type": value} if isinstance(value, str) else value  # `scene: stairs`

    @model_validator(mode="after")
    def _across_sections(self) -> Spec:
        terms.check_priorities(self.reward_terms())
        resolve.check_roles(self)
        resolve.check_mirror(self)
        resolve.check_lock_fade(self)
        return self

    # -- derived -------------------------------------------------------------

    def __eq__(self, other: object) -> bool:
        """Equal content; where the spec was loaded from (base_dir) does not count."""
        if not isinstance(other, Spec):
            return NotImplemented
        return all(getattr(self, f) == getattr(other, f) for f in type(self).model_fields
                   if f != "base_dir")

    __hash__ = None  # type: ignore[assignment]  # dict fields: not hashable

    @property
    def character_desc(self) -> characters.Character:
        return characters.resolve(self.character, self.base_dir)

    @property
    def all_poses(self) -> dict[str, dict[str, float]]:
        """The character's built-in poses, then the spec's (which win on a shared name)."""
        return {**self.character_desc.poses, **self.poses}

    def realtime_items(self) -> tuple[tuple[str, int, RealtimeInfo | RealtimePosition], ...]:
        """(section, index, item) for every real-time item: realtime_info, then positions."""
        return (tuple(("realtime_info", i, it) for i, it in enumerate(self.realtime_info))
                + tuple(("realtime_positions", i, it) for i, it in enumerate(self.realtime_positions)))

    def reward_terms(self) -> tuple[terms.RewardTerm, ...]:
        """Every term of the step reward (see :func:`anima.spec.terms.reward_terms`)."""
        return terms.reward_terms(self)

    @property
    def warnings(self) -> tuple[str, ...]:
        """Things that load but probably do not do what the user wants (one line each)."""
        return lint.warnings(self)
