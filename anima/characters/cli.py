"""``anima character init | list | show``: draft, list and describe characters."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from anima import characters
from anima.characters.draft import draft
from anima.errors import UsageError


def cli(args) -> int:
    return {"init": cmd_init, "list": cmd_list, "show": cmd_show}[args.action](args)


def cmd_init(args) -> int:
    mjcf = Path(args.mjcf)
    if not mjcf.is_file():
        raise UsageError(f"character init: no such MJCF file {args.mjcf!r}")
    out = Path(args.out) if args.out else mjcf.with_suffix(".yaml")
    if out.exists() and not args.force:
        raise UsageError(f"character init: {out} exists: pass --force to replace it, or --out")
    if out.resolve().parent != mjcf.resolve().parent:
        raise UsageError(f"character init: --out {out} must be in the MJCF's folder "
                         f"({mjcf.parent}), which the descriptor's mjcf: path is relative to")
    result = draft(mjcf, name=args.name)
    _write_atomically(out, result.text)
    print(f"wrote {out}: review it, then name it in a spec (character: {out.name})")
    for note in result.notes:
        print(f"  note: {note}")
    _check_draft(out)
    return 0


def _check_draft(path: Path) -> None:
    """Load the draft as a spec would; a draft that does not load is a bug of init's,
    said in one line."""
    from anima.characters.descriptor import load

    char = load(path)
    print(f"  {len(char.bodies)} bodies, {len(char.joints)} joints, {char.n_dof} DoFs, "
          f"{len(char.limb_pairs)} limb pairs, roles: {', '.join(char.roles) or 'none'}")


def _write_atomically(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def cmd_list(args) -> int:
    for name in characters.BUNDLED:
        char = characters.get(name)
        print(f"{name}  {char.n_dof} DoFs, {len(char.bodies)} bodies  "
              f"({char.source.relative_to(characters.HERE)})")
    return 0


def cmd_show(args) -> int:
    char = characters.resolve(args.character, Path.cwd())
    from anima.physics.model import build

    _, layout = build(char)
    print(f"{char.name}: {char.mjcf}")
    print(f"  mass {layout.total_mass:.1f} kg, standing height {_height(char):.2f} m")
    print(f"  bodies ({len(char.bodies)}): {', '.join(char.bodies)}")
    print(f"  joints ({len(char.joints)}, {char.n_dof} DoFs):")
    for j in char.joints:
        print(f"    {j.name}  limit {j.torque_limit:g} N*m  kp {j.kp:g}  kv {j.kv:g}")
        for d in j.dofs:
            axis = ", ".join(f"{a:g}" for a in d.axis)
            print(f"      {d.name}  axis ({axis})  range [{d.range_deg[0]:g}, {d.range_deg[1]:g}] deg"
                  f"  mirror {d.mirror:+d}")
    pairs = ", ".join(f"{p} ({l} / {r})" for p, (l, r) in char.limb_pairs.items())
    print(f"  limb pairs: {pairs or 'none'}")
    print(f"  roles: {', '.join(f'{r}={b}' for r, b in char.roles.items()) or 'none'}")
    print(f"  ground contacts: {', '.join(sorted(char.ground_ok)) or 'none'}")
    print(f"  poses: {', '.join(char.poses)}")
    return 0


def _height(char) -> float:
    from anima.characters import size

    return size.standing(char).height


def add_command(sub) -> None:
    p = sub.add_parser("character", help="draft, list and describe characters")
    actions = p.add_subparsers(dest="action", required=True, parser_class=type(p))
    init = actions.add_parser("init", help="draft a character descriptor from an MJCF file")
    init.add_argument("mjcf", help="the MJCF file (its actuators are replaced by Anima's)")
    init.add_argument("--out", help="the descriptor to write (default: beside the MJCF, .yaml)")
    init.add_argument("--name", help="the character's name (default: the file's stem)")
    init.add_argument("--force", action="store_true", help="replace an existing descriptor")
    actions.add_parser("list", help="list the bundled characters, one a line, name first")
    show = actions.add_parser("show", help="a character's bodies, DoFs, pairs, mirror signs, roles")
    show.add_argument("character", help="a bundled name or a descriptor file")
    p.set_defaults(func=cli)
