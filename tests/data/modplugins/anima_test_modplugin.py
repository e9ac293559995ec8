"""Test plugin imported by module name (its folder is put on sys.path by the test)."""

from anima.info import label


@label(unit="m", description="Height of the chest")
def ChestHeightFromModule(f):
    return f.pos("chest")[:, 2]
