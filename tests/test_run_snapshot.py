"""A run's spec.yaml is self-contained (issue 17): a spec that uses a pose library and a
plugin file by relative paths trains into a run directory that plays and resumes with
those files gone, and a resume notices a changed pose library or plugin."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

from anima import policy, spec as spec_lib, train
from anima.errors import UsageError

DATA = Path(__file__).resolve().parent / "data"
SPEC = """character: walker
plugins: [../lib/my_labels.py]
poses: ../lib/poses.yaml
initial_pose: {pose}
rewards:
  - {{label: LeftHandX, objective: maximize, tol_min: 0, tol_max: 1, priority: 1}}
training: {{preset: fast, envs: 4, unroll: 8, batch_size: 16, hidden: [8]}}
"""


@pytest.fixture
def project(tmp_path):
    (tmp_path / "lib").mkdir()
    shutil.copy(DATA / "my_labels.py", tmp_path / "lib")
    shutil.copy(DATA / "poses.yaml", tmp_path / "lib")
    (tmp_path / "specs").mkdir()
    pose = next(iter(yaml.safe_load((DATA / "poses.yaml").read_text())))
    spec_file = tmp_path / "specs" / "run.yaml"
    spec_file.write_text(SPEC.format(pose=pose))
    return tmp_path, spec_file


def test_a_run_keeps_its_poses_and_plugins_and_plays_without_them(project):
    root, spec_file = project
    run = root / "runs" / "one"
    train.train(spec_lib.load(spec_file), run, steps=32, progress=lambda line: None)
    stored = yaml.safe_load((run / "spec.yaml").read_text())
    assert stored["plugins"] == ["plugins/my_labels.py"] and isinstance(stored["poses"], dict)
    assert (run / "plugins" / "my_labels.py").read_bytes() == (DATA / "my_labels.py").read_bytes()
    moved = root / "elsewhere"
    shutil.move(str(run), moved)
    shutil.rmtree(root / "lib")
    assert policy.load(moved).spec.rewards[0].label == "LeftHandX"


def test_a_resume_notices_a_changed_pose_library_or_plugin(project):
    root, spec_file = project
    run = root / "runs" / "one"
    train.train(spec_lib.load(spec_file), run, steps=32, progress=lambda line: None)
    poses = root / "lib" / "poses.yaml"
    original = poses.read_text()
    library = yaml.safe_load(original)
    name = next(iter(library))
    dof = next(iter(library[name]))
    library[name][dof] = float(library[name][dof]) + 1.0
    poses.write_text(yaml.safe_dump(library))
    with pytest.raises(UsageError, match="differs from the given spec in 'initial_pose'|'poses'"):
        train.train(spec_lib.load(spec_file), run, steps=64, resume=True, progress=lambda l: None)
    poses.write_text(original)
    plugin = root / "lib" / "my_labels.py"
    plugin.write_text(plugin.read_text() + "\n# edited\n")
    with pytest.raises(UsageError, match="plugin .*my_labels.py changed since"):
        train.train(spec_lib.load(spec_file), run, steps=64, resume=True, progress=lambda l: None)
