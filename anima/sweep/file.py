"""The sweep file: its models, the field paths it varies, and its trials.

A sweep file names one base spec or several, the fields to vary (dotted paths into
the spec's YAML form: ``training.gamma``, ``rewards[0].tol_max``, ``symmetry.arms``),
as a grid (``vary:``, every combination) and/or a list (``variants:``, one set of
values each), the seeds, the steps of each trial, the evaluations to run on it, and
with ``until_bar`` the bar whose first evaluation met ends a trial's training
(:mod:`anima.time_to_bar`).
:func:`load` validates all of it, then every trial's spec with the normal spec
loader, before anything runs; each broken rule is one :class:`SpecError` naming
the field (``vary.rewards[3].tol_max: the base spec has 2 rewards``).
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import numbers
import re
import string
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, Mapping

from pydantic import BaseModel, BeforeValidator, ConfigDict, ValidationError, model_validator

from anima import spec as spec_lib
from anima.errors import UsageError
from anima.spec.errors import SpecError, fail, format_path, from_validation_error, show
from anima.spec.values import (
    Bool,
    Envs,
    NonNegative,
    Positive,
    Seed,
    Steps,
    Str,
    check_keys,
    choice,
    sequence,
)

DEFAULT_TRIAL_NAME = "{variant}-s{seed}"
PLACEHOLDERS = ("variant", "spec", "seed")
# the fields a sweep sets itself: a trial's seed and steps come from ``seeds`` and ``steps``
OWN_FIELDS = {"training.seed": "seeds", "training.steps": "steps"}
NAME_CHARS = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
MAX_TRIALS = 10_000


# -- field paths --------------------------------------------------------------

_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")


def parse_path(text: str) -> tuple:
    """"rewards[0].tol_max" -> ("rewards", 0, "tol_max"); ValueError if malformed."""
    parts: list = []
    pos = 0
    while pos < len(text):
        if parts and text[pos] == "." and pos + 1 < len(text) and text[pos + 1] != "[":
            pos += 1
        elif parts and text[pos] != "[":
            raise ValueError
        match = _PART.match(text, pos)
        if match is None or (not parts and match.group(2) is not None):
            raise ValueError
        parts.append(match.group(1) if match.group(1) is not None else int(match.group(2)))
        pos = match.end()
    if not parts:
        raise ValueError
    return tuple(parts)


def _path_text(parts: tuple) -> str:
    return format_path(parts)


def apply(data: dict, parts: tuple, value: Any, base: str) -> None:
    """Set ``parts`` of a spec's YAML form to ``value`` in place; a missing mapping on
    the way is created. SpecError (at the path, relative) where the base spec has no
    such place: a list index past its end, a key into a value that is not a mapping."""
    node: Any = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        where = _path_text(parts[:i]) if i else "the spec"
        if isinstance(part, int):
            if not isinstance(node, list):
                raise SpecError("", f"{where} is not a list in {base} (got {show(node)})")
            if part >= len(node):
                n = len(node)
                what = where[:-1] if n == 1 and where.endswith("s") else where
                raise SpecError("", f"{base} has {n} {what}")
            if last:
                node[part] = copy.deepcopy(value)
            else:
                node = node[part]
            continue
        if not isinstance(node, dict):
            raise SpecError("", f"{where} is not a mapping in {base} (got {show(node)})")
        if last:
            node[part] = copy.deepcopy(value)
            return
        nxt = parts[i + 1]
        if node.get(part) is None:
            if isinstance(nxt, int):
                raise SpecError("", f"{base} has no {_path_text(parts[:i + 1])}")
            node[part] = {}
        node = node[part]


# -- the models ---------------------------------------------------------------

class _Model(BaseModel):
    """Frozen, no unknown keys (reported with a did-you-mean)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data: Any) -> Any:
        if isinstance(data, Mapping):
            check_keys(data, list(cls.model_fields))
        return data


def _mapping(value: Any) -> Any:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ValueError(f"must be a mapping (got {show(value)})")
    return value


def _paths(value: Any, *, grid: bool = False) -> dict:
    """A mapping of field paths (to values, or with ``grid`` to non-empty lists of them)."""
    value = _mapping(value)
    out = {}
    for key, v in value.items():
        if not isinstance(key, str):
            raise fail(f"keys must be field paths such as rewards[0].tol_max (got {show(key)})")
        try:
            parse_path(key)
        except ValueError:
            raise fail("not a field path: write section.key, or list[index].key "
                       "(rewards[0].tol_max)", key) from None
        if key in OWN_FIELDS:
            raise fail(f"the sweep's {OWN_FIELDS[key]}: sets it for every trial", key)
        if grid:
            if not isinstance(v, (list, tuple)):
                raise fail(f"must be a list of the values to try (got {show(v)})", key)
            if not v:
                raise fail("must list at least one value", key)
            for i, item in enumerate(v):
                for j in range(i):
                    if v[j] == item:
                        raise fail(f"lists {show(item)} twice", key, i)
        out[key] = list(v) if grid else v
    return out


