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
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import numbers
import os
import re
from pathlib import Path
from typing import Annotated, Any, ClassVar, Iterable, Literal, Mapping, Sequence

import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from anima import characters

__all__ = [
    "ErrorReward", "Physics", "RealtimeInfo", "RealtimePosition", "Reward", "RewardTerm",
    "Scene", "Spec", "SpecError", "Termination", "Training",
    "dump", "from_dict", "load", "loads", "to_dict",
]

# Defaults of the auto error term of every real-time item (seed §4.5: RTInfoError).
ERROR_TOL_MIN, ERROR_TOL_MAX, ERROR_PRIORITY = 0.2, 2.0, 0.3
PRIORITY_SUM_TOL = 1e-9  # slack on "priorities sum to at most 1"
MULTIPLE_RTOL = 1e-9  # relative slack on "ctrl_dt is a whole multiple of sim_dt"

# The scene types and their option defaults (an int default: an integer option).
# anima.scenes owns this table (SCENES) and checks the values (resolve_options);
# this copy is used only when that module cannot be imported.
_FALLBACK_SCENES: dict[str, dict[str, float | int]] = {
    "flat": {},
    "stairs": {"step_height": 0.1, "step_depth": 0.4, "steps": 10, "start": 2.0},
    "doors": {"walls": 3, "spacing": 4.0, "start": 3.0, "door_width": 1.0,
              "wall_height": 2.5, "wall_width": 6.0},
}


# --------------------------------------------------------------------------
# Errors


class SpecError(ValueError):
    """A spec that breaks a rule: ``path`` names the field ("rewards[1].tol_max",
    "" for the file as a whole), ``rule`` says what is wrong, in one line."""

    def __init__(self, path: str | tuple, rule: str):
        self.loc: tuple = path if isinstance(path, tuple) else ()
        self.path: str = _path(path) if isinstance(path, tuple) else path
        self.rule: str = rule
        super().__init__(f"{self.path}: {rule}" if self.path else rule)


def _path(loc: Iterable) -> str:
    """("rewards", 1, "tol_max") -> "rewards[1].tol_max"."""
    out = ""
    for part in loc:
        if isinstance(part, int) and not isinstance(part, bool):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def _fail(rule: str, *loc) -> SpecError:
    """An error at ``loc``, relative to the model (or field) being validated."""
    return SpecError(tuple(loc), rule)


