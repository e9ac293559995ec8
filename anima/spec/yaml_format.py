"""The YAML of spec and poses files: read strictly (duplicate keys are errors, 1e-3 is
a number as in YAML 1.2), written in the presets' style."""

from __future__ import annotations

import re
from typing import Any, Iterable

import yaml

from anima.spec.errors import SpecError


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


def read_yaml(text: str) -> Any:
    """The parsed document; SpecError("", "invalid YAML at line L, column C: ...")."""
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = exc.problem or exc.context or "invalid YAML"
        raise SpecError("", f"invalid YAML{where}: {problem}") from None
    except yaml.YAMLError as exc:
        raise SpecError("", f"invalid YAML: {str(exc).splitlines()[0]}") from None
    except RecursionError:  # the parser recurses once per level of nesting
        raise SpecError("", "invalid YAML: nested too deeply to read (a spec needs a few "
                            "levels)") from None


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


def write_yaml(data: dict) -> str:
    """``data`` (plain dicts, lists and scalars) as YAML text in the presets' style."""
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, allow_unicode=True,
                     default_flow_style=False, width=160)
