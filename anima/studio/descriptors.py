"""Character descriptors in the workspace: finding them, and the files their MJCF reads.

A descriptor (:mod:`anima.characters.descriptor`) is a YAML mapping with ``mjcf`` and
``root`` at its top level; a spec never has those keys. :func:`find` walks the
workspace for them cheaply: it skips hidden folders, ``node_modules``, run
directories (those holding ``checkpoints/``) and files over MAX_BYTES, and parses a
file only when it has both keys on lines of their own.

:func:`mjcf_files` lists what MuJoCo would read to compile an MJCF (its includes, its
mesh, skin, height-field and texture files), so that the workspace can refuse an MJCF
that reaches outside it before MuJoCo reads anything.
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Iterator

import yaml

from anima.characters import DESCRIPTOR_SUFFIXES

KEYS = ("mjcf", "root")  # the top-level keys that make a YAML file a descriptor
SKIP_DIRS = ("node_modules", "__pycache__")
RUN_MARK = "checkpoints"  # a folder holding one is a run directory: not searched
MAX_BYTES = 256 * 1024
_KEY_LINES = [re.compile(rf"^{k}\s*:", re.MULTILINE) for k in KEYS]
# the compiler's folder for each asset element's files (an include's: the main file's)
ASSET_DIRS = {"mesh": "meshdir", "skin": "meshdir", "hfield": "meshdir", "texture": "texturedir"}


def is_descriptor(path: Path) -> bool:
    """Whether the file at ``path`` is a YAML mapping with the descriptor's keys."""
    try:
        if path.stat().st_size > MAX_BYTES:
            return False
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return False
    if not all(k.search(text) for k in _KEY_LINES):
        return False  # the cheap test: no line starting with each key
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        return False
    return isinstance(data, dict) and all(k in data for k in KEYS)


def find(root: Path) -> Iterator[Path]:
    """Every descriptor file under ``root``, folders in name order (links not followed)."""
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith(".") and d not in SKIP_DIRS
                             and not (Path(dirpath) / d / RUN_MARK).is_dir())
        for f in sorted(filenames):
            path = Path(dirpath) / f
            if not f.startswith(".") and f.endswith(DESCRIPTOR_SUFFIXES) and is_descriptor(path):
                yield path


def mjcf_of(descriptor: Path) -> str | None:
    """The descriptor's ``mjcf`` value as written, or None when it has none (the loader
    then names the mistake)."""
    try:
        data = yaml.safe_load(descriptor.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return None
    mjcf = data.get("mjcf") if isinstance(data, dict) else None
    return mjcf if isinstance(mjcf, str) else None


def mjcf_files(mjcf: Path) -> Iterator[Path]:
    """Every file compiling ``mjcf`` reads besides itself, as absolute paths: each
    include before it is read (a caller that stops at one outside stops the reading),
    then each asset file, from the compiler's ``meshdir``/``texturedir``/``assetdir``.
    A file that does not parse yields nothing more (MuJoCo names the error)."""
    mjcf = Path(os.path.realpath(mjcf))
    base = mjcf.parent
    trees = []
    pending, seen = [mjcf], {mjcf}
    while pending:
        try:
            tree = ET.parse(pending.pop(0)).getroot()
        except (OSError, ET.ParseError):
            return
        trees.append(tree)
        for inc in tree.iter("include"):
            path = Path(os.path.realpath(base / inc.get("file", "")))
            if inc.get("file") and path not in seen:
                yield path
                pending.append(path)
                seen.add(path)
    dirs = _compiler_dirs(trees)
    for tree in trees:
        for el in tree.iter():
            if el.tag == "include":
                continue
            folder = base / dirs.get(ASSET_DIRS.get(el.tag, ""), "")
            for attr, value in el.attrib.items():
                if attr.startswith("file") and value:
                    yield Path(os.path.realpath(folder / value))


def _compiler_dirs(trees: list[ET.Element]) -> dict[str, str]:
    """meshdir and texturedir as MuJoCo reads them: ``assetdir`` sets both, their own
    attributes win (each from the last compiler element that sets it)."""
    out: dict[str, str] = {}
    compilers = [c for t in trees for c in t.iter("compiler")]
    for c in compilers:
        if c.get("assetdir") is not None:
            out["meshdir"] = out["texturedir"] = c.get("assetdir")
    for c in compilers:
        for key in ("meshdir", "texturedir"):
            if c.get(key) is not None:
                out[key] = c.get(key)
    return out