def _show(value: Any) -> str:
    """A value as a message quotes it: YAML spellings for null and booleans."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return _num(value)
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return "a list"
    return type(value).__name__


def _num(value: float) -> str:
    """A number the user wrote, exactly (2.0, 0.005, nan, inf)."""
    if isinstance(value, numbers.Integral):
        return str(int(value))
    return repr(float(value))


def _computed(value: float) -> str:
    """A number we computed (a sum, a ratio), without float noise."""
    return f"{value:.10g}"


def _suggest(word: Any, options: Iterable[str]) -> str | None:
    """The option the user most likely meant, or None."""
    if not isinstance(word, str) or not word:
        return None
    options = list(options)
    lower = {o.lower(): o for o in options}
    if word.lower() in lower:
        return lower[word.lower()]
    prefixed = [o for o in options if o.lower().startswith(word.lower())]
    if len(prefixed) == 1 and len(word) >= 2:
        return prefixed[0]
    cutoff = 0.6 if len(word) > 3 else 0.75  # 'gpu' is not a typo of 'cpu'
    close = difflib.get_close_matches(word.lower(), list(lower), n=1, cutoff=cutoff)
    return lower[close[0]] if close else None


def _hint(word: Any, options: Sequence[str], known: str = "known") -> str:
    """' (did you mean 'x'?)' or ' (known: a, b, c)'; '' when there is nothing to list."""
    guess = _suggest(word, options)
    if guess is not None:
        return f" (did you mean {guess!r}?)"
    return f" ({known}: {', '.join(options)})" if options else ""


def _check_keys(data: Mapping, known: Sequence[str]) -> None:
    for key in data:
        if key not in known:
            name = key if isinstance(key, str) else _show(key)
            raise _fail("unknown key" + _hint(key, known, "known keys"), name)


# --------------------------------------------------------------------------
# Value types: each rejects what a YAML typo produces (strings, booleans,
# nan, inf) with its own one-line rule.


def _number(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"must be a number (got {_show(value)})")
    try:
        out = float(value)
    except OverflowError:
        raise ValueError(f"must be a finite number (got {_show(value)})") from None
    if not math.isfinite(out):
        raise ValueError(f"must be a finite number (got {_show(value)})")
    return out


def _bounded(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False):
    def check(value: Any) -> float:
        out = _number(value)
        if hi is not None:  # an interval
            left, right = ("(" if lo_open else "["), "]"
            if out > hi or out < lo or (lo_open and out == lo):
                raise ValueError(f"must be in {left}{lo:g}, {hi:g}{right} (got {_num(out)})")
        elif lo is not None and (out < lo or (lo_open and out == lo)):
            raise ValueError(f"must be {'>' if lo_open else '>='} {lo:g} (got {_num(out)})")
        return out
    return check


def _integer(value: Any, *, positive: bool = False) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"must be an integer (got {_show(value)})")
    if not isinstance(value, numbers.Integral):
        if not math.isfinite(value) or value != int(value):
            raise ValueError(f"must be an integer (got {_show(value)})")
    out = int(value)  # 2e6 and 2.0 are integers too
    if positive and out <= 0:
        raise ValueError(f"must be > 0 (got {out})")
    return out


def _boolean(value: Any) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"must be true or false (got {_show(value)})")
    return value


def _string(value: Any) -> str:
    if not isinstance(value, str):
        raise ValueError(f"must be a string (got {_show(value)})")
    return value


def _choice(*options: str):
    def check(value: Any) -> str:
        if isinstance(value, str) and value in options:
            return value
        allowed = ", ".join(repr(o) for o in options)
        guess = _suggest(value, options)
        extra = f"; did you mean {guess!r}?" if guess is not None else ""
        raise ValueError(f"must be one of {allowed} (got {_show(value)}{extra})")
    return check


def _vec3(value: Any) -> Any:
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"must be a list of 3 numbers (got {_show(value)})")
    if len(value) != 3:
        raise ValueError(f"must be a list of 3 numbers (got {len(value)})")
    return value


def _list(value: Any) -> Any:
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"must be a list (got {_show(value)})")
    return value


def _mapping(value: Any) -> Any:
    if not isinstance(value, Mapping):
        raise ValueError(f"must be a mapping (got {_show(value)})")
    return value


Number = Annotated[float, BeforeValidator(_number)]
Positive = Annotated[float, BeforeValidator(_bounded(0.0, lo_open=True))]
NonNegative = Annotated[float, BeforeValidator(_bounded(0.0))]
Priority = Annotated[float, BeforeValidator(_bounded(0.0, 1.0))]
UnitOpen = Annotated[float, BeforeValidator(_bounded(0.0, 1.0, lo_open=True))]  # (0, 1]
Integer = Annotated[int, BeforeValidator(_integer)]
PositiveInt = Annotated[int, BeforeValidator(lambda v: _integer(v, positive=True))]
Bool = Annotated[bool, BeforeValidator(_boolean)]
Str = Annotated[str, BeforeValidator(_string)]
Vec3 = Annotated[tuple[Number, Number, Number], BeforeValidator(_vec3)]

GENERATIONS = ("random_at_episode_start", "sweep", "random_during_episode")
Generation = Annotated[
    Literal["random_at_episode_start", "sweep", "random_during_episode"],
    BeforeValidator(_choice(*GENERATIONS)),
]
Objective = Annotated[Literal["maximize", "minimize"], BeforeValidator(_choice("maximize", "minimize"))]
SymmetryMode = Literal["S", "A", "none"]
LockKind = Literal["rotation", "translation"]
LOCK_KINDS: tuple[LockKind, ...] = ("rotation", "translation")


def _scene_table() -> tuple[dict[str, dict[str, float | int]], Any]:
    """(scene name -> option defaults, the function that checks options or None)."""
    try:
        import anima.scenes as scenes

        return dict(scenes.SCENES), getattr(scenes, "resolve_options", None)
    except Exception:  # not written yet, or broken: the spec still loads
        return _FALLBACK_SCENES, None


def _registry() -> dict:
    from anima import labels

    return labels.REGISTRY


# --------------------------------------------------------------------------
# Models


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
        _check_keys(data, list(cls.model_fields))
        return data


def _check_tolerances(tol_min: float, tol_max: float) -> None:
    if not tol_min < tol_max:
        raise _fail(f"must be greater than tol_min (got {_num(tol_max)} <= {_num(tol_min)})",
                    "tol_max")


def _check_label(name: str, kind: str, who: str) -> str:
    registry = _registry()
    if name not in registry:
        same_kind = [n for n, lab in registry.items() if lab.kind == kind]
        guess = _suggest(name, same_kind) or _suggest(name, list(registry))
        hint = f" (did you mean {guess!r}?)" if guess else " (see `anima labels`)"
        raise ValueError(f"unknown label {name!r}{hint}")
    if registry[name].kind != kind:
        raise ValueError(f"{name!r} is a {registry[name].kind} label; {who} a {kind} label")
    return name


class Scene(_Model):
    """The world: a scene type and its options, every option filled in.

    The YAML form is flat (``{type: stairs, step_height: 0.12}``), and so are
    keyword arguments: ``Scene(type="stairs", steps=5)``.
    """

    type: str = "flat"
    options: dict[str, float | int] = Field(default_factory=dict)

    @classmethod
    def _prepare(cls, data: Mapping, info: ValidationInfo) -> Any:
        table, resolve = _scene_table()
        kind = data.get("type", "flat")
        if not isinstance(kind, str):
            raise _fail(f"must be a string (got {_show(kind)})", "type")
        if kind not in table:
            raise _fail(f"unknown scene type {kind!r}" + _hint(kind, list(table)), "type")
        given: dict[str, float | int] = {}
        for key, value in data.items():
            if key == "type":
                continue
            if key not in table[kind]:
                other = [name for name, opts in table.items() if key in opts]
                if other:
                    hint = f" (an option of scene {other[0]!r}, not {kind!r})"
                elif not table[kind]:
                    hint = f" (scene {kind!r} has no options)"
                else:
                    hint = _hint(key, ["type", *table[kind]], "known keys")
                raise _fail("unknown key" + hint, key if isinstance(key, str) else _show(key))
            try:
                given[key] = (_integer(value) if isinstance(table[kind][key], int)
                              else _number(value))
            except ValueError as exc:
                raise _fail(str(exc), key) from None
        options = {**table[kind], **given}
        if resolve is not None:
            try:
                options = dict(resolve(kind, given))
            except ValueError as exc:
                match = re.match(r"scene option \w+\.(\w+) (.*)$", str(exc))
                if match:
                    raise _fail(match.group(2), match.group(1)) from None
                raise _fail(str(exc)) from None
        return {"type": kind, "options": options}

    @property
    def defaults(self) -> dict[str, float | int]:
        """This scene type's option defaults."""
        return dict(_scene_table()[0].get(self.type, {}))


