"""A spec in and out: from a YAML file, YAML text or a parsed mapping to a validated
:class:`Spec`, and back to the YAML form in the user's structure."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping

from pydantic import BaseModel, ValidationError

from anima.spec.errors import SpecError, from_validation_error, show
from anima.spec.models import SECTIONS, Spec
from anima.spec.values import check_keys
from anima.spec.yaml_format import read_yaml, write_yaml


def from_dict(data: Any, base_dir: Path | str = Path(".")) -> Spec:
    """Validate a parsed spec (the YAML form); ``base_dir`` resolves relative files."""
    if data is None:
        raise SpecError("", "the spec is empty: expected a mapping of sections "
                            "(at least a reward or a real-time item)")
    if not isinstance(data, Mapping):
        raise SpecError("", f"the top level must be a mapping of sections (got {show(data)})")
    if nesting(data) > MAX_NESTING:
        raise SpecError("", f"nested more than {MAX_NESTING} levels deep (a spec needs a few)")
    try:
        check_keys(data, SECTIONS)
        return Spec.model_validate(data, context={"base_dir": Path(base_dir)})
    except ValidationError as exc:
        raise from_validation_error(exc) from None


MAX_NESTING = 32  # levels of mappings and lists; a spec's deepest is about 5


def nesting(data: Any) -> int:
    """How many levels of mappings and lists ``data`` holds (counted without recursion,
    so that any depth is measured)."""
    deepest, stack = 0, [(data, 1)]
    while stack:
        value, depth = stack.pop()
        children = value.values() if isinstance(value, Mapping) else \
            value if isinstance(value, (list, tuple)) else None
        if children is None:
            continue
        deepest = max(deepest, depth)
        if depth <= MAX_NESTING:  # deeper than that is refused anyway
            stack.extend((child, depth + 1) for child in children)
    return deepest


def loads(text: str, base_dir: Path | str = Path(".")) -> Spec:
    """Validate a spec given as YAML text."""
    return from_dict(read_yaml(text), base_dir)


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
    """Tuples as lists, all the way down: what YAML writes."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _given(model: BaseModel) -> dict:
    """The fields the user set, in the YAML form."""
    return _plain(model.model_dump(exclude_unset=True))


def _item(model: BaseModel) -> dict:
    """A list item as the user wrote it; an error_reward that sets nothing is left out."""
    out = _given(model)
    if not out.get("error_reward", True):
        del out["error_reward"]
    return out


def _scene(spec: Spec) -> dict | None:
    """The flat scene section with the options that differ from their defaults."""
    defaults = spec.scene.defaults
    changed = {k: v for k, v in spec.scene.options.items() if defaults.get(k) != v}
    if spec.scene.type != "flat" or changed:
        return {"type": spec.scene.type, **changed}
    return None


def _termination(spec: Spec) -> dict:
    """The termination the user set; allowed_contacts only where not the character's."""
    out = _given(spec.termination)
    ground_ok = sorted(spec.character_desc.ground_ok)
    if out.get("allowed_contacts", ground_ok) == ground_ok:
        out.pop("allowed_contacts", None)
    return out


def _perturbations(spec: Spec) -> dict:
    """The perturbations the user set; push bodies only where not the character's root."""
    out = _given(spec.perturbations)
    push = out.get("push")
    if push and push.get("bodies") == [spec.character_desc.root]:
        del push["bodies"]
    if out.get("randomize") == {}:
        del out["randomize"]
    return out


def to_dict(spec: Spec) -> dict:
    """The spec in its YAML form: the user's structure, defaults mostly left out.
    ``from_dict(to_dict(s), s.base_dir) == s``."""
    out: dict[str, Any] = {"character": spec.character}
    if spec.plugins:
        out["plugins"] = list(spec.plugins)
    if scene := _scene(spec):
        out["scene"] = scene
    if physics := _given(spec.physics):
        out["physics"] = physics
    if spec.poses_file is not None:
        out["poses"] = spec.poses_file
    elif spec.poses:
        out["poses"] = _plain(spec.poses)
    if spec.initial_pose_name is None:  # an inline pose, even an empty one
        out["initial_pose"] = dict(spec.initial_pose)
    elif spec.initial_pose_name != "stand":
        out["initial_pose"] = spec.initial_pose_name
    for section in ("realtime_info", "realtime_positions", "rewards"):
        if items := getattr(spec, section):
            out[section] = [_item(it) for it in items]
    if symmetry := {k: v for k, v in spec.symmetry.items() if v != "none"}:
        out["symmetry"] = symmetry
    if spec.mirror is not None:
        out["mirror"] = spec.mirror.model_dump(mode="json", exclude_defaults=True) or True
    if spec.locks:
        out["locks"] = _plain(spec.locks)
    if spec.lock_fade is not None:
        out["lock_fade"] = spec.lock_fade.model_dump(mode="json", exclude_defaults=True)
    if termination := _termination(spec):
        out["termination"] = termination
    if perturbations := _perturbations(spec):
        out["perturbations"] = perturbations
    if training := _given(spec.training):
        out["training"] = training
    return out


def dump(spec: Spec) -> str:
    """YAML text that :func:`loads` back (with ``spec.base_dir``) to an equal spec."""
    return write_yaml(to_dict(spec))


def relocated(spec: Spec, base_dir: Path | str) -> Spec:
    """``spec`` with its file references (a character descriptor, plugin files, a poses
    file) rewritten relative to ``base_dir``, for a copy written there (a run's snapshot)."""
    from anima import characters

    def moved(ref: str) -> str:
        path = Path(ref) if Path(ref).is_absolute() else Path(spec.base_dir) / ref
        return os.path.relpath(path.resolve(), Path(base_dir).resolve())

    update: dict[str, Any] = {"base_dir": Path(base_dir)}
    if characters.is_descriptor_path(spec.character):
        update["character"] = moved(spec.character)
    update["plugins"] = tuple(moved(p) if p.endswith(".py") else p for p in spec.plugins)
    if spec.poses_file is not None:
        update["poses_file"] = moved(spec.poses_file)
    return spec.model_copy(update=update)

