"""The rules that need more than the value itself: the character's DoFs, bodies and
limb pairs, the scene table of :mod:`anima.scenes`, the label registry and the files
beside the spec. Each function checks one section's YAML form and returns the
normalized form the models store."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Mapping

from pydantic import ValidationInfo

from anima import characters, scenes
from anima.spec.errors import SpecError, fail, hint, num, show, show_key, suggest
from anima.spec.values import LOCK_KINDS, integer, mapping, number
from anima.spec.yaml_format import read_yaml

DOF_RANGE_SLACK_DEG = 1e-9  # a pose exactly at a DoF's limit, up to rounding, is inside


def character(ref: str, base_dir: Path) -> characters.Character:
    """The character ``ref`` names (a bundled name or a descriptor file); the
    descriptor's own one-line error otherwise."""
    from anima.characters.descriptor import DescriptorError

    if not characters.is_descriptor_path(ref) and ref not in characters.BUNDLED:
        raise ValueError(f"unknown character {ref!r}" + hint(ref, list(characters.BUNDLED))
                         + "; or name a descriptor file (.yaml)")
    try:
        return characters.resolve(ref, base_dir)
    except DescriptorError as err:
        raise ValueError(str(err)) from None


def character_of(info: ValidationInfo) -> characters.Character | None:
    """The spec's character, when it validated (else its error comes first)."""
    ref = info.data.get("character")
    if ref is None:
        return None
    return characters.resolve(ref, info.data.get("base_dir", Path(".")))


# -- labels -----------------------------------------------------------------


def check_label(name: str, kind: str, who: str) -> str:
    """``name`` if the registry has a label of that kind; ``who`` begins the rule
    for a label of another kind ("rewards need" -> "rewards need a scalar label")."""
    from anima import labels  # imported on use: the registry imports jax

    registry = labels.REGISTRY
    if name not in registry:
        same_kind = [n for n, lab in registry.items() if lab.kind == kind]
        guess = suggest(name, same_kind) or suggest(name, list(registry))
        extra = f" (did you mean {guess!r}?)" if guess else " (see `anima labels`)"
        raise ValueError(f"unknown label {name!r}{extra}")
    if registry[name].kind != kind:
        raise ValueError(f"{name!r} is a {registry[name].kind} label; {who} a {kind} label")
    return name


def load_plugins(refs: tuple[str, ...], base_dir: Path) -> None:
    """Import each plugin (a module name, or a file relative to ``base_dir``) so that
    its labels are in the registry before the rewards and real-time items name them."""
    from anima import labels

    for i, ref in enumerate(refs):
        try:
            labels.load_plugins([ref], base_dir)
        except labels.PluginError as exc:
            rule = str(exc) if str(exc).startswith("could not load") else \
                f"could not load {ref!r}: {exc}"
            raise fail(rule.splitlines()[0], i) from None


# -- scene --------------------------------------------------------------------


def scene_input(data: Mapping) -> dict:
    """The flat YAML form ``{type: stairs, steps: 5}`` -> ``{type, options}``, every
    option filled in with its default and checked by :func:`anima.scenes.resolve_options`."""
    kind = data.get("type", "flat")
    if not isinstance(kind, str):
        raise fail(f"must be a string (got {show(kind)})", "type")
    if kind not in scenes.SCENES:
        raise fail(f"unknown scene type {kind!r}" + hint(kind, list(scenes.SCENES)), "type")
    given = {key: _scene_option(kind, key, value) for key, value in data.items() if key != "type"}
    try:
        options = dict(scenes.resolve_options(kind, given))
    except ValueError as exc:
        match = re.match(r"scene option \w+\.(\w+) (.*)$", str(exc))
        if match:
            raise fail(match.group(2), match.group(1)) from None
        raise fail(str(exc)) from None
    return {"type": kind, "options": options}


def _scene_option(kind: str, key: Any, value: Any) -> float | int:
    """One option of scene ``kind`` as its type (an int default: an integer option)."""
    defaults = scenes.SCENES[kind]
    if key not in defaults:
        raise fail("unknown key" + _scene_key_hint(kind, key), show_key(key))
    try:
        return integer(value) if isinstance(defaults[key], int) else number(value)
    except ValueError as exc:
        raise fail(str(exc), key) from None