class Physics(_Model):
    sim_dt: Positive = 0.005  # s, one physics step
    ctrl_dt: Positive = 0.025  # s, one decision: a whole number of physics steps
    backend: Annotated[Literal["cpu", "mjx"], BeforeValidator(_choice("cpu", "mjx"))] = "cpu"
    reset_noise_deg: NonNegative = 2.0  # uniform noise on joint angles at reset

    @model_validator(mode="after")
    def _whole_substeps(self) -> Physics:
        ratio = self.ctrl_dt / self.sim_dt
        if round(ratio) < 1 or abs(ratio - round(ratio)) > MULTIPLE_RTOL * ratio:
            raise _fail(f"must be a whole multiple of sim_dt (got {_num(self.ctrl_dt)} / "
                        f"{_num(self.sim_dt)} = {_computed(ratio)})", "ctrl_dt")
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


def _none_is_default(value: Any) -> Any:
    return {} if value is None else value


class _Realtime(_Model):
    _kind: ClassVar[str] = "scalar"
    _who: ClassVar[str] = "realtime_info needs"

    @field_validator("label", mode="after", check_fields=False)
    @classmethod
    def _label_kind(cls, value: str) -> str:
        return _check_label(value, cls._kind, cls._who)

    @field_validator("error_reward", mode="before", check_fields=False)
    @classmethod
    def _error_reward(cls, value: Any) -> Any:
        return _none_is_default(value)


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
            raise _fail(f"must be >= min (got {_num(self.max)} < {_num(self.min)})", "max")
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
                raise _fail(f"must be >= min[{i}] (got {_num(hi)} < {_num(lo)})", "max", i)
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
        return _check_label(value, "scalar", "rewards need")

    @model_validator(mode="after")
    def _tolerances(self) -> Reward:
        _check_tolerances(self.tol_min, self.tol_max)
        return self


