"""The closed-form projection against an independent bisection oracle."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmot.allocation.projection import project_capped_simplex

from ..hypothesis_profiles import examples


def _oracle(v, lo, hi):
    """Projection by the KKT form p = clip(v - tau, 0, 1), tau by 200 rounds of bisection."""
    total = lambda tau: np.clip(v - tau, 0, 1).sum()  # noqa: E731
    if lo <= total(0.0) <= hi:
        return np.clip(v, 0, 1)
    target = hi if total(0.0) > hi else lo
    a, b = v.min() - 2.0, v.max() + 1.0
    for _ in range(200):
        mid = (a + b) / 2
        a, b = (mid, b) if total(mid) > target else (a, mid)
    return np.clip(v - (a + b) / 2, 0, 1)


@settings(max_examples=examples(300), deadline=None)
@given(
    st.lists(st.floats(-20, 20, allow_nan=False), min_size=1, max_size=12),
    st.data(),
)
def test_matches_oracle(values, data):
    v = np.array(values)
    mask = np.array(data.draw(st.lists(st.booleans(), min_size=len(v), max_size=len(v))))
    mask[data.draw(st.integers(0, len(v) - 1))] = True
    count = int(mask.sum())
    lo = data.draw(st.integers(0, count))
    hi = data.draw(st.integers(lo, count + 2))
    p = project_capped_simplex(v[None], mask[None], np.array([lo], float), np.array([hi], float))[0]
    assert np.all(p[~mask] == 0)
    assert np.all((p >= 0) & (p <= 1))
    assert lo - 1e-9 <= p.sum() <= hi + 1e-9
    np.testing.assert_allclose(p[mask], _oracle(v[mask], lo, hi), atol=1e-9)


def test_rows_are_independent_and_bit_identical():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(6, 9))
    mask = rng.random((6, 9)) < 0.7
    mask[:, 0] = True
    lo, hi = np.zeros(6), np.ones(6)
    batch = project_capped_simplex(v, mask, lo, hi)
    for i in range(6):
        single = project_capped_simplex(v[i : i + 1], mask[i : i + 1], lo[i : i + 1], hi[i : i + 1])
        assert np.array_equal(batch[i], single[0])
