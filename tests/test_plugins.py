"""Plugins (issue 17): a plugin that fails to import fails every time, an edited plugin
is read again, and a plugin cannot replace a built-in label."""

from __future__ import annotations

import pytest

from anima import labels, spec as spec_lib

LABEL = '''from anima.labels import label

@label(unit="m", description="{what}")
def {name}(f):
    return f.com[:, 2] * {factor}
'''


def _spec(tmp_path, plugin="plug.py", label="PluginHeight"):
    return (f"plugins: [{plugin}]\nrewards:\n  - {{label: {label}, objective: maximize, "
            "tol_min: 0, tol_max: 1, priority: 1}\n")


def test_a_failing_plugin_fails_every_time(tmp_path):
    (tmp_path / "plug.py").write_text("raise RuntimeError('broken on purpose')\n")
    for _ in range(2):
        with pytest.raises(spec_lib.SpecError, match="RuntimeError: broken on purpose"):
            spec_lib.loads(_spec(tmp_path), base_dir=tmp_path)


def test_an_edited_plugin_is_read_again(tmp_path):
    plug = tmp_path / "plug.py"
    plug.write_text(LABEL.format(what="first", name="PluginHeight", factor=1.0))
    spec_lib.loads(_spec(tmp_path), base_dir=tmp_path)
    assert labels.get("PluginHeight").description == "first"
    plug.write_text(LABEL.format(what="second", name="PluginHeight", factor=2.0))
    spec_lib.loads(_spec(tmp_path), base_dir=tmp_path)
    assert labels.get("PluginHeight").description == "second"


def test_a_plugin_cannot_replace_a_built_in_label(tmp_path):
    (tmp_path / "plug.py").write_text(LABEL.format(what="mine", name="CoMVelX", factor=1.0))
    with pytest.raises(spec_lib.SpecError, match="label 'CoMVelX' is built in"):
        spec_lib.loads(_spec(tmp_path, label="CoMVelX"), base_dir=tmp_path)
    assert labels.get("CoMVelX").description.startswith("Forward")