class Termination(_Model):
    head_below: Number | None = 0.6  # m above the feet's mean height; None: never
    ground_contact: Bool = True  # end when a body outside allowed_contacts touches ground
    # bodies allowed to touch the ground; None (only outside a Spec): the character's
    # ground_ok. A Spec always holds the resolved tuple.
    allowed_contacts: Annotated[tuple[Str, ...], BeforeValidator(_list)] | None = None
    max_seconds: Positive = 10.0  # episode length (truncation)


class Training(_Model):
    """Hyperparameters; the trainer owns their meaning and defaults (None: its default)."""

    preset: Annotated[Literal["fast", "walker"], BeforeValidator(_choice("fast", "walker"))] = "fast"
    steps: PositiveInt | None = None
    envs: PositiveInt | None = None
    seed: Integer | None = None
    hidden: Annotated[tuple[PositiveInt, ...], BeforeValidator(_list)] | None = None
    learning_rate: Positive | None = None
    entropy_coef: NonNegative | None = None
    clip_epsilon: Positive | None = None
    gae_lambda: UnitOpen | None = None
    gamma: UnitOpen | None = None
    batch_size: PositiveInt | None = None
    buffer_size: PositiveInt | None = None
    epochs: PositiveInt | None = None
    unroll: PositiveInt | None = None
    normalize: Bool | None = None
    init_mean: Annotated[Literal["pose", "zero"], BeforeValidator(_choice("pose", "zero"))] | None = None
    kl_target: NonNegative | None = None

    @field_validator("hidden", mode="after")
    @classmethod
    def _some_layers(cls, value: tuple[int, ...] | None) -> tuple[int, ...] | None:
        if value is not None and not value:
            raise ValueError("must list at least one layer size")
        return value


@dataclasses.dataclass(frozen=True)
class RewardTerm:
    """One term of the step reward, manual or the auto error term of a real-time item."""

    name: str  # unique: the label (manual; "#2", "#3" on repeats) or f"{label}Error" (auto)
    label: str
    objective: Literal["maximize", "minimize"]
    tol_min: float
    tol_max: float
    priority: float
    auto: bool
    source: tuple[Literal["realtime_info", "realtime_positions"], int] | None = None


SECTIONS = ("character", "plugins", "scene", "physics", "poses", "initial_pose",
            "realtime_info", "realtime_positions", "rewards", "symmetry", "locks",
            "termination", "training")


def _character_of(info: ValidationInfo) -> characters.Character | None:
    """The spec's character, when it validated (else its error comes first)."""
    name = info.data.get("character")
    return characters.CHARACTERS.get(name) if name is not None else None


def _check_pose(pose: Mapping[str, float], char: characters.Character) -> None:
    dofs = {d.name: d for d in char.dofs}
    for name, degrees in pose.items():
        if name not in dofs:
            raise _fail("unknown DoF" + _hint(name, list(dofs), f"the {char.name}'s DoFs"), name)
        lo, hi = dofs[name].range_deg
        if not lo - 1e-9 <= degrees <= hi + 1e-9:
            raise _fail(f"must be within the DoF's range [{lo:g}, {hi:g}] degrees "
                        f"(got {_num(degrees)})", name)


def _read_yaml(text: str) -> Any:
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = exc.problem or exc.context or "invalid YAML"
        raise SpecError("", f"invalid YAML{where}: {problem}") from None
    except yaml.YAMLError as exc:
        raise SpecError("", f"invalid YAML: {str(exc).splitlines()[0]}") from None


