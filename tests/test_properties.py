"""Properties over random inputs (Hypothesis): the kinematics against their definitions and
MuJoCo-free identities, the fuzzy surface's bounds and symmetry."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cddr_mj.control import fuzzy
from cddr_mj.model import kinematics as kin
ANCHORS = np.array([(-0.35, -0.35), (0.35, -0.35), (0.35, 0.35), (-0.35, 0.35)])
inside = st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)).map(np.array)
velocity = st.tuples(st.floats(-1, 1), st.floats(-1, 1)).map(np.array)


def surface(e, ie):
    """The fast surface, built at the first call (not at import: a mutation run forks each
    mutant from a process that has imported the tests, and must not inherit a built one)."""
    return fuzzy.make_fast_surface()(e, ie)


@settings(max_examples=200, deadline=None)
@given(inside)
def test_jacobian_rows_are_unit_vectors_from_anchor_to_effector(p):
    j = kin.jacobian(p)
    np.testing.assert_allclose(np.linalg.norm(j, axis=1), 1.0, atol=1e-12)
    for i in range(4):
        d = p - ANCHORS[i]
        np.testing.assert_allclose(j[i] * np.linalg.norm(d), d, atol=1e-12)
    np.testing.assert_allclose(kin.pseudo_inverse(j) @ j, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(kin.pseudo_inverse(j), np.linalg.pinv(j), atol=1e-10)


@settings(max_examples=200, deadline=None)
@given(inside, velocity)
def test_cable_rates_are_the_derivative_of_the_lengths(p, v):
    h = 1e-6
    fd = (kin.cable_lengths(p + h * v) - kin.cable_lengths(p - h * v)) / (2 * h)
    np.testing.assert_allclose(kin.cable_rates(p, v), fd, atol=1e-7)
    np.testing.assert_allclose(kin.cable_rates(p, v), kin.jacobian(p) @ v, atol=1e-14)


@settings(max_examples=200, deadline=None)
@given(inside)
def test_forward_position_inverts_the_lengths(p):
    np.testing.assert_allclose(kin.forward_position(kin.cable_lengths(p)), p, atol=1e-10)


@settings(max_examples=300, deadline=None)
@given(st.floats(-10, 10), st.floats(-10, 10))
def test_fuzzy_surface_is_bounded_by_the_outer_centroids(e, ie):
    s = float(surface(e, ie))
    assert abs(s) <= 0.5334  # the centroid of the outer output term, not the universe's 0.6


@settings(max_examples=300, deadline=None)
@given(st.floats(-2, 2), st.floats(-1.3, 1.3))
def test_fuzzy_surface_is_odd_where_table_1_is_antisymmetric(e, ie):
    """Table 1 breaks antisymmetry only in rows ∫e = NB/PB, which fire for |∫e| > 4/3."""
    assert abs(float(surface(-e, -ie)) + float(surface(e, ie))) < 1e-12


@settings(max_examples=200, deadline=None)
@given(st.floats(-2, 2), st.floats(-2, 2), st.floats(0, 8))
def test_fuzzy_surface_saturates_outside_its_universe(e, ie, extra):
    """Inputs beyond ±2 give the value at the edge (scikit-fuzzy clips to the universe)."""
    big = np.sign(e) * (2 + extra) if e != 0 else 0.0
    if abs(e) == 2 or e == 0:
        return
    edge = float(surface(np.sign(e) * 2.0, ie))
    assert float(surface(big, ie)) == edge
