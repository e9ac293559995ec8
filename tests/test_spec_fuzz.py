"""The spec loader under fuzzing: random YAML documents, and mutations of every preset,
are either a valid spec or one SpecError line, never another exception. The command
line turns a SpecError into exit 2. How long a load takes is measured by
benchmarks/spec_fuzz.py (docs/reliability.md), not asserted here."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from anima import spec as spec_lib

PRESETS = sorted((Path(__file__).resolve().parents[1] / "presets").glob("*.yaml"))
SECTION_KEYS = list(spec_lib.models.SECTIONS) + ["label", "min", "max", "tol_min", "tol_max",
                                                  "priority", "objective", "generation"]

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
                    st.sampled_from(["walker", "quadruped", "CoMVelX", "S", "A", "rotation",
                                     "nan", "-.inf", "1e999", "stand", "x.yaml"]))
documents = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(st.one_of(st.sampled_from(SECTION_KEYS), st.text(max_size=8)),
                        inner, max_size=5)),
    max_leaves=30)

FUZZ = settings(max_examples=100, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


def load_or_refuse(text: str) -> None:
    """Load ``text`` as a spec: valid, or one SpecError line; anything else fails."""
    try:
        spec_lib.loads(text)
    except spec_lib.SpecError as err:
        assert str(err) and "\n" not in str(err), repr(str(err))




@FUZZ
@given(documents)
@example({"\n": None})  # a key that is a line break
def test_random_documents_load_or_are_refused_in_one_line(doc):
    load_or_refuse(yaml.safe_dump(doc))


def _benchmark():
    """benchmarks/spec_fuzz.py, whose ``paths`` walks a document."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "spec_fuzz.py"
    mod_spec = importlib.util.spec_from_file_location("spec_fuzz", path)
    module = importlib.util.module_from_spec(mod_spec)
    mod_spec.loader.exec_module(module)
    return module


paths = _benchmark().paths


def _mutated(doc, path, how, new):
    if not path:
        return new if how == "replace" else doc
    parent = doc
    for part in path[:-1]:
        parent = parent[part]
    last = path[-1]
    if how == "replace":
        parent[last] = new
    elif how == "delete":
        del parent[last]
    elif isinstance(parent, dict):
        parent[f"{last}_extra"] = new
    else:
        parent.insert(last, new)
    return doc


@FUZZ
@given(st.sampled_from(PRESETS), st.data(), st.sampled_from(["replace", "delete", "insert"]),
       documents)
def test_mutated_presets_load_or_are_refused_in_one_line(preset, data, how, new):
    doc = yaml.safe_load(preset.read_text())
    path = data.draw(st.sampled_from(list(paths(doc))))
    load_or_refuse(yaml.safe_dump(_mutated(doc, path, how, new)))


@pytest.mark.parametrize("text", [
    "rewards: " + "[" * 3000 + "]" * 3000,
    "rewards:\n" + "".join("  " * i + "- \n" for i in range(400)),
    "a: &a [*a]",
    "x: " + "y" * 1_000_000,
])
def test_pathological_documents_are_one_line(text):
    load_or_refuse(text)