class Spec(_Model):
    """A validated spec: what to simulate, what to steer, what to reward.

    Build one with :func:`load`, :func:`loads` or :func:`from_dict` (which
    raise :class:`SpecError`). Keyword construction takes the YAML form too
    (``Spec(rewards=[...], base_dir=...)``) and raises pydantic's
    ``ValidationError`` carrying the same rules.
    """

    base_dir: Path = Field(default=Path("."), exclude=True)  # resolves plugins and poses files
    character: str = "walker"
    plugins: Annotated[tuple[Str, ...], BeforeValidator(_list)] = ()
    scene: Scene = Field(default_factory=Scene)
    physics: Physics = Field(default_factory=Physics)
    poses_file: str | None = None  # where `poses` came from, relative to base_dir
    poses: dict[Str, dict[Str, Number]] = Field(default_factory=dict)  # name -> DoF -> degrees
    initial_pose_name: str | None = "stand"  # None: an inline pose
    initial_pose: dict[Str, Number] = Field(default_factory=dict)  # DoF -> degrees; absent: 0
    realtime_info: Annotated[tuple[RealtimeInfo, ...], BeforeValidator(_list)] = ()
    realtime_positions: Annotated[tuple[RealtimePosition, ...], BeforeValidator(_list)] = ()
    rewards: Annotated[tuple[Reward, ...], BeforeValidator(_list)] = ()
    symmetry: dict[str, SymmetryMode] = Field(default_factory=dict)  # every limb pair
    locks: dict[str, tuple[LockKind, ...]] = Field(default_factory=dict)  # body -> kinds
    termination: Termination = Field(default_factory=Termination)
    training: Training = Field(default_factory=Training)

    # -- from the YAML form to the stored one ------------------------------

    @classmethod
    def _prepare(cls, data: Mapping, info: ValidationInfo) -> Any:
        known = [*SECTIONS, "base_dir"]
        _check_keys(data, known)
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
    def _known_character(cls, value: Any) -> str:
        if not isinstance(value, str):
            raise ValueError(f"must be a string (got {_show(value)})")
        if value not in characters.CHARACTERS:
            raise ValueError(f"unknown character {value!r}" + _hint(value, list(characters.CHARACTERS)))
        return value

    @field_validator("plugins", mode="before")
    @classmethod
    def _one_plugin(cls, value: Any) -> Any:
        return [value] if isinstance(value, str) else value

    @field_validator("plugins", mode="after")
    @classmethod
    def _load_plugins(cls, value: tuple[str, ...], info: ValidationInfo) -> tuple[str, ...]:
        from anima import labels as registry

        base_dir = info.data.get("base_dir", Path("."))
        for i, ref in enumerate(value):
            try:
                registry.load_plugins([ref], base_dir)
            except registry.PluginError as exc:
                rule = str(exc) if str(exc).startswith("could not load") else \
                    f"could not load {ref!r}: {exc}"
                raise _fail(rule.splitlines()[0] if rule else rule, i) from None
        return value

    @field_validator("poses", mode="before")
    @classmethod
    def _read_poses(cls, value: Any, info: ValidationInfo) -> Any:
        if isinstance(value, str):
            path = Path(value)
            if not path.is_absolute():
                path = info.data.get("base_dir", Path(".")) / path
            if not path.is_file():
                raise ValueError(f"no such file {str(path)!r}")
            try:
                loaded = _read_yaml(path.read_text(encoding="utf-8"))
            except SpecError as exc:
                raise ValueError(f"{value!r}: {exc.rule}") from None
            except (OSError, UnicodeDecodeError) as exc:
                raise ValueError(f"could not read {str(path)!r}: {exc}") from None
            if loaded is None:
                return {}
            if not isinstance(loaded, Mapping):
                raise ValueError(f"{value!r} must hold a mapping of pose names (got {_show(loaded)})")
            return loaded
        if not isinstance(value, Mapping):
            raise ValueError(f"must be a path to a poses file or a mapping of poses (got {_show(value)})")
        return value

    @field_validator("poses", mode="after")
    @classmethod
    def _check_poses(cls, value: dict, info: ValidationInfo) -> dict:
        char = _character_of(info)
        if char is not None:
            for name, pose in value.items():
                try:
                    _check_pose(pose, char)
                except SpecError as exc:
                    raise SpecError((name, *exc.loc), exc.rule) from None
        return value

    @field_validator("initial_pose", mode="before")
    @classmethod
    def _resolve_initial_pose(cls, value: Any, info: ValidationInfo) -> Any:
        if value is not None:
            if not isinstance(value, Mapping):
                raise ValueError("must be a pose name or a mapping of DoF name to degrees "
                                 f"(got {_show(value)})")
            return value
        name, char = info.data.get("initial_pose_name"), _character_of(info)
        if char is None or "poses" not in info.data:
            return {}  # the character's or the poses' error comes first
        known = {**char.poses, **info.data["poses"]}
        if name not in known:
            raise ValueError(f"unknown pose {name!r}" + _hint(name, list(known)))
        return dict(known[name])

    @field_validator("initial_pose", mode="after")
    @classmethod
    def _check_initial_pose(cls, value: dict, info: ValidationInfo) -> dict:
        char = _character_of(info)
        if char is not None:
            _check_pose(value, char)
        return value

    @field_validator("symmetry", mode="before")
    @classmethod
    def _normalize_symmetry(cls, value: Any, info: ValidationInfo) -> Any:
        value = _mapping(value)
        char = _character_of(info)
        pairs = list(char.limb_pairs) if char is not None else None
        out: dict[str, str] = {}
        for pair, mode in value.items():
            if pairs is not None and pair not in pairs:
                raise _fail("unknown limb pair" + _hint(pair, pairs, f"the {char.name}'s pairs"),
                            pair if isinstance(pair, str) else _show(pair))
            if mode is None or mode is False or (isinstance(mode, str) and mode.lower() == "none"):
                out[pair] = "none"
            elif isinstance(mode, str) and mode.upper() in ("S", "A"):
                out[pair] = mode.upper()
            else:
                raise _fail(f"must be S, A or none (got {_show(mode)})", pair)
        if pairs is None:
            return out
        return {pair: out.get(pair, "none") for pair in pairs}

    @field_validator("locks", mode="before")
    @classmethod
    def _normalize_locks(cls, value: Any, info: ValidationInfo) -> Any:
        value = _mapping(value)
        char = _character_of(info)
        if char is None:
            return {}
        out: dict[str, tuple[str, ...]] = {}
        for body, kinds in value.items():
            if body not in char.bodies:
                raise _fail("unknown body" + _hint(body, list(char.bodies), f"the {char.name}'s bodies"),
                            body if isinstance(body, str) else _show(body))
            kinds = [kinds] if isinstance(kinds, str) else kinds
            if not isinstance(kinds, (list, tuple)):
                raise _fail(f"must be a list of rotation / translation (got {_show(kinds)})", body)
            chosen = set()
            for i, kind in enumerate(kinds):
                word = {"r": "rotation", "t": "translation"}.get(kind.lower(), kind.lower()) \
                    if isinstance(kind, str) else kind
                if word not in LOCK_KINDS:
                    guess = _suggest(kind, LOCK_KINDS)
                    hint = f"did you mean {guess!r}?" if guess else "use rotation or translation, or R / T"
                    raise _fail(f"unknown lock kind {_show(kind)} ({hint})", body, i)
                chosen.add(word)
            if chosen:  # an empty list locks nothing
                out[body] = tuple(k for k in LOCK_KINDS if k in chosen)
        return {body: out[body] for body in char.bodies if body in out}

    @field_validator("termination", mode="before")
    @classmethod
    def _termination_input(cls, value: Any) -> Any:
        return _none_is_default(value)

    @field_validator("termination", mode="after")
    @classmethod
    def _resolve_contacts(cls, value: Termination, info: ValidationInfo) -> Termination:
        char = _character_of(info)
        if char is None:
            return value
        if value.allowed_contacts is None:
            return value.model_copy(update={"allowed_contacts": tuple(sorted(char.ground_ok))})
        for i, body in enumerate(value.allowed_contacts):
            if body not in char.bodies:
                raise _fail(f"unknown body {body!r}" + _hint(body, list(char.bodies),
                                                              f"the {char.name}'s bodies"),
                            "allowed_contacts", i)
        return value

    @field_validator("scene", mode="before")
    @classmethod
    def _scene_input(cls, value: Any) -> Any:
        return {"type": value} if isinstance(value, str) else value  # `scene: stairs`

    # -- across sections ---------------------------------------------------

    @model_validator(mode="after")
    def _across_sections(self) -> Spec:
        terms = self.reward_terms()
        if not terms:
            raise _fail("nothing to learn: add a reward or a real-time item", "rewards")
        total = math.fsum(t.priority for t in terms)
        if total > 1.0 + PRIORITY_SUM_TOL:
            raise _fail(f"priorities sum to {_computed(total)} (> 1), auto error terms included",
                        "rewards")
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
        return characters.get(self.character)

    @property
    def all_poses(self) -> dict[str, dict[str, float]]:
        """The character's built-in poses, then the spec's (which win on a shared name)."""
        return {**self.character_desc.poses, **self.poses}

    def realtime_items(self) -> tuple[tuple[str, int, RealtimeInfo | RealtimePosition], ...]:
        """(section, index, item) for every real-time item: realtime_info, then positions."""
        return (tuple(("realtime_info", i, it) for i, it in enumerate(self.realtime_info))
                + tuple(("realtime_positions", i, it) for i, it in enumerate(self.realtime_positions)))

    def reward_terms(self) -> tuple[RewardTerm, ...]:
        """Every term of the step reward: the manual rewards in order, named by their
        label, then one auto error term per real-time item, f"{label}Error"."""
        terms = [(r.label, r.label, r.objective, r.tol_min, r.tol_max, r.priority, False, None)
                 for r in self.rewards]
        for section, i, item in self.realtime_items():
            e = item.error_reward
            terms.append((f"{item.label}Error", item.label, "minimize", e.tol_min, e.tol_max,
                          e.priority, True, (section, i)))
        seen: dict[str, int] = {}
        out = []
        for name, *rest in terms:
            seen[name] = seen.get(name, 0) + 1
            out.append(RewardTerm(name if seen[name] == 1 else f"{name}#{seen[name]}", *rest))
        return tuple(out)

    @property
    def warnings(self) -> tuple[str, ...]:
        """Things that load but probably do not do what the user wants (one line each)."""
        out: list[str] = []
        items = self.realtime_items()
        for i, reward in enumerate(self.rewards):
            for section, j, item in items:
                if item.label == reward.label:
                    out.append(
                        f"rewards[{i}] ({reward.label}) acts on the label of {section}[{j}]: "
                        f"the reward drives {reward.label} toward its tolerance while the "
                        "real-time target steers it (the seed's §5.2.2 conflict)")
        for n, (section, i, item) in enumerate(items):
            where = f"{section}[{i}] ({item.label})"
            for other_section, j, other in items[:n]:
                if other.label == item.label:
                    out.append(f"{where} repeats the label of {other_section}[{j}]: "
                               "two targets steer the same quantity")
                    break
            if "period_s" in item.model_fields_set and item.generation != "sweep":
                out.append(f"{where}: period_s is ignored unless generation is sweep")
            if "interval_s" in item.model_fields_set and item.generation != "random_during_episode":
                out.append(f"{where}: interval_s is ignored unless generation is random_during_episode")
            if item.generation == "random_during_episode":
                lo, hi = item.min, item.max
                if isinstance(item, RealtimePosition):
                    axes = range(2 if item.horizontal_only else 3)
                    one_sided = [a for a in axes if lo[a] > 0 or hi[a] < 0]
                    if one_sided:
                        a = one_sided[0]
                        out.append(f"{where}: random_during_episode offsets in [{_num(lo[a])}, "
                                   f"{_num(hi[a])}] along {'xyz'[a]} never change sign, so the "
                                   "target drifts without bound")
                elif lo > 0 or hi < 0:
                    out.append(f"{where}: random_during_episode offsets in [{_num(lo)}, {_num(hi)}] "
                               "never change sign, so the target drifts without bound")
                if item.interval_s >= self.termination.max_seconds:
                    out.append(f"{where}: interval_s {_num(item.interval_s)} >= "
                               f"termination.max_seconds {_num(self.termination.max_seconds)}, "
                               "so the target never changes during an episode")
        for name in self.poses:
            if name in self.character_desc.poses:
                out.append(f"poses.{name} replaces the {self.character}'s built-in pose {name!r}")
        terms = self.reward_terms()
        if terms and all(t.priority == 0 for t in terms):
            out.append("rewards: every priority is 0, so the step reward is always 0")
        return tuple(out)


