import warnings

import numpy as np
import pytest

from cddr_mj.control import fuzzy
@pytest.fixture(scope="module")
def fast():
    return fuzzy.make_fast_surface()


@pytest.fixture(scope="module")
def reference_array():
    """skfuzzy's own compute() on array inputs (the same arithmetic as scalar calls, faster)."""
    from skfuzzy import control as ctrl

    sim = ctrl.ControlSystemSimulation(fuzzy.build_system())

    def run(e, ie):
        sim.input["e"] = np.asarray(e, dtype=float)
        sim.input["ie"] = np.asarray(ie, dtype=float)
        sim.compute()
        return np.asarray(sim.output["s"])

    return run


# Table 1 of the paper, typed cell by cell from shared/paper.md (rows ∫e, columns e,
# both in the order NB NM NS ZE PS PM PB); the test needs no file outside tests/.
PAPER_TABLE_1 = """
NB NB NB NM NS NS ZE
NB NB NM NM NS ZE PS
NB NM NM NS ZE PS PM
NB NM NS ZE PS PM PB
NM NS ZE PS PM PM PB
NS ZE PS PM PM PB PB
ZE PS PM PM PB PB PB
"""


def test_rule_table_is_the_papers_table_1():
    want = tuple(tuple(row.split()) for row in PAPER_TABLE_1.strip().splitlines())
    assert len(want) == 7 and all(len(r) == 7 for r in want)
    assert fuzzy.RULE_TABLE == want  # all 49 cells
    assert fuzzy.TERMS == ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")


def test_rule_table_literal_cells():
    # spot cells typed from the paper, independent of the parser above
    t = fuzzy.RULE_TABLE
    assert t[0] == ("NB", "NB", "NB", "NM", "NS", "NS", "ZE")
    assert t[3] == ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")
    assert t[6] == ("ZE", "PS", "PM", "PM", "PB", "PB", "PB")
    assert sum(len(r) for r in t) == 49


def test_system_has_49_rules_and_the_papers_universes():
    e, ie, s = fuzzy.build_variables()
    assert (e.universe[0], e.universe[-1]) == (-2.0, 2.0)
    assert (s.universe[0], s.universe[-1]) == (-0.6, 0.6)
    assert len(s.universe) == 101
    assert list(e.terms) == list(fuzzy.TERMS)
    system = fuzzy.build_system()
    assert len(list(system.rules)) == 49


def test_terms_are_symmetric_triangles_with_half_overlap():
    e, _, _ = fuzzy.build_variables()
    u = e.universe
    mfs = np.array([e[t].mf for t in fuzzy.TERMS])
    np.testing.assert_allclose(mfs.sum(axis=0), 1.0, atol=1e-12)  # 50 % overlap: memberships sum to 1
    np.testing.assert_allclose(mfs, mfs[::-1, ::-1], atol=1e-12)  # symmetric about 0
    peaks = u[mfs.argmax(axis=1)]
    np.testing.assert_allclose(peaks, np.linspace(-2, 2, 7), atol=1e-12)


def test_fast_equals_skfuzzy_on_random_points(fast, reference_array):
    rng = np.random.default_rng(42)
    e = rng.uniform(-3.0, 3.0, 10_000)
    ie = rng.uniform(-3.0, 3.0, 10_000)
    # the universe edges, the term peaks and beyond
    edge = np.array([-2.0, -4 / 3, -2 / 3, 0.0, 2 / 3, 4 / 3, 2.0, 2.5, -7.0])
    E, I = np.meshgrid(edge, edge)
    e = np.concatenate([e, E.ravel()])
    ie = np.concatenate([ie, I.ravel()])
    np.testing.assert_allclose(fast(e, ie), reference_array(e, ie), rtol=0, atol=1e-9)


def test_fast_equals_scalar_compute(fast):
    ref = fuzzy.SkfuzzySurface()
    pts = [(0.2, 0.0), (-0.05, 0.3), (1.9, -1.7), (3.0, 0.1)]
    for e, ie in pts:
        assert fast(e, ie) == pytest.approx(float(ref(e, ie)), abs=1e-9)


@pytest.mark.parametrize("points", [21, 101, 1001])
def test_fast_equals_skfuzzy_at_other_resolutions(points):
    from skfuzzy import control as ctrl

    sim = ctrl.ControlSystemSimulation(fuzzy.build_system(points))
    rng = np.random.default_rng(points)
    e, ie = rng.uniform(-2.2, 2.2, (2, 300))
    sim.input["e"], sim.input["ie"] = e, ie
    sim.compute()
    np.testing.assert_allclose(fuzzy.make_fast_surface(points)(e, ie), sim.output["s"], atol=1e-9)


def _index_table():
    return np.array([[fuzzy.TERMS.index(c) for c in row] for row in fuzzy.RULE_TABLE])


def test_rule_table_is_monotone_along_rows_and_columns():
    t = _index_table()
    assert np.all(np.diff(t, axis=0) >= 0) and np.all(np.diff(t, axis=1) >= 0)


