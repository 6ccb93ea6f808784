"""Sheet model: presets, accuracy against 50-digit mpmath, properties, bad input, fit."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import mp_sheet as ref
from firmware_model.kirigami import (SHEETS, DEFAULT_SHEET, FitError, Sheet, SheetDomainError,
                                     fit_stiffness, loocv_mae)

E = SHEETS["E"]
TOL = 1e-12


def hard_pulls(sheet: Sheet) -> list[float]:
    top = sheet.dx_max
    return [0.0, 1e-15, 1e-9, 1e-6, 1e-3, 0.25 * top, 0.5 * top, 0.9 * top, top - 1e-9,
            top - 1e-12, math.nextafter(top, 0.0)]


def test_presets_match_table_one():
    assert set(SHEETS) == {"A", "B", "C", "D", "E"}
    assert DEFAULT_SHEET is E
    assert (E.kx, E.ky, E.lx0, E.ly0, E.ribbon_width) == (171.78, 9.25, 17.8e-3, 26.7e-3, 1e-3)
    assert SHEETS["A"].lx0 == SHEETS["A"].ly0 == 47e-3
    assert SHEETS["C"].material == "TPU"
    with pytest.raises(AttributeError):
        E.kx = 1.0  # frozen


def test_stroke_limit_is_where_rhombus_collapses():
    assert E.dx_max == pytest.approx(2 * math.hypot(8.9e-3, 13.35e-3) - 17.8e-3, rel=1e-15)
    assert E.width(0.0) == pytest.approx(E.ly0, rel=1e-16)  # the paper's typo would give ly0/2


@pytest.mark.parametrize("name", sorted(SHEETS))
@pytest.mark.parametrize("quantity", ["width", "depth", "force"])
def test_accuracy_against_mpmath(name, quantity):
    sheet = SHEETS[name]
    fn = getattr(ref, quantity)
    pulls = hard_pulls(sheet) + list(np.linspace(0, sheet.dx_max, 41)[1:-1])
    arr = getattr(sheet, quantity)(np.array(pulls))
    for dx, a in zip(pulls, arr):
        s = getattr(sheet, quantity)(dx)
        assert isinstance(s, float) and math.isfinite(s)
        bound = TOL + ref.conditioning_bound(fn, sheet, dx)
        assert ref.rel_error(s, fn(sheet, dx)) <= bound, (dx, s)
        assert ref.rel_error(float(a), fn(sheet, dx)) <= bound, (dx, a)


@pytest.mark.parametrize("name", sorted(SHEETS))
def test_inverse_against_mpmath(name):
    sheet = SHEETS[name]
    top = sheet.depth_max
    depths = [0.0, 1e-15, 1e-9, 1e-6, 0.1 * top, 0.5 * top, 0.9 * top, 0.999 * top,
              top * (1 - 1e-9)]
    for z in depths:
        got = sheet.dx_for_depth(z)
        want = ref.dx_for_depth(sheet, z)
        assert ref.rel_error(got, want) <= TOL, z
    # just under ly0/2 the pull rounds onto the stroke limit: the largest valid float comes back
    near = math.nextafter(top, 0.0)
    assert sheet.dx_for_depth(near) == math.nextafter(sheet.dx_max, 0.0)


def test_no_warning_no_nan_on_hard_cases_in_one_array():
    pulls = np.array(hard_pulls(E))
    g = E.geometry(pulls)
    for field in g:
        assert np.all(np.isfinite(field))
    assert g.lz[0] == 0.0 and g.force[0] == 0.0 and g.dy[0] == 0.0
    z = np.array([0.0, 1e-300, 1e-15, 0.5 * E.depth_max, math.nextafter(E.depth_max, 0)])
    assert np.all(np.isfinite(E.dx_for_depth(z)))


pull = st.floats(0.0, 1.0).map(lambda f: f * math.nextafter(E.dx_max, 0.0))
pair = st.tuples(pull, pull).filter(lambda p: p[0] != p[1]).map(sorted)


@settings(max_examples=300, deadline=None)
@given(pair)
def test_depth_and_force_rise_strictly(p):
    a, b = p
    assert E.force(a) < E.force(b)
    # depth is flat to rounding at the very top of the stroke; strictness where resolvable
    if E.depth(b) < E.depth_max * (1 - 1e-12):
        assert E.depth(a) < E.depth(b)
    else:
        assert E.depth(a) <= E.depth(b)


@settings(max_examples=300, deadline=None)
@given(st.floats(0.0, 1.0, exclude_max=True).map(lambda f: f * E.depth_max))
def test_depth_of_inverse_is_identity(z):
    dx = E.dx_for_depth(z)
    back = E.depth(dx)
    # forward error allowed by 16 ulps of backward error in dx
    nudged = [max(0.0, dx - 16 * math.ulp(dx)), min(dx + 16 * math.ulp(dx), E.dx_max * (1 - 1e-16))]
    slack = max(abs(E.depth(d) - back) for d in nudged)
    assert abs(back - z) <= TOL * z + slack
    assert back < E.depth_max


@settings(max_examples=200, deadline=None)
@given(pull, st.integers(1, 40))
def test_ribbon_depth_proportional_to_rest_length(dx, count):
    depths = E.ribbon_depths(dx, count=count)
    s = E.ribbon_positions(count=count)
    rest = E.ly0 * np.sqrt(1 - s * s)
    lz = E.depth(dx)
    np.testing.assert_allclose(depths, lz * rest / E.ly0, rtol=1e-15, atol=0)
    if lz > 0:  # the central ribbon (two, for an even count) is the deepest
        assert depths.max() == depths[(count - 1) // 2] == depths[count // 2]


@settings(max_examples=200, deadline=None)
@given(st.lists(pull, min_size=1, max_size=20))
def test_scalar_and_array_paths_agree_within_one_ulp(pulls):
    arr = np.array(pulls)
    for q in ("width", "depth", "force"):
        got = getattr(E, q)(arr)
        for dx, a in zip(pulls, got):
            s = getattr(E, q)(dx)
            assert abs(s - a) <= math.ulp(max(abs(s), 1e-300)), (q, dx)  # in practice: bit for bit


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.0, 1.0, exclude_max=True).map(lambda f: f * E.depth_max),
                min_size=1, max_size=20))
def test_inverse_scalar_and_array_paths_agree_within_one_ulp(depths):
    got = E.dx_for_depth(np.array(depths))
    for z, a in zip(depths, got):
        s = E.dx_for_depth(z)
        assert abs(s - a) <= math.ulp(max(abs(s), 1e-300)), z


@pytest.mark.parametrize("bad", [-1e-12, E.dx_max, E.dx_max * 2, math.nan, math.inf, -math.inf])
def test_bad_pull_names_range(bad):
    for fn in (E.width, E.depth, E.force):
        with pytest.raises(SheetDomainError, match=r"valid range \[0\.0, 0\.0142"):
            fn(bad)
        with pytest.raises(ValueError):
            fn(np.array([0.001, bad]))


@pytest.mark.parametrize("bad", [-1e-9, E.depth_max, 1.0, math.nan, math.inf])
def test_bad_depth_names_range(bad):
    with pytest.raises(SheetDomainError, match=r"depth \[m\].*valid range \[0\.0, 0\.01335\)"):
        E.dx_for_depth(bad)


def test_wrong_types_are_rejected():
    for bad in ("1", None, True, 1j):
        with pytest.raises(SheetDomainError, match="real number"):
            E.depth(bad)


def test_force_inverse_round_trip():
    forces = np.array([0.0, 1e-9, 0.1, 1.0, 3.0, 5.0, 100.0])
    dx = E.dx_for_force(forces)
    np.testing.assert_allclose(E.force(dx[:-1]), forces[:-1], rtol=1e-12, atol=1e-15)
    # 100 N sits 0.1 um from collapse, where one ulp of dx moves the force by ~1e-12
    assert E.force(float(dx[-1])) == pytest.approx(100.0, rel=1e-10)
    assert E.dx_for_force(1.0) == pytest.approx(float(dx[3]), rel=1e-14)
    with pytest.raises(SheetDomainError):
        E.dx_for_force(-0.1)


@pytest.mark.parametrize("name", sorted(SHEETS))
def test_fit_recovers_table_constants_noise_free(name):
    sheet = SHEETS[name]
    dx = np.arange(2.5e-3, 0.85 * sheet.dx_max, 2.5e-3)
    kx, ky = fit_stiffness(sheet, dx, sheet.force(dx))
    assert kx == pytest.approx(sheet.kx, rel=1e-9)
    assert ky == pytest.approx(sheet.ky, rel=1e-9)
    assert loocv_mae(sheet, dx, sheet.force(dx)) < 1e-9


@pytest.mark.parametrize("name", sorted(SHEETS))
def test_fit_with_load_cell_noise_within_a_few_percent(name):
    sheet = SHEETS[name]
    # ky is identified only where its term is large against 0.05 N, i.e. deep in the stroke;
    # to 0.9 dx_max its 1-sigma error on sheet E is 9 %, to 0.98 dx_max 2.5 % (see the note).
    rng = np.random.default_rng(7)
    dx = np.repeat(np.linspace(0.1, 0.98, 12) * sheet.dx_max, 3)
    f = sheet.force(dx) + rng.normal(0, 0.05, dx.size)
    kx, ky = fit_stiffness(sheet, dx, f)
    assert kx == pytest.approx(sheet.kx, rel=0.05)
    assert ky == pytest.approx(sheet.ky, rel=0.06)
    assert 0.02 < loocv_mae(sheet, dx, f) < 0.1


@pytest.mark.parametrize("dx, f, match", [
    ([1e-3, 2e-3], [0.1, 0.2], "at least 3"),
    ([0.0, 0.0, 0.0], [0.0, 0.1, 0.0], "every dx is 0"),
    ([1e-3, 2e-3, 3e-3], [0.1, 0.2], "equal length"),
    ([1e-3, 1e-3, 1e-3], [0.1, 0.1, 0.1], "separate kx from ky"),
    ([1e-3, 2e-3, -1e-3], [0.1, 0.2, 0.3], "valid range"),
    ([1e-3, 2e-3, 3e-3], [0.1, math.nan, 0.3], "finite"),
])
def test_degenerate_fit_data_raise(dx, f, match):
    with pytest.raises(FitError if "range" not in match else SheetDomainError, match=match):
        fit_stiffness(E, dx, f)


def test_loocv_rejects_point_that_alone_sets_the_fit():
    with pytest.raises(FitError, match="alone determines"):
        loocv_mae(E, [0.0, 0.0, 5e-3, 6e-3], [0.0, 0.0, 1.0, 1.2])
