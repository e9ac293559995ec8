import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from anima.rewards import conditional, evaluate_terms, normalized, satisfied, term_table
from anima.spec import RewardTerm

finite = st.floats(-100, 100, allow_nan=False, allow_infinity=False)


def band():
    return st.tuples(finite, st.floats(1e-3, 50)).map(lambda t: (t[0], t[0] + t[1]))


# hand-computed table: (value, objective, tol_min, tol_max, priority, expected)
CASES = [
    (2.5, "maximize", 0.0, 5.0, 0.4, 0.4 * 0.25),  # halfway: r = 0.5
    (5.0, "maximize", 0.0, 5.0, 0.4, 0.4),          # at tol_max: satisfied
    (9.0, "maximize", 0.0, 5.0, 0.4, 0.4),          # past it: still p
    (-1.0, "maximize", 0.0, 5.0, 0.4, 0.0),         # below tol_min: 0
    (0.2, "minimize", 0.2, 2.0, 0.3, 0.3),          # error at tol_min: satisfied
    (1.1, "minimize", 0.2, 2.0, 0.3, 0.3 * 0.25),   # halfway
    (3.0, "minimize", 0.2, 2.0, 0.3, 0.0),          # beyond tol_max: 0
]


@pytest.mark.parametrize("value,objective,lo,hi,p,expected", CASES)
def test_hand_computed(value, objective, lo, hi, p, expected):
    assert conditional(value, objective, lo, hi, p) == pytest.approx(expected)


def test_elementwise_numpy_and_jax_agree():
    v = np.linspace(-2, 7, 19)
    a = conditional(v, "maximize", 0.0, 5.0, 0.4)
    b = conditional(jnp.asarray(v), "maximize", 0.0, 5.0, 0.4)
    assert a.shape == v.shape
    np.testing.assert_allclose(a, np.asarray(b), rtol=1e-6)


def test_rejects_bad_arguments():
    with pytest.raises(ValueError, match="tol_max must be greater than tol_min"):
        conditional(1.0, "maximize", 2.0, 2.0, 0.5)
    with pytest.raises(ValueError, match="objective must be"):
        conditional(1.0, "maximise", 0.0, 2.0, 0.5)


@settings(max_examples=200, deadline=None)
@given(finite, st.sampled_from(["maximize", "minimize"]), band(), st.floats(0, 1))
def test_bounds(value, objective, tol, p):
    term = conditional(value, objective, tol[0], tol[1], p)
    assert 0.0 <= term <= p + 1e-12


@settings(max_examples=200, deadline=None)
@given(finite, finite, band(), st.floats(0.01, 1))
def test_monotone(a, b, tol, p):
    lo, hi = sorted((a, b))
    up_lo, up_hi = (conditional(x, "maximize", *tol, p) for x in (lo, hi))
    down_lo, down_hi = (conditional(x, "minimize", *tol, p) for x in (lo, hi))
    assert up_lo <= up_hi + 1e-12  # maximize: more is never worse
    assert down_lo >= down_hi - 1e-12  # minimize: less is never worse


@settings(max_examples=200, deadline=None)
@given(band(), st.floats(0.01, 1), st.floats(0, 10))
def test_satisfied_at_the_tolerance(tol, p, beyond):
    lo, hi = tol
    for value in (hi, hi + beyond):
        assert conditional(value, "maximize", lo, hi, p) == pytest.approx(p)
        assert satisfied(normalized(value, "maximize", lo, hi))
    for value in (lo, lo - beyond):
        assert conditional(value, "minimize", lo, hi, p) == pytest.approx(p)
        assert satisfied(normalized(value, "minimize", lo, hi))
    # just inside the band it is not satisfied yet
    inside = hi - 0.01 * (hi - lo)
    assert not satisfied(normalized(inside, "maximize", lo, hi))


def test_vectorized_terms_match_scalar_formula():
    table = {
        "maximize": np.array([True, False]),
        "tol_min": np.array([0.0, 0.2], np.float32),
        "tol_max": np.array([5.0, 2.0], np.float32),
        "priority": np.array([0.4, 0.3], np.float32),
    }
    values = jnp.array([[2.5, 1.1], [6.0, 0.0]])
    terms, r = evaluate_terms(values, table)
    np.testing.assert_allclose(terms, [[0.1, 0.075], [0.4, 0.3]], rtol=1e-6)
    np.testing.assert_allclose(r, [[0.5, 0.5], [1.0, 1.0]], rtol=1e-6)


def term():
    """A random reward term (its name and label do not enter the formula)."""
    return st.builds(
        lambda objective, tol, priority: RewardTerm(
            name="T", label="T", objective=objective, tol_min=tol[0], tol_max=tol[1],
            priority=priority, auto=False),
        st.sampled_from(["maximize", "minimize"]), band(), st.floats(0, 1))


@st.composite
def table_and_values(draw, n_terms=st.integers(1, 5), n_rows=st.integers(1, 4)):
    """(terms, values float64 [B, T]) for T random terms and B rows."""
    count, rows = draw(n_terms), draw(n_rows)
    terms = draw(st.lists(term(), min_size=count, max_size=count))
    values = draw(st.lists(st.lists(finite, min_size=len(terms), max_size=len(terms)),
                           min_size=rows, max_size=rows))
    return terms, np.array(values)


@settings(max_examples=200, deadline=None)
@given(table_and_values())
def test_each_column_of_the_table_is_its_term_alone(case):
    terms, values = case
    table = term_table(terms)
    all_terms, all_r = evaluate_terms(values, table)
    for k, t in enumerate(terms):
        lo, hi, p = table["tol_min"][k], table["tol_max"][k], table["priority"][k]
        v = values[:, k]
        np.testing.assert_array_equal(all_terms[:, k], conditional(v, t.objective, lo, hi, p))
        np.testing.assert_array_equal(all_r[:, k], normalized(v, t.objective, lo, hi))
        r = all_r[:, k]
        assert np.all((0.0 <= r) & (r <= 1.0))
        assert np.all((0.0 <= all_terms[:, k]) & (all_terms[:, k] <= p))
        # how far inside the band the value still is, as a fraction of it (<= 0: past it)
        inside = (hi - v if t.objective == "maximize" else v - lo) / (hi - lo)
        assert np.all(satisfied(r[inside <= 0]))
        assert not np.any(satisfied(r[inside > 2e-6]))


@settings(max_examples=50, deadline=None)
@given(table_and_values(st.just(5), st.just(4)))  # one shape: jax compiles once
def test_jax_and_numpy_evaluate_the_table_alike(case):
    terms, values = case
    table = term_table(terms)
    expected_terms, expected_r = evaluate_terms(values, table)
    got_terms, got_r = evaluate_terms(jnp.asarray(values, jnp.float32), table)
    np.testing.assert_allclose(np.asarray(got_terms), expected_terms, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(np.asarray(got_r), expected_r, rtol=1e-4, atol=1e-5)


def test_satisfied_on_numpy_and_jax():
    r = [1.0, 1.0 - 1e-7, 0.999, 0.0]
    expected = [True, True, False, False]
    assert satisfied(np.array(r)).tolist() == expected
    assert np.asarray(satisfied(jnp.array(r))).tolist() == expected
