"""What every handler of the studio reads: the workspace, its runs, the bundled presets."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from starlette.requests import HTTPConnection

from anima.studio.routes.errors import ApiError
from anima.studio.runs import Runs
from anima.studio.workspace import (
    SPEC_SUFFIXES, Workspace, check_name, presets_dir, trained_presets)


@dataclasses.dataclass
class Studio:
    """The application state (``app.state.studio``), shared by every request."""

    workspace: Workspace
    runs: Runs
    presets: Path  # the bundled presets, read-only

    @classmethod
    def open(cls, root: Path | str) -> Studio:
        """The studio over the workspace at ``root``; the shipped trained presets are
        copied into its ``runs/`` so that a new workspace has policies to play."""
        ws = Workspace(root)
        presets = presets_dir()
        ws.add_trained_presets(presets)
        return cls(ws, Runs(ws.area("runs")), presets)

    def spec_path(self, rel: str) -> Path:
        """A spec file's path inside ``specs/`` (PathRefused for anything else)."""
        return self.workspace.resolve("specs", rel, suffixes=SPEC_SUFFIXES)

    def run_dir(self, name: str) -> Path:
        check_name(name, "run name")
        return self.workspace.resolve("runs", name)

    def existing_run_dir(self, name: str) -> Path:
        d = self.run_dir(name)
        if not d.is_dir():
            raise ApiError(404, f"no run {name!r}")
        return d

    def preset_names(self) -> list[str]:
        return sorted(p.stem for p in self.presets.glob("*.yaml")) if self.presets.is_dir() else []

    def trained_preset_names(self) -> set[str]:
        return {d.name for d in trained_presets(self.presets)}

    def preset_path(self, name: str) -> Path:
        """The preset file of ``name`` (with or without ``.yaml``); 404 when there is none."""
        check_name(name, "preset")
        base = name.removesuffix(".yaml")
        path = self.presets / f"{base}.yaml"
        if not path.is_file():
            raise ApiError(404, f"no preset {base!r} (presets: {', '.join(self.preset_names())})")
        return path


def studio_of(conn: HTTPConnection) -> Studio:
    """The studio a request or WebSocket belongs to."""
    return conn.app.state.studio
