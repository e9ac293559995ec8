"""Test plugin: adds one scalar and one position label to the info registry."""

from anima.labels import label


@label(unit="m", description="Forward (world x) position of the left hand", roles=("left_hand",))
def LeftHandX(f):
    return f.pos("left_hand")[:, 0]


@label(kind="position", unit="m", description="Midpoint of the hands",
       roles=("left_hand", "right_hand"))
def HandsMid(f):
    return 0.5 * (f.pos("left_hand") + f.pos("right_hand"))