def test_rule_table_antisymmetry_has_one_exception():
    """Finding: Table 1 is antisymmetric (cell(-i, -e) = -cell(i, e)) except for one pair,
    (∫e=NB, e=PS) -> NS against (∫e=PB, e=NS) -> PM (antisymmetry would want NM)."""
    t = _index_table() - 3
    bad = np.argwhere(t[::-1, ::-1] != -t)
    assert sorted(map(tuple, bad)) == [(0, 4), (6, 2)]


def test_surface_is_odd_where_the_table_is(fast):
    rng = np.random.default_rng(7)
    e, ie = rng.uniform(-2.5, 2.5, (2, 4000))
    # the odd cell pair fires where ∫e < -4/3 and 0 < e < 4/3, or mirrored
    odd = ((ie < -4 / 3) & (e > 0) & (e < 4 / 3)) | ((ie > 4 / 3) & (e < 0) & (e > -4 / 3))
    np.testing.assert_allclose(fast(-e[~odd], -ie[~odd]), -fast(e[~odd], ie[~odd]), atol=1e-12)
    assert np.max(np.abs(fast(-e[odd], -ie[odd]) + fast(e[odd], ie[odd]))) > 0.01
    assert abs(float(fast(0.0, 0.0))) < 1e-15


def test_surface_at_term_peaks_is_the_table(fast):
    """Where exactly one rule fires fully, s_F is the centroid of that rule's output term:
    so on the 7 x 7 grid of peaks the surface is Table 1, monotone along rows and columns."""
    from skfuzzy import defuzz

    _, _, s = fuzzy.build_variables()
    centroid = {t: defuzz(s.universe, s[t].mf, "centroid") for t in fuzzy.TERMS}
    peaks = np.linspace(-2, 2, 7)
    E, I = np.meshgrid(peaks, peaks)
    want = np.array([[centroid[c] for c in row] for row in fuzzy.RULE_TABLE])
    got = fast(E, I)
    np.testing.assert_allclose(got, want, atol=1e-12)
    assert np.all(np.diff(got, axis=0) >= -1e-12) and np.all(np.diff(got, axis=1) >= -1e-12)


def test_surface_dips_between_peaks_are_small(fast):
    """Finding: between the peaks, max aggregation with the centroid makes s_F dip by up
    to ~0.006 where two rules with the same output term compete; nowhere by more."""
    g = np.linspace(-2.2, 2.2, 177)
    E, I = np.meshgrid(g, g)
    s = fast(E, I)
    assert np.diff(s, axis=0).min() > -0.01 and np.diff(s, axis=1).min() > -0.01
    assert float(fast(-0.95, -1.85)) < float(fast(-1.0, -1.85))  # one such dip


def test_saturation_is_at_the_edge(fast):
    assert fast(5.0, 0.3) == fast(2.0, 0.3)
    assert fast(-0.4, -9.0) == fast(-0.4, -2.0)
    np.testing.assert_array_equal(fuzzy.saturated([2.5, 0.1, 0.0], [0.0, -2.1, 2.0]), [True, True, False])


def test_centroid_saturates_below_the_universe_edge(fast):
    # the edge term is a half triangle inside the universe: its centroid is not 0.6
    assert 0.5 < float(fast(2.0, 2.0)) < 0.55


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_inputs_are_errors(fast, bad):
    with pytest.raises(FloatingPointError):
        fast(bad, 0.0)
    with pytest.raises(FloatingPointError):
        fuzzy.SkfuzzySurface()(0.0, bad)


def test_skfuzzy_warning_is_filtered_narrowly():
    """Our filter hides skfuzzy's numpy-2.4 DeprecationWarning and nothing else."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fuzzy.quiet_skfuzzy()
        fuzzy.SkfuzzySurface()(0.3, -0.2)
        warnings.warn_explicit("Passing more than 2 positional arguments to np.maximum", DeprecationWarning,
                               "elsewhere.py", 1, module="elsewhere")
        warnings.warn("another deprecation", DeprecationWarning)
    messages = [str(w.message) for w in caught]
    assert "another deprecation" in messages
    assert any(m.startswith("Passing more than 2") for m in messages)  # from another module: kept
    assert not any(w.filename.endswith("controlsystem.py") for w in caught)
    # from skfuzzy itself, another message or another category is kept too
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fuzzy.quiet_skfuzzy()
        warnings.warn_explicit("a different deprecation", DeprecationWarning, "controlsystem.py", 1,
                               module="skfuzzy.control.controlsystem")
        warnings.warn_explicit("Passing more than 2 positional arguments to np.maximum", UserWarning,
                               "controlsystem.py", 1, module="skfuzzy.control.controlsystem")
    assert [type(w.message) for w in caught] == [DeprecationWarning, UserWarning]


def test_make_surface_picks_the_backend():
    assert isinstance(fuzzy.make_surface(), fuzzy.FastSurface)
    assert isinstance(fuzzy.make_surface("fast", 21), fuzzy.FastSurface)
    assert isinstance(fuzzy.make_surface("skfuzzy", 21), fuzzy.SkfuzzySurface)
    assert fuzzy.make_surface().rule_masks.dtype == bool and fuzzy.make_surface().rule_masks.sum() == 49
    with pytest.raises(ValueError, match="fuzzy backend must be 'fast' or 'skfuzzy', got 'numpy'"):
        fuzzy.make_surface("numpy")