def _variant(value: Any) -> Any:
    value = _mapping(value)
    name = value.get("name")
    if name is not None and not (isinstance(name, str) and NAME_CHARS.match(name)):
        raise fail(f"must be a name of letters, digits, '.', '_' and '-' (got {show(name)})",
                   "name")
    rest = _paths({k: v for k, v in value.items() if k != "name"})
    if not rest:
        raise ValueError("must set at least one field (path: value)")
    return {"name": name, "set": rest}


def _seeds(value: Any) -> Any:
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        if not 1 <= int(value) <= MAX_TRIALS:
            raise ValueError(f"a count of seeds must be in [1, {MAX_TRIALS:,}] (got {int(value)})")
        return list(range(int(value)))
    value = sequence(value)
    if not value:
        raise ValueError("must list at least one seed")
    for i, s in enumerate(value):
        if s in value[:i]:
            raise fail(f"lists seed {show(s)} twice", i)
    return value


def _number_or_vec(value: Any) -> Any:
    if isinstance(value, (list, tuple)):
        if len(value) != 3 or not all(_finite(v) for v in value):
            raise ValueError(f"must be a number or a list of 3 numbers (got {show(value)})")
        return tuple(float(v) for v in value)
    if not _finite(value):
        raise ValueError(f"must be a number or a list of 3 numbers (got {show(value)})")
    return float(value)


def _finite(v: Any) -> bool:
    return (isinstance(v, numbers.Real) and not isinstance(v, bool)
            and math.isfinite(float(v)))


class Eval(_Model):
    """One evaluation of every trial: ``anima eval``'s options (docs/using.md)."""

    name: Str | None = None  # the column group's name; default from the options
    episodes: Envs = 16
    seconds: Positive = 10.0
    sweep: Str | None = None
    seed: Seed = 0
    push: NonNegative | None = None
    push_duration: Positive = 0.1
    without_locks: Bool | None = None  # None: eval's default (without, for a faded run)
    set: Annotated[dict[str, Any], BeforeValidator(_mapping)] = {}

    @model_validator(mode="after")
    def _holds(self) -> Eval:
        for label, value in self.set.items():
            try:
                _number_or_vec(value)
            except ValueError as err:
                raise fail(str(err), "set", label) from None
        if self.name is not None and not self.name.strip():
            raise fail("must not be empty", "name")
        return self

    @property
    def label(self) -> str:
        """The name of its column group: given, or said from its options."""
        if self.name is not None:
            return self.name
        parts = []
        if self.sweep is not None:
            parts.append(f"sweep {self.sweep}")
        if self.push is not None:
            parts.append(f"push {self.push:g} N" + (
                f" {self.push_duration:g} s" if self.push_duration != 0.1 else ""))
        if self.without_locks is not None:
            parts.append("without locks" if self.without_locks else "with locks")
        parts += [f"{k}={_show_value(v)}" for k, v in self.set.items()]
        if self.episodes != 16 or self.seconds != 10.0:
            parts.append(f"{self.episodes}x{self.seconds:g}s")
        if self.seed != 0:
            parts.append(f"seed {self.seed}")
        return ", ".join(parts) or "eval"

    def options(self) -> dict:
        """What its cached result is keyed by (everything but the name)."""
        return json.loads(json.dumps({  # as JSON reads it back: vectors as lists
            "episodes": self.episodes, "seconds": self.seconds, "sweep": self.sweep,
            "seed": self.seed, "push": self.push,
            "push_duration": self.push_duration if self.push is not None else None,
            "without_locks": self.without_locks,
            "set": {k: _number_or_vec(v) for k, v in self.set.items()}}))


class UntilBar(_Model):
    """Each trial trains until its bar is met (:func:`anima.time_to_bar.measure`): an
    evaluation every ``every`` decisions, judged by the bar of docs/results.md."""

    every: Steps
    bar: Str | None = None  # the bar's name; default: the variant's base spec's file stem
    give_up: Steps | None = None  # decisions after which an unmet bar ends a trial
    episodes: Envs = 16
    seconds: Positive = 10.0

    @model_validator(mode="after")
    def _settles(self) -> UntilBar:
        from anima.evaluate import SETTLE_S

        if self.seconds <= SETTLE_S:
            raise fail(f"must be more than {SETTLE_S:g} s (tracking errors count after the "
                       f"first {SETTLE_S:g} s of an episode; got {self.seconds:g})", "seconds")
        return self

    def bar_of(self, base: str) -> str:
        """The bar of a variant of the base spec ``base`` (its file stem)."""
        return self.bar if self.bar is not None else base


