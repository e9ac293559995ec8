"""The studio's workspace: a folder holding ``specs/``, ``poses/`` and ``runs/``.

Every path the API takes goes through :meth:`Workspace.resolve` (or, for a
character's descriptor, which may sit anywhere in the workspace,
:meth:`Workspace.resolve_in_workspace`), which refuses (:class:`PathRefused`, HTTP
400) NUL bytes, absolute paths, ``..`` components, backslashes, hidden components
and anything whose real path (symlinks followed) leaves the area it names. A
character's MJCF, and every file it reads, must be inside the workspace too
(:meth:`Workspace.check_descriptor`). Nothing outside the workspace is read or
written; the bundled presets and characters are read from the package, never written.
"""

from __future__ import annotations

import math
import os
import re
import tempfile
from pathlib import Path, PurePosixPath
from typing import Any, Mapping

import yaml

from anima import characters
from anima import spec as spec_lib
from anima.characters.descriptor import DescriptorError, load_cached
from anima.studio import descriptors

AREAS = ("specs", "poses", "runs")
SPEC_SUFFIXES = (".yaml", ".yml")
NAME_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")
MAX_PATH = 400
POSE_LIBRARY = "_library.yaml"  # every saved pose, {name: {DoF: degrees}}, for specs' `poses:`


class PathRefused(ValueError):
    """A path the API will not touch: the message names the rule (HTTP 400)."""


class Invalid(ValueError):
    """Content that breaks a rule (HTTP 422): ``path`` names the field, ``rule`` what is wrong."""

    def __init__(self, path: str, rule: str):
        self.path, self.rule = path, rule
        super().__init__(f"{path}: {rule}" if path else rule)


def presets_dir() -> Path:
    """The bundled presets: the repository's ``presets/`` (or a packaged copy)."""
    here = Path(__file__).resolve().parent.parent
    for cand in (here / "presets", here.parent / "presets"):
        if cand.is_dir():
            return cand
    return here.parent / "presets"


def check_name(name: str, what: str = "name") -> str:
    """One plain path component: letters, digits, ``_ . -``, not starting with a dot."""
    if not isinstance(name, str) or "\x00" in name:
        raise PathRefused(f"{what}: NUL bytes are not allowed")
    if "/" in name or "\\" in name:
        raise PathRefused(f"{what}: must be a single name, not a path (got {name!r})")
    if name in (".", ".."):
        raise PathRefused(f"{what}: '..' and '.' are not allowed")
    if not NAME_RE.fullmatch(name):
        raise PathRefused(f"{what}: must be 1-100 letters, digits, '_', '.' or '-', "
                          f"starting with a letter, digit or '_' (got {name!r})")
    return name


def trained_presets(presets: Path) -> list[Path]:
    """The presets shipped with trained weights: ``presets/NAME/`` run directories."""
    if not presets.is_dir():
        return []
    return sorted(d for d in presets.iterdir() if d.is_dir() and (d / "spec.yaml").is_file()
                  and any((d / "checkpoints").glob("*.ckpt")))


