"""What every handler of the studio reads: the workspace, its runs, the bundled presets,
its limits, and the thread its spec checks run in."""

from __future__ import annotations

import asyncio
import dataclasses
import functools
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from starlette.requests import HTTPConnection

from anima.studio.limits import Limits
from anima.studio.routes.errors import ApiError
from anima.studio.runs import Runs
from anima.studio.workspace import (
    SPEC_SUFFIXES, PathRefused, Workspace, check_name, presets_dir, trained_presets)


@dataclasses.dataclass
class Studio:
    """The application state (``app.state.studio``), shared by every request."""

    workspace: Workspace
    runs: Runs
    presets: Path  # the bundled presets, read-only
    limits: Limits
    # Validating a spec can build its MuJoCo model: seconds of CPU that, on the event
    # loop, would hold every other request and play socket. The checks run here, one at
    # a time (so the folders a check makes for a new spec's relative files are its own
    # while it runs: anima.studio.routes.specs.existing_folder).
    checker: ThreadPoolExecutor = dataclasses.field(
        default_factory=lambda: ThreadPoolExecutor(max_workers=1, thread_name_prefix="spec-check"))

    @classmethod
    def open(cls, root: Path | str, limits: Limits) -> Studio:
        """The studio over the workspace at ``root``; the shipped trained presets are
        copied into its ``runs/`` so that a new workspace has policies to play."""
        ws = Workspace(root)
        presets = presets_dir()
        ws.add_trained_presets(presets)
        return cls(ws, Runs(ws.area("runs"), max_running=limits.trainers), presets, limits)

    async def check(self, work, *args):
        """``work(*args)``, a validation of a spec, in the checker thread (after the
        checks before it), the event loop free meanwhile; what it returns or raises."""
        return await asyncio.get_running_loop().run_in_executor(
            self.checker, functools.partial(work, *args))

    def spec_path(self, rel: str) -> Path:
        """A spec file's path inside ``specs/`` (PathRefused for anything else)."""
        return self.workspace.resolve("specs", rel, suffixes=SPEC_SUFFIXES)

    def run_dir(self, name: str) -> Path:
        check_name(name, "run name")
        return self.workspace.resolve("runs", name)

    def existing_run_dir(self, name: str) -> Path:
        """The run ``name``'s directory: 404 when there is none, PathRefused when
        anything in it is a link leading out of the workspace (its metrics, its
        checkpoints, its spec are then never read, nor written by a resumed trainer)."""
        d = self.run_dir(name)
        if not d.is_dir():
            raise ApiError(404, f"no run {name!r}")
        out = self.workspace.link_out(d)
        if out is not None:
            raise PathRefused(f"path: runs/{name}/{out} leads outside the workspace "
                              "(through a symbolic link)")
        return d

    def run_names(self) -> list[str]:
        """The runs offered: those with nothing in them leading out of the workspace."""
        return [n for n in self.runs.names() if self.workspace.link_out(self.runs.root / n) is None]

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