class Sweep(_Model):
    """A validated sweep file (the YAML form; :func:`load` reads one)."""

    base_dir: Path = Path(".")  # resolves the spec paths: the sweep file's folder
    name: Str | None = None  # default: the file's stem
    spec: Str | None = None
    specs: Annotated[tuple[Str, ...], BeforeValidator(sequence)] = ()
    seeds: Annotated[tuple[Seed, ...], BeforeValidator(_seeds)] = (0,)
    steps: Steps
    set: Annotated[dict[str, Any], BeforeValidator(_paths)] = {}
    vary: Annotated[dict[str, list], BeforeValidator(lambda v: _paths(v, grid=True))] = {}
    variants: Annotated[tuple[Annotated[dict, BeforeValidator(_variant)], ...],
                        BeforeValidator(sequence)] = ()
    evals: Annotated[tuple[Eval, ...], BeforeValidator(sequence)] = (Eval(),)
    until_bar: UntilBar | None = None
    trial_name: Str = DEFAULT_TRIAL_NAME
    backend: Annotated[Literal["cpu", "mjx"], BeforeValidator(choice("cpu", "mjx"))] | None = None
    checkpoint_steps: Steps = 500_000
    checkpoint_seconds: Positive = 300.0
    report_steps: Steps = 20_000

    @model_validator(mode="after")
    def _rules(self) -> Sweep:
        if self.name is not None and not NAME_CHARS.match(self.name):
            raise fail(f"must be a name of letters, digits, '.', '_' and '-' "
                       f"(got {show(self.name)})", "name")
        if (self.spec is None) == (not self.specs):
            raise fail("give the base spec as spec: FILE, or several as specs: [A, B]"
                       + (" (not both)" if self.spec is not None else ""),
                       "specs" if self.specs else "spec")
        for i, path in enumerate(self.specs):
            if path in self.specs[:i]:
                raise fail(f"lists {show(path)} twice", "specs", i)
        names: dict[str, int] = {}
        for i, ev in enumerate(self.evals):
            if ev.label in names:
                raise fail(f"two evals are named {ev.label!r} (evals[{names[ev.label]}] too): "
                           "give each its own name", "evals", i, "name")
            names[ev.label] = i
        if not self.evals:
            raise fail("must list at least one evaluation (or leave evals out: one plain eval)",
                       "evals")
        seen: dict[str, int] = {}
        for i, v in enumerate(self.variants):
            if v["name"] is not None:
                if v["name"] in seen:
                    raise fail(f"variants[{seen[v['name']]}] has this name too", "variants", i,
                               "name")
                seen[v["name"]] = i
        text = self.trial_name
        try:
            keys = {k for _, k, _, _ in string.Formatter().parse(text) if k}
            text.format(variant="v", spec="s", seed=0)
        except (ValueError, IndexError, KeyError, AttributeError):
            keys = None
        if keys is None or not keys <= set(PLACEHOLDERS):
            raise fail("may use only the placeholders {variant}, {spec} and {seed} "
                       f"(got {show(self.trial_name)})", "trial_name")
        if "seed" not in keys:
            raise fail("must hold {seed}: each seed trains into its own directory",
                       "trial_name")
        if "/" in text or "\\" in text or text.startswith("."):
            raise fail("is a directory name, not a path: --runs DIR says where the trials go",
                       "trial_name")
        if self.until_bar is not None and (self.until_bar.give_up or 0) > self.steps:
            raise fail(f"must be at most steps ({self.steps:,}): the trials train no further "
                       f"(got {self.until_bar.give_up:,})", "until_bar", "give_up")
        return self

    @property
    def spec_paths(self) -> tuple[str, ...]:
        return (self.spec,) if self.spec is not None else self.specs

    def spec_field(self, i: int) -> tuple:
        """Where the i-th base spec is named in the file."""
        return ("spec",) if self.spec is not None else ("specs", i)


# -- trials -------------------------------------------------------------------

@dataclass(frozen=True)
class Variant:
    """One spec a sweep trains: a base spec with values set, under its name."""

    name: str
    base: str  # the base spec's stem
    values: dict  # path -> value (the varied ones: a named variant's and the grid's)
    spec: Any  # the validated anima.spec.Spec
    base_spec: Any  # the base spec as its file has it (an until_bar bar reads it)


