import numpy as np
import pytest

from anima import characters
WALKER = characters.get("walker")
from anima.symmetry import full_names, layout

PAIRS = list(WALKER.limb_pairs)


def test_no_symmetry_is_identity():
    lay = layout(WALKER, {})
    assert lay.dim == lay.full_dim == 39
    a = np.random.default_rng(0).uniform(-1, 1, (4, 39))
    np.testing.assert_array_equal(lay.expand(a), a)


@pytest.mark.parametrize("mode", ["S", "A"])
def test_all_pairs_reduce_to_25(mode):
    lay = layout(WALKER, {p: mode for p in PAIRS})
    assert lay.dim == 25 and lay.full_dim == 39
    assert not any(n.startswith("right_") for n in lay.names)


@pytest.mark.parametrize("pair", PAIRS)
@pytest.mark.parametrize("mode", ["S", "A"])
def test_each_pair_expands_by_mirror_signs(pair, mode):
    lay = layout(WALKER, {pair: mode})
    left, right = (WALKER.joint(n) for n in WALKER.limb_pairs[pair])
    removed = len(right.dofs) + 1
    assert lay.dim == 39 - removed
    rng = np.random.default_rng(1)
    reduced = rng.uniform(-1, 1, (3, lay.dim))
    full = lay.expand(reduced)
    names = full_names(WALKER)
    col = {n: i for i, n in enumerate(names)}
    for dl, dr in zip(left.dofs, right.dofs):
        expected = dl.mirror * full[:, col[dl.name]]
        if mode == "A":
            expected = -expected
        np.testing.assert_allclose(full[:, col[dr.name]], expected)
    # strengths are shared, never negated
    np.testing.assert_allclose(full[:, col[f"{right.name}_strength"]],
                               full[:, col[f"{left.name}_strength"]])
    # every other slot is the policy's own, unchanged
    for n in lay.names:
        np.testing.assert_allclose(full[:, col[n]], reduced[:, lay.names.index(n)])


def test_mirror_sign_is_the_geometric_mirror():
    # mirroring y -> -y keeps rotations about y and flips those about x or z;
    # right ranges are the mirrored [-hi, -lo] of the left ones
    for pair, (ln, rn) in WALKER.limb_pairs.items():
        for dl, dr in zip(WALKER.joint(ln).dofs, WALKER.joint(rn).dofs):
            assert dl.axis == dr.axis
            flips = abs(dl.axis[1]) < 0.5
            assert dl.mirror == (-1 if flips else 1), dl.name
            if flips:
                assert dr.range_deg == (-dl.range_deg[1], -dl.range_deg[0])
            else:
                assert dr.range_deg == dl.range_deg


def test_antisymmetric_thighs_and_shins_alternate():
    # the biped run: a forward left leg means a backward right leg
    lay = layout(WALKER, {p: "A" for p in PAIRS})
    names = list(lay.names)
    reduced = np.zeros(lay.dim)
    reduced[names.index("left_thigh_flex")] = 0.8
    reduced[names.index("left_shin_flex")] = 0.5
    full = lay.expand(reduced)
    col = {n: i for i, n in enumerate(full_names(WALKER))}
    assert full[col["right_thigh_flex"]] == pytest.approx(-0.8)
    assert full[col["right_shin_flex"]] == pytest.approx(-0.5)


def test_reduce_inverts_expand():
    lay = layout(WALKER, {"arms": "A", "thighs": "S"})
    reduced = np.random.default_rng(2).uniform(-1, 1, (5, lay.dim))
    np.testing.assert_allclose(lay.reduce(lay.expand(reduced)), reduced)


def test_rejects_unknown_pair_and_mode():
    with pytest.raises(ValueError, match="unknown limb pair"):
        layout(WALKER, {"wings": "S"})
    with pytest.raises(ValueError, match="must be S, A or none"):
        layout(WALKER, {"arms": "X"})