def _scene_key_hint(kind: str, key: Any) -> str:
    other = [name for name, options in scenes.SCENES.items() if key in options]
    if other:
        return f" (an option of scene {other[0]!r}, not {kind!r})"
    if not scenes.SCENES[kind]:
        return f" (scene {kind!r} has no options)"
    return hint(key, ["type", *scenes.SCENES[kind]], "known keys")


# -- poses --------------------------------------------------------------------


def poses_input(value: Any, base_dir: Path) -> Any:
    """``poses:`` as a mapping of pose names: the mapping given, or the content of
    the poses file it names (relative to ``base_dir``)."""
    if isinstance(value, str):
        return _read_poses_file(value, base_dir)
    if not isinstance(value, Mapping):
        raise ValueError(f"must be a path to a poses file or a mapping of poses (got {show(value)})")
    return value


def _read_poses_file(name: str, base_dir: Path) -> Any:
    path = Path(name)
    if not path.is_absolute():
        path = base_dir / path
    if not path.is_file():
        raise ValueError(f"no such file {str(path)!r}")
    try:
        loaded = read_yaml(path.read_text(encoding="utf-8"))
    except SpecError as exc:
        raise ValueError(f"{name!r}: {exc.rule}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"could not read {str(path)!r}: {exc}") from None
    if loaded is None:
        return {}
    if not isinstance(loaded, Mapping):
        raise ValueError(f"{name!r} must hold a mapping of pose names (got {show(loaded)})")
    return loaded


def check_pose(pose: Mapping[str, float], char: characters.Character) -> None:
    """Every DoF of ``pose`` (DoF -> degrees) is the character's, within its range."""
    dofs = {d.name: d for d in char.dofs}
    for name, degrees in pose.items():
        if name not in dofs:
            raise fail("unknown DoF" + hint(name, list(dofs), f"the {char.name}'s DoFs"), name)
        lo, hi = dofs[name].range_deg
        if not lo - DOF_RANGE_SLACK_DEG <= degrees <= hi + DOF_RANGE_SLACK_DEG:
            raise fail(f"must be within the DoF's range [{lo:g}, {hi:g}] degrees "
                       f"(got {num(degrees)})", name)


def check_poses(poses: Mapping[str, Mapping[str, float]], char: characters.Character) -> None:
    for name, pose in poses.items():
        try:
            check_pose(pose, char)
        except SpecError as exc:
            raise SpecError((name, *exc.loc), exc.rule) from None


def named_pose(name: str, char: characters.Character | None,
               poses: Mapping[str, Mapping[str, float]] | None) -> dict[str, float]:
    """The pose called ``name``: the spec's ``poses`` first, then the character's;
    {} while the character or the poses are invalid (their error comes first)."""
    if char is None or poses is None:
        return {}
    known = {**char.poses, **poses}
    if name not in known:
        raise ValueError(f"unknown pose {name!r}" + hint(name, list(known)))
    return dict(known[name])


# -- symmetry, locks, contacts --------------------------------------------------


def symmetry(value: Any, char: characters.Character | None) -> dict[str, str]:
    """pair -> S / A / none for every limb pair of the character (absent: none)."""
    value = mapping(value)
    pairs = list(char.limb_pairs) if char is not None else None
    out: dict[str, str] = {}
    for pair, mode in value.items():
        if pairs is not None and pair not in pairs:
            raise fail("unknown limb pair" + hint(pair, pairs, f"the {char.name}'s pairs"),
                       show_key(pair))
        out[pair] = _symmetry_mode(pair, mode)
    if pairs is None:
        return out
    return {pair: out.get(pair, "none") for pair in pairs}


def _symmetry_mode(pair: str, mode: Any) -> str:
    """S or A in either case; none, null or false for no symmetry."""
    if mode is None or mode is False or (isinstance(mode, str) and mode.lower() == "none"):
        return "none"
    if isinstance(mode, str) and mode.upper() in ("S", "A"):
        return mode.upper()
    raise fail(f"must be S, A or none (got {show(mode)})", pair)


def locks(value: Any, char: characters.Character | None) -> dict[str, tuple[str, ...]]:
    """body -> the locked kinds in canonical order, bodies in the character's order;
    a body with an empty list is left out."""
    value = mapping(value)
    if char is None:
        return {}
    out: dict[str, tuple[str, ...]] = {}
    for body, kinds in value.items():
        if body not in char.bodies:
            raise fail("unknown body" + hint(body, list(char.bodies), f"the {char.name}'s bodies"),
                       show_key(body))
        if chosen := _lock_kinds(body, kinds):
            out[body] = chosen
    return {body: out[body] for body in char.bodies if body in out}


def _lock_kinds(body: str, kinds: Any) -> tuple[str, ...]:
    """One kind or a list of them (rotation / translation, or R / T) -> a canonical tuple."""
    kinds = [kinds] if isinstance(kinds, str) else kinds
    if not isinstance(kinds, (list, tuple)):
        raise fail(f"must be a list of rotation / translation (got {show(kinds)})", body)
    chosen = set()
    for i, kind in enumerate(kinds):
        word = {"r": "rotation", "t": "translation"}.get(kind.lower(), kind.lower()) \
            if isinstance(kind, str) else kind
        if word not in LOCK_KINDS:
            guess = suggest(kind, LOCK_KINDS)
            advice = f"did you mean {guess!r}?" if guess else "use rotation or translation, or R / T"
            raise fail(f"unknown lock kind {show(kind)} ({advice})", body, i)
        chosen.add(word)
    return tuple(k for k in LOCK_KINDS if k in chosen)


def check_contacts(bodies: tuple[str, ...], char: characters.Character) -> None:
    """Every body allowed to touch the ground is one of the character's."""
    for i, body in enumerate(bodies):
        if body not in char.bodies:
            raise fail(f"unknown body {body!r}" + hint(body, list(char.bodies),
                                                       f"the {char.name}'s bodies"),
                       "allowed_contacts", i)


# -- roles ------------------------------------------------------------------

HEAD_RULE_LABEL = "HeadHeightRelFeet"  # what termination.head_below reads


def head_rule(termination, char: characters.Character):
    """``termination`` with head_below off for a character without the roles it reads,
    unless the user set it (then check_roles says which role is missing)."""
    from anima import labels

    missing = set(labels.get(HEAD_RULE_LABEL).roles) - set(char.roles)
    if missing and "head_below" not in termination.model_fields_set:
        return termination.model_copy(update={"head_below": None})
    return termination


def labels_read(spec) -> list[tuple[tuple, str]]:
    """(where, label) for every label the spec reads."""
    out = [((section, i, "label"), item.label) for section, i, item in spec.realtime_items()]
    out += [(("rewards", i, "label"), r.label) for i, r in enumerate(spec.rewards)]
    if spec.termination.head_below is not None:
        out.append((("termination", "head_below"), HEAD_RULE_LABEL))
    return out


def check_roles(spec) -> None:
    """Every label the spec reads finds its roles in the character."""
    from anima import labels

    char = spec.character_desc
    for where, name in labels_read(spec):
        missing = [r for r in labels.get(name).roles if r not in char.roles]
        if missing:
            has = ", ".join(char.roles) or "none"
            raise SpecError(where, f"{name} reads the role{'s' if len(missing) > 1 else ''} "
                            f"{', '.join(missing)}, which character {spec.character!r} has not got "
                            f"(its roles: {has}; a descriptor's roles: section names them)")


def check_mirror(spec) -> None:
    """With ``mirror:`` on, the character and the real-time items mirror."""
    if spec.mirror is None:
        return
    from anima import mirror

    try:
        mirror.check(spec)
    except mirror.MirrorError as err:
        raise SpecError(err.where, err.rule) from None



def check_lock_fade(spec) -> None:
    """A lock fade needs locks to fade, and its trigger names one of the spec's reward
    terms."""
    fade = spec.lock_fade
    if fade is None:
        return
    if not spec.locks:
        raise SpecError(("lock_fade",), "there are no locks to fade (add a locks section, or "
                                     "remove lock_fade)")
    if fade.when is not None:
        names = [t.name for t in spec.reward_terms()]
        if fade.when.term not in names:
            raise SpecError(("lock_fade", "when", "term"),
                            f"unknown reward term {fade.when.term!r}"
                            + hint(fade.when.term, names, "the spec's reward terms"))


# -- perturbations ------------------------------------------------------------


def push_bodies(push, char: characters.Character):
    """``push`` with its bodies checked against the character's, or filled in with
    the character's root when it names none."""
    if push.bodies is None:
        return push.model_copy(update={"bodies": (char.root,)})
    for i, body in enumerate(push.bodies):
        if body not in char.bodies:
            raise fail(f"unknown body {body!r}" + hint(body, list(char.bodies),
                                                       f"the {char.name}'s bodies"),
                       "push", "bodies", i)
    return push