@dataclass(frozen=True)
class Trial:
    """One training and its evaluations: a variant, one seed, a run directory name."""

    name: str
    variant: Variant
    seed: int


@dataclass(frozen=True)
class Plan:
    sweep: Sweep
    path: Path  # the sweep file
    variants: tuple[Variant, ...]
    trials: tuple[Trial, ...] = field(default=())

    @property
    def name(self) -> str:
        return self.sweep.name or self.path.stem


def read(path: Path | str) -> Sweep:
    """The validated sweep file at ``path`` (its models only: :func:`load` checks the trials)."""
    path = Path(path)
    if not path.is_file():
        raise SpecError("", f"no such file {str(path)!r}")
    try:
        data = spec_lib.read_yaml(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError("", f"could not read {str(path)!r}: {exc}") from None
    return from_dict(data, path.resolve().parent)


def from_dict(data: Any, base_dir: Path | str = Path(".")) -> Sweep:
    if not isinstance(data, Mapping):
        raise SpecError("", "the top level must be a mapping (spec, steps, vary, evals, ...)"
                        f" (got {show(data)})")
    if "base_dir" in data:
        raise SpecError("base_dir", "unknown key")
    try:
        return Sweep.model_validate({**data, "base_dir": Path(base_dir)})
    except ValidationError as exc:
        raise from_validation_error(exc) from None


def load(path: Path | str) -> Plan:
    """The sweep file at ``path``, every trial's spec validated and its evaluations
    checked against it; UsageError (one line, ``FILE: field: rule``) at the first
    broken rule."""
    path = Path(path)
    try:
        sweep = read(path)
        variants = tuple(_variants(sweep))
        trials = tuple(_trials(sweep, variants))
    except SpecError as err:
        raise UsageError(f"{path}: {err}") from None
    return Plan(sweep, path, variants, trials)


def _variants(sweep: Sweep):
    bases = []
    for i, ref in enumerate(sweep.spec_paths):
        where = format_path(sweep.spec_field(i))
        file = Path(ref) if Path(ref).is_absolute() else sweep.base_dir / ref
        if not file.is_file():
            raise SpecError(where, f"no such file {ref!r} (relative to the sweep file's folder, "
                                   f"{sweep.base_dir})")
        try:
            base = spec_lib.load(file)
            text = spec_lib.read_yaml(file.read_text(encoding="utf-8"))
        except SpecError as err:
            raise SpecError(where, f"{ref}: {err}") from None
        bases.append((file, base, text))
    stems = [f.stem for f, _, _ in bases]
    for i, stem in enumerate(stems):
        if stem in stems[:i]:
            raise SpecError(format_path(sweep.spec_field(i)),
                            f"two base specs are named {stem!r}: a variant is named by its "
                            "spec's file name")
    grid_keys = list(sweep.vary)
    combos = list(itertools.product(*(sweep.vary[k] for k in grid_keys)))
    named = list(sweep.variants) or [None]
    if len(bases) * len(combos) * len(named) * len(sweep.seeds) > MAX_TRIALS:
        raise SpecError("vary", f"makes more than {MAX_TRIALS:,} trials")
    short = _short_names([*grid_keys, *(k for v in sweep.variants for k in v["set"])])
    several = len(bases) > 1
    for file, base, text in bases:
        who = f"the base spec {file.name}" if several else "the base spec"
        for vi, variant in enumerate(named):
            for combo in combos:
                data = copy.deepcopy(text) if isinstance(text, dict) else {}
                values: dict = {}
                for key, value in sweep.set.items():
                    _apply_at(data, key, value, who, ("set", key))
                if variant is not None:
                    for key, value in variant["set"].items():
                        _apply_at(data, key, value, who, ("variants", vi, key))
                        values[key] = value
                for key, value in zip(grid_keys, combo):
                    _apply_at(data, key, value, who, ("vary", key))
                    values[key] = value
                parts = [file.stem]
                if variant is not None:
                    parts.append(variant["name"] or "--".join(
                        f"{short[k]}={_show_value(v)}" for k, v in variant["set"].items()))
                parts += [f"{short[k]}={_show_value(v)}" for k, v in zip(grid_keys, combo)]
                name = _safe("--".join(parts))
                try:
                    spec = spec_lib.from_dict(data, file.resolve().parent)
                except SpecError as err:
                    raise _trial_error(err, sweep, variant, vi, grid_keys, name) from None
                _check_evals(sweep, spec, name)
                _check_bar(sweep, spec, file.stem, name)
                yield Variant(name, file.stem, values, spec, base)


def _apply_at(data: dict, key: str, value: Any, who: str, loc: tuple) -> None:
    try:
        apply(data, parse_path(key), value, who)
    except SpecError as err:
        raise SpecError(loc, err.rule) from None


def _trial_error(err: SpecError, sweep: Sweep, variant, vi: int, grid_keys, name: str):
    """A trial's spec error, at the sweep's field that set the value when one did."""
    path = err.path
    candidates = [(("vary", k), k) for k in grid_keys]
    if variant is not None:
        candidates += [(("variants", vi, k), k) for k in variant["set"]]
    candidates += [(("set", k), k) for k in sweep.set]
    for loc, key in candidates:
        if path == key or path.startswith(key + ".") or path.startswith(key + "[") \
                or key.startswith(path + ".") or key.startswith(path + "["):
            return SpecError(loc, f"{err.rule} (trial {name})")
    return SpecError("", f"trial {name}: {err}")


def _check_evals(sweep: Sweep, spec, name: str) -> None:
    """Each evaluation's sweep label and held targets exist in the trial's spec."""
    from anima import evaluate

    for i, ev in enumerate(sweep.evals):
        try:
            if ev.sweep is not None:
                evaluate.sweep_values(spec, ev.sweep, 1)
        except UsageError as err:
            raise SpecError(("evals", i, "sweep"), f"{_rule(err)} (trial {name})") from None
        try:
            evaluate.parse_holds(spec, [(k, _number_or_vec(v)) for k, v in ev.set.items()],
                                 warn=lambda msg: None)
        except UsageError as err:
            label = str(err).split(":", 1)[0].removeprefix("--set ")
            raise SpecError(("evals", i, "set", label), f"{_rule(err)} (trial {name})") from None
    if (sweep.backend or spec.physics.backend) == "mjx":
        from anima.physics import mjx

        if problems := mjx.spec_problems(spec):
            raise SpecError("backend", f"mjx: {problems[0]} (trial {name})")


def _check_bar(sweep: Sweep, spec, base: str, name: str) -> None:
    """The until_bar bar can judge the trial's evaluations (:func:`anima.bars.problem`)."""
    from anima import bars

    if sweep.until_bar is None:
        return
    bar = sweep.until_bar.bar_of(base)
    if (why := bars.problem(bar, spec)) is None:
        return
    if sweep.until_bar.bar is not None:
        raise SpecError(("until_bar", "bar"), f"{bar!r} {why} (trial {name})")
    raise SpecError("until_bar", f"the base spec's name {bar!r} {why}; name a bar with "
                                 f"until_bar.bar (trial {name})")


def _rule(err: UsageError) -> str:
    """A command-line refusal (``--sweep X: rule``) as a field's rule."""
    text = str(err)
    return text.split(": ", 1)[1] if text.startswith("--") and ": " in text else text


def _trials(sweep: Sweep, variants: tuple[Variant, ...]):
    seen: dict[str, str] = {}
    for v in variants:
        for seed in sweep.seeds:
            name = _safe(sweep.trial_name.format(variant=v.name, spec=v.base, seed=seed))
            if name in seen:
                raise SpecError("trial_name", f"trials {seen[name]} and {v.name} seed {seed} "
                                f"would share the directory {name!r}: use {{variant}}")
            seen[name] = f"{v.name} seed {seed}"
            yield Trial(name, v, seed)


def _short_names(keys: list[str]) -> dict[str, str]:
    """Each field path by its last key where that is unambiguous, else in full."""
    last = {k: str([p for p in parse_path(k) if isinstance(p, str)][-1]) for k in keys}
    counts: dict[str, int] = {}
    for k in dict.fromkeys(keys):
        counts[last[k]] = counts.get(last[k], 0) + 1
    return {k: last[k] if counts[last[k]] == 1 else k.replace("[", "").replace("]", "")
            for k in keys}


def _show_value(value: Any) -> str:
    if value is None or isinstance(value, bool):
        return show(value)
    if isinstance(value, numbers.Real):
        return f"{value:g}"
    if isinstance(value, str):
        return value
    if isinstance(value, (list, tuple)) and all(
            isinstance(v, (str, numbers.Real)) and not isinstance(v, bool) for v in value):
        return "_".join(_show_value(v) for v in value)
    digest = hashlib.sha1(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()
    return digest[:8]


def _safe(name: str) -> str:
    """A directory name: what is not a letter, digit or one of ._=+- becomes '_'."""
    out = re.sub(r"[^A-Za-z0-9._=+-]", "_", name)
    return out if not out.startswith(".") else "_" + out[1:]