# --------------------------------------------------------------------------
# YAML in and out


class _Loader(yaml.SafeLoader):
    """SafeLoader that reports duplicate keys and reads 1e-3 as a number (YAML 1.2)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=deep)
                try:
                    duplicate = key in seen
                    seen.add(key)
                except TypeError:  # an unhashable key: SafeLoader reports it
                    continue
                if duplicate:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {key!r}", key_node.start_mark)
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _translate(exc: ValidationError) -> SpecError:
    """pydantic's first error -> one line: the field's path and the rule."""
    err = exc.errors(include_url=False)[0]
    loc = tuple(err["loc"])
    cause = (err.get("ctx") or {}).get("error")
    if isinstance(cause, SpecError):
        return SpecError(loc + cause.loc, cause.rule)
    if "[key]" in loc:  # a mapping key of the wrong type
        at = loc.index("[key]")
        return SpecError(loc[:at - 1], f"keys must be strings (got {_show(loc[at - 1])})")
    kind, value = err["type"], err.get("input")
    if isinstance(cause, ValueError):
        rule = str(cause)
    elif kind == "missing":
        rule = "required key missing"
    elif kind in ("model_type", "model_attributes_type", "dict_type", "mapping_type"):
        rule = f"must be a mapping (got {_show(value)})"
    elif kind in ("list_type", "tuple_type"):
        rule = f"must be a list (got {_show(value)})"
    elif kind == "string_type":
        rule = f"must be a string (got {_show(value)})"
    else:
        rule = f"{err['msg']} (got {_show(value)})"
    return SpecError(loc, rule)


def from_dict(data: Any, base_dir: Path | str = Path(".")) -> Spec:
    """Validate a parsed spec (the YAML form); ``base_dir`` resolves relative files."""
    if data is None:
        raise SpecError("", "the spec is empty: expected a mapping of sections "
                            "(at least a reward or a real-time item)")
    if not isinstance(data, Mapping):
        raise SpecError("", f"the top level must be a mapping of sections (got {_show(data)})")
    try:
        _check_keys(data, SECTIONS)
        return Spec.model_validate(data, context={"base_dir": Path(base_dir)})
    except ValidationError as exc:
        raise _translate(exc) from None


def loads(text: str, base_dir: Path | str = Path(".")) -> Spec:
    """Validate a spec given as YAML text."""
    return from_dict(_read_yaml(text), base_dir)


def load(path: Path | str) -> Spec:
    """Validate the spec file at ``path``; its folder resolves plugins and poses files."""
    path = Path(path)
    if not path.is_file():
        raise SpecError("", f"no such file {str(path)!r}")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError("", f"could not read {str(path)!r}: {exc}") from None
    return loads(text, path.resolve().parent)


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _item(model: BaseModel) -> dict:
    out = _plain(model.model_dump(exclude_unset=True))
    if not out.get("error_reward", True):
        del out["error_reward"]
    return out


def to_dict(spec: Spec) -> dict:
    """The spec in its YAML form: the user's structure, defaults mostly left out.
    ``from_dict(to_dict(s), s.base_dir) == s``."""
    out: dict[str, Any] = {"character": spec.character}
    if spec.plugins:
        out["plugins"] = list(spec.plugins)
    defaults = spec.scene.defaults
    changed = {k: v for k, v in spec.scene.options.items() if defaults.get(k) != v}
    if spec.scene.type != "flat" or changed:
        out["scene"] = {"type": spec.scene.type, **changed}
    if physics := _plain(spec.physics.model_dump(exclude_unset=True)):
        out["physics"] = physics
    if spec.poses_file is not None:
        out["poses"] = spec.poses_file
    elif spec.poses:
        out["poses"] = _plain(spec.poses)
    if spec.initial_pose_name is None:
        out["initial_pose"] = dict(spec.initial_pose)
    elif spec.initial_pose_name != "stand":
        out["initial_pose"] = spec.initial_pose_name
    for section in ("realtime_info", "realtime_positions", "rewards"):
        if items := getattr(spec, section):
            out[section] = [_item(it) for it in items]
    if symmetry := {k: v for k, v in spec.symmetry.items() if v != "none"}:
        out["symmetry"] = symmetry
    if spec.locks:
        out["locks"] = _plain(spec.locks)
    termination = _plain(spec.termination.model_dump(exclude_unset=True))
    ground_ok = sorted(spec.character_desc.ground_ok)
    if termination.get("allowed_contacts", ground_ok) == ground_ok:
        termination.pop("allowed_contacts", None)
    if termination:
        out["termination"] = termination
    if training := _plain(spec.training.model_dump(exclude_unset=True)):
        out["training"] = training
    return out


class _Dumper(yaml.SafeDumper):
    """Block style, except short lists and mappings of scalars on one line, as the
    presets are written (``min: [0.5, 0.6, 1.5]``, ``- {label: CoMVelX, ...}``)."""


_FLOW_WIDTH = 100  # characters of a one-line collection, about


def _scalar(value: Any) -> bool:
    return value is None or isinstance(value, (str, int, float, bool))


def _short(items: Iterable[str]) -> bool:
    return sum(len(s) + 2 for s in items) <= _FLOW_WIDTH


def _represent_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flow = all(_scalar(v) for v in data) and _short(str(v) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


def _represent_dict(dumper: yaml.SafeDumper, data: dict) -> yaml.Node:
    flow = all(_scalar(v) for v in data.values()) and _short(f"{k}: {v}" for k, v in data.items())
    return dumper.represent_mapping("tag:yaml.org,2002:map", data.items(), flow_style=flow)


_Dumper.add_representer(list, _represent_list)
_Dumper.add_representer(dict, _represent_dict)


def dump(spec: Spec) -> str:
    """YAML text that :func:`loads` back (with ``spec.base_dir``) to an equal spec."""
    return yaml.dump(to_dict(spec), Dumper=_Dumper, sort_keys=False, allow_unicode=True,
                     default_flow_style=False, width=160)


from anima.spec.report import check_report  # noqa: E402