class Workspace:
    def __init__(self, root: Path | str):
        root = Path(root)
        root.mkdir(parents=True, exist_ok=True)
        self.root = root.resolve()
        for area in AREAS:
            (self.root / area).mkdir(exist_ok=True)

    def add_trained_presets(self, presets: Path) -> list[str]:
        """Copy each shipped trained preset into ``runs/NAME`` unless a run of that name
        exists (so a fresh workspace has policies to play); returns the names copied.
        A copy (not a link: links out of the workspace are refused) written to a
        temporary name first, so an interrupted copy never looks like a run."""
        import shutil

        copied = []
        for src in trained_presets(presets):
            dest = self.area("runs") / src.name
            if dest.exists() or not NAME_RE.fullmatch(src.name):
                continue
            tmp = self.area("runs") / f".{src.name}.copying"
            shutil.rmtree(tmp, ignore_errors=True)
            shutil.copytree(src, tmp)
            tmp.rename(dest)
            copied.append(src.name)
        return copied

    def area(self, area: str) -> Path:
        return self.root / area

    # -- paths ----------------------------------------------------------------

    def resolve(self, area: str, rel: str, *, suffixes: tuple[str, ...] = ()) -> Path:
        """``rel`` (a '/'-separated path inside ``area``) as an absolute path, or PathRefused."""
        if area not in AREAS:
            raise PathRefused(f"unknown area {area!r}")
        return self._resolve_under(self.area(area).resolve(), rel, suffixes)

    def resolve_in_workspace(self, rel: str, *, suffixes: tuple[str, ...] = ()) -> Path:
        """``rel`` (a '/'-separated path from the workspace's root) as an absolute path,
        by the rules of :meth:`resolve`."""
        return self._resolve_under(self.root, rel, suffixes)

    @staticmethod
    def _resolve_under(base: Path, rel: str, suffixes: tuple[str, ...]) -> Path:
        if not isinstance(rel, str) or "\x00" in rel:
            raise PathRefused("path: NUL bytes are not allowed")
        if not rel:
            raise PathRefused("path: must not be empty")
        if len(rel) > MAX_PATH:
            raise PathRefused(f"path: must be at most {MAX_PATH} characters")
        if "\\" in rel:
            raise PathRefused("path: backslashes are not allowed")
        if rel.startswith("/") or re.match(r"[A-Za-z]:", rel) or os.path.isabs(rel):
            raise PathRefused("path: absolute paths are not allowed")
        parts = PurePosixPath(rel).parts
        if any(p == ".." for p in rel.split("/")):
            raise PathRefused("path: '..' is not allowed")
        for p in parts:
            if p.startswith("."):
                raise PathRefused(f"path: hidden or dot components are not allowed (got {p!r})")
            if not NAME_RE.fullmatch(p):
                raise PathRefused(f"path: each component must be letters, digits, '_', '.' or '-' "
                                  f"(got {p!r})")
        if suffixes and not rel.endswith(suffixes):
            raise PathRefused(f"path: must end with {' or '.join(suffixes)} (got {rel!r})")
        target = base.joinpath(*parts)
        real = Path(os.path.realpath(target))  # follows every symlink on the way
        if real != base and base not in real.parents:
            raise PathRefused("path: leads outside the workspace (through a symbolic link)")
        return real

    def contains(self, path: Path) -> bool:
        """Whether ``path``'s real path (symlinks followed) is inside the workspace."""
        return self.root in Path(os.path.realpath(path)).parents

    def link_out(self, folder: Path) -> str | None:
        """The first entry under ``folder`` (as a path from it) whose real path leaves the
        workspace (a symbolic link out); None when there is none. Links are not followed
        while walking, so a link's own target is all that is looked at."""
        for dirpath, dirnames, filenames in os.walk(folder):
            for name in sorted(dirnames) + sorted(filenames):
                path = Path(dirpath) / name
                if not self.contains(path):
                    return path.relative_to(folder).as_posix()
        return None

    def relative(self, area: str, path: Path) -> str:
        return path.relative_to(self.area(area).resolve()).as_posix()

    # -- files ----------------------------------------------------------------

    @staticmethod
    def write_atomic(path: Path, text: str) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=path.suffix)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    def list_files(self, area: str, suffixes: tuple[str, ...]) -> list[str]:
        base = self.area(area).resolve()
        out = []
        for dirpath, dirnames, filenames in os.walk(base):  # does not follow directory links
            dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
            for f in sorted(filenames):
                if f.startswith(".") or not f.endswith(suffixes):
                    continue
                p = Path(dirpath) / f
                try:
                    self.resolve(area, p.relative_to(base).as_posix())
                except PathRefused:
                    continue  # a link out, or an odd name: not offered
                out.append(p.relative_to(base).as_posix())
        return out

    # -- characters -----------------------------------------------------------

    def character_files(self) -> list[str]:
        """The workspace's character descriptors, as paths from its root."""
        return [p.relative_to(self.root).as_posix() for p in descriptors.find(self.root)
                if self.contains(p)]

    def character(self, ref: str) -> characters.Character:
        """The character ``ref`` names: a bundled name, or a descriptor's path from the
        workspace's root. KeyError for an unknown name; PathRefused for a path (or an
        MJCF) leading out; Invalid (path "character") for a broken descriptor."""
        if not characters.is_descriptor_path(ref):
            return characters.get(ref)
        path = self.resolve_in_workspace(ref, suffixes=characters.DESCRIPTOR_SUFFIXES)
        if not path.is_file():
            raise KeyError(ref)
        self.check_descriptor(path)
        try:
            return load_cached(path)
        except DescriptorError as err:
            raise Invalid("character", str(err).replace(str(path), ref)) from None

    def check_descriptor(self, path: Path) -> None:
        """The descriptor's MJCF, and every file compiling it reads, inside the
        workspace; else PathRefused, one line naming the descriptor and its field."""
        rel = path.relative_to(self.root).as_posix()
        mjcf = descriptors.mjcf_of(path)
        if mjcf is None:
            return  # no mjcf to read: the descriptor's loader names the mistake
        if not self.contains(path.parent / mjcf):
            raise PathRefused(f"{rel}: mjcf: must be a file inside the workspace (got {mjcf!r})")
        for read in descriptors.mjcf_files(path.parent / mjcf):
            if not self.contains(read):
                raise PathRefused(f"{rel}: mjcf: {Path(mjcf).name} reads {str(read)!r}, "
                                  "outside the workspace")

    # -- specs ----------------------------------------------------------------

    def check_references(self, data: Any, base_dir: Path) -> None:
        """A spec's file references (plugins, a poses file, a character's descriptor and
        what its MJCF reads) must stay inside the workspace; plugins only as ``.py``
        files (a module name could import anything)."""
        if not isinstance(data, Mapping):
            return
        plugins = data.get("plugins")
        refs = [plugins] if isinstance(plugins, str) else plugins if isinstance(plugins, list) else []
        for i, ref in enumerate(refs):
            if not isinstance(ref, str):
                continue
            if not ref.endswith(".py"):
                raise Invalid(f"plugins[{i}]", "the studio loads plugins only as .py files inside "
                                               f"the workspace (got {ref!r})")
            self._inside(ref, base_dir, f"plugins[{i}]")
        poses = data.get("poses")
        if isinstance(poses, str):
            self._inside(poses, base_dir, "poses")
        character = data.get("character")
        if isinstance(character, str) and characters.is_descriptor_path(character):
            self._inside(character, base_dir, "character")
            try:
                self.check_descriptor(Path(os.path.realpath(base_dir / character)))
            except PathRefused as err:
                raise Invalid("character", str(err)) from None

    def _inside(self, ref: str, base_dir: Path, where: str) -> None:
        if "\x00" in ref or os.path.isabs(ref):
            raise Invalid(where, f"must be a relative path inside the workspace (got {ref!r})")
        real = Path(os.path.realpath(base_dir / ref))
        if self.root not in real.parents:
            raise Invalid(where, f"must stay inside the workspace (got {ref!r})")

    def validate(self, data: Any, base_dir: Path | None = None) -> spec_lib.Spec:
        """A parsed spec (the YAML form) -> Spec, or Invalid with anima check's path and rule."""
        base_dir = base_dir or self.area("specs")
        self.check_references(data, base_dir)
        try:
            return spec_lib.from_dict(data, base_dir)
        except spec_lib.SpecError as err:
            raise Invalid(err.path, err.rule) from None

    def validate_text(self, text: str, base_dir: Path | None = None) -> spec_lib.Spec:
        """YAML text -> Spec, read as ``anima check`` reads it (duplicate keys, YAML 1.2 numbers)."""
        try:
            data = spec_lib.read_yaml(text)
        except spec_lib.SpecError as err:
            raise Invalid(err.path, err.rule) from None
        return self.validate(data, base_dir)

    def load_spec_file(self, path: Path) -> spec_lib.Spec:
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise Invalid("", f"could not read the spec: {exc}") from None
        return self.validate_text(text, path.parent)

    # -- poses ----------------------------------------------------------------

    def pose_path(self, name: str) -> Path:
        check_name(name, "pose name")
        if name.startswith("_"):
            raise PathRefused("pose name: must not start with '_'")
        return self.resolve("poses", f"{name}.yaml")

    def saved_poses(self) -> dict[str, dict[str, float]]:
        out = {}
        for rel in self.list_files("poses", (".yaml",)):
            if "/" in rel or rel == POSE_LIBRARY:
                continue
            try:
                data = yaml.safe_load(self.resolve("poses", rel).read_text(encoding="utf-8"))
            except (OSError, yaml.YAMLError, UnicodeDecodeError):
                continue
            if isinstance(data, dict):
                out[rel[:-5]] = data
        return out

    def save_pose(self, name: str, pose: dict[str, float]) -> Path:
        path = self.pose_path(name)
        self.write_atomic(path, yaml.safe_dump(pose, sort_keys=False))
        library = self.saved_poses()
        self.write_atomic(self.resolve("poses", POSE_LIBRARY), yaml.safe_dump(library, sort_keys=False))
        return path


def validate_pose(data: Any, character: characters.Character) -> dict[str, float]:
    """{DoF name: degrees}, each a known DoF of ``character`` and within its range."""
    if not isinstance(data, Mapping):
        raise Invalid("", "a pose must be a mapping of DoF name to degrees")
    ranges = {d.name: d.range_deg for d in character.dofs}
    out = {}
    for name, value in data.items():
        if name not in ranges:
            raise Invalid(str(name), f"not a DoF of {character.name} "
                                     f"(DoFs: {', '.join(character.dof_names)})")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise Invalid(name, f"must be a finite number of degrees (got {value!r})")
        lo, hi = ranges[name]
        if not lo <= value <= hi:
            raise Invalid(name, f"must be within the DoF's range {lo:g}..{hi:g} degrees (got {value:g})")
        out[name] = float(value)
    return out
