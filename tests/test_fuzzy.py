"""Tests for the 7x7 fuzzy damping controller (Sect. 4.1, Eqs. 13-19)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from avic_drake.control.fuzzy import (
    LABELS,
    FuzzyConfigError,
    FuzzyDampingInference,
    FuzzyParams,
    default_rule_file,
    load_rule_table,
    membership,
)

X_E, X_EC, Y_B = 5.0, 50.0, 380.0
K_B = Y_B / 3.0


def designed_rule_table() -> np.ndarray:
    """Regenerate the rule table from the design formula documented in fuzzy_rules.yaml."""
    base = {0: 1, 1: -3, 2: -3, 3: -3}
    table = np.zeros((7, 7), dtype=int)
    for r, E in enumerate(range(-3, 4)):
        for c, C in enumerate(range(-3, 4)):
            a = abs(C) if E == 0 else -int(np.sign(E)) * C
            table[r, c] = min(max(base[abs(E)] + a, -3), 3)
    return table


@pytest.fixture(scope="module")
def wavg() -> FuzzyDampingInference:
    return FuzzyDampingInference(FuzzyParams(error_range=X_E, rate_range=X_EC, output_range=Y_B))


@pytest.fixture(scope="module")
def centroid() -> FuzzyDampingInference:
    return FuzzyDampingInference(
        FuzzyParams(error_range=X_E, rate_range=X_EC, output_range=Y_B, defuzzification="centroid")
    )


# --- membership (Fig. 6) ---------------------------------------------------------------


def test_membership_hand_values() -> None:
    np.testing.assert_allclose(membership(0.25), [0, 0, 0, 0.75, 0.25, 0, 0])
    np.testing.assert_allclose(membership(-7.0), [1, 0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(membership(3.0), [0, 0, 0, 0, 0, 0, 1])
    np.testing.assert_allclose(membership(10.0), [0, 0, 0, 0, 0, 0, 1])
    np.testing.assert_allclose(membership(-1.6), [0, 0.6, 0.4, 0, 0, 0, 0])
    for j in range(7):
        expected = np.zeros(7)
        expected[j] = 1.0
        np.testing.assert_array_equal(membership(j - 3), expected)
    assert membership(0.0).shape == (7,)


def test_membership_partition_of_unity() -> None:
    for z in np.linspace(-3.0, 3.0, 1201):
        mu = membership(z)
        assert mu.sum() == pytest.approx(1.0, abs=1e-12)
        assert np.count_nonzero(mu) <= 2
        assert np.all(mu >= 0.0)


# --- quantisation and scaling (Eqs. 13, 18, 19) ----------------------------------------


def test_quantise_eq13(wavg: FuzzyDampingInference) -> None:
    assert wavg.K_e == pytest.approx(3.0 / 5.0)
    assert wavg.K_ec == pytest.approx(3.0 / 50.0)
    assert wavg.K_b == pytest.approx(380.0 / 3.0)
    assert wavg.quantise(2.5, 0.0) == pytest.approx((1.5, 0.0))
    assert wavg.quantise(-2.5, 25.0) == pytest.approx((-1.5, 1.5))
    # Saturation beyond the basic domains X_e, X_ec.
    assert wavg.quantise(5.0, -50.0) == pytest.approx((3.0, -3.0))
    assert wavg.quantise(12.0, -400.0) == pytest.approx((3.0, -3.0))
    assert wavg.quantise(-7.5, 1e9) == pytest.approx((-3.0, 3.0))
    assert wavg(12.0, 0.0) == wavg(5.0, 0.0)


def test_scaling_eq19(wavg: FuzzyDampingInference) -> None:
    # e_f = 0, ec_f = 0 fires only ZO x ZO -> clamp(base(0) + |0|) = +1 = PS (peak 1):
    # Δb = K_b * 1 = Y_b / 3.
    assert wavg(0.0, 0.0) == pytest.approx(Y_B / 3.0)
    p = FuzzyParams(output_range=90.0)
    # Δb = (90 / 3) * 1 = 30.
    assert FuzzyDampingInference(p)(0.0, 0.0) == pytest.approx(30.0)
    # |E| >= 1 and a = -sign(E) C <= 0 fire only rules clamp(-3 + a) = NB (peak -3), so the
    # output sits on the -Y_b plateau: e_f = X_e / 3 = 5/3 N (E = 1), ec_f = 0 or 20 N/s
    # (C = 1.2, diverging), and e_f = -4 N (E = -2.4) with ec_f = -50 N/s (C = -3).
    for e_f, ec_f in ((X_E / 3.0, 0.0), (X_E / 3.0, 20.0), (-4.0, -50.0)):
        assert wavg(e_f, ec_f) == pytest.approx(-Y_B, rel=1e-12)


def test_default_params() -> None:
    # Defaults X_e = 2 N, X_ec = 2000 N/s, Y_b = 380 N s/m:
    # K_e = 3 / 2 = 1.5 1/N, K_ec = 3 / 2000 = 1.5e-3 s/N, K_b = 380 / 3 N s/m.
    ctl = FuzzyDampingInference(FuzzyParams())
    assert ctl.K_e == pytest.approx(1.5)
    assert ctl.K_ec == pytest.approx(1.5e-3)
    assert ctl.K_b == pytest.approx(380.0 / 3.0)
    # e_f = 0.5 N, ec_f = -1000 N/s -> (E, C) = (0.75, -1.5); e_f = 3 N saturates to E = 3.
    assert ctl.quantise(0.5, -1000.0) == pytest.approx((0.75, -1.5))
    assert ctl.quantise(3.0, 4000.0) == pytest.approx((3.0, 3.0))


# --- weighted average (Eq. 17) ---------------------------------------------------------


def test_shipped_rule_table_matches_design() -> None:
    table = load_rule_table()
    assert table.shape == (7, 7)
    np.testing.assert_array_equal(table, designed_rule_table())
    np.testing.assert_array_equal(table, table[::-1, ::-1])  # point symmetry
    np.testing.assert_array_equal(load_rule_table(default_rule_file()), table)


def test_weighted_average_on_grid_nodes(wavg: FuzzyDampingInference) -> None:
    table = load_rule_table()
    for r in range(7):
        for c in range(7):
            e_f = (r - 3) * X_E / 3.0
            ec_f = (c - 3) * X_EC / 3.0
            assert wavg(e_f, ec_f) == pytest.approx(table[r, c] * K_B, abs=1e-9)
            assert wavg.normalised(r - 3, c - 3) == table[r, c]


def test_weighted_average_midway_by_hand(wavg: FuzzyDampingInference) -> None:
    # E = -1.25: NM 0.25, NS 0.75.  C = 0.4: ZO 0.6, PS 0.4.
    # Rules (base(2) = base(1) = -3, a = -sign(E) C = +C):
    #   NM/ZO -> clamp(-3 + 0) = NB (-3), NM/PS -> clamp(-3 + 1) = NM (-2),
    #   NS/ZO -> NB (-3),                 NS/PS -> NM (-2).
    # Strengths (min): 0.25, 0.25, 0.6, 0.4 (sum 1.5)
    #   -> Δb* = (-0.75 - 0.5 - 1.8 - 0.8) / 1.5 = -3.85 / 1.5 = -77/30.
    assert wavg.normalised(-1.25, 0.4) == pytest.approx(-77.0 / 30.0, abs=1e-12)
    e_f, ec_f = -1.25 * X_E / 3.0, 0.4 * X_EC / 3.0
    assert wavg(e_f, ec_f) == pytest.approx(-77.0 / 30.0 * K_B, abs=1e-9)
    # E = 0.5, C = 0.5: four rules at 0.5:
    #   ZO/ZO -> 1 + 0 = PS (1), ZO/PS -> 1 + 1 = PM (2),
    #   PS/ZO -> -3 - 0 = NB (-3), PS/PS -> clamp(-3 - 1) = NB (-3)
    #   -> (1 + 2 - 3 - 3) / 4 = -3/4.
    assert wavg.normalised(0.5, 0.5) == pytest.approx(-0.75, abs=1e-12)
    # E = -0.3: NS 0.3, ZO 0.7.  C = 1.6: PS 0.4, PM 0.6.
    #   NS/PS -> -3 + 1 = NM (-2), NS/PM -> -3 + 2 = NS (-1),
    #   ZO/PS -> 1 + 1 = PM (2),   ZO/PM -> 1 + 2 = PB (3).
    # Strengths: 0.3, 0.3, 0.4, 0.6 (sum 1.6)
    #   -> Δb* = (-0.6 - 0.3 + 0.8 + 1.8) / 1.6 = 1.7 / 1.6 = 17/16.
    assert wavg.normalised(-0.3, 1.6) == pytest.approx(17.0 / 16.0, abs=1e-12)


def test_surface_matches_scalar_calls(
    wavg: FuzzyDampingInference, centroid: FuzzyDampingInference
) -> None:
    e, ec = np.meshgrid(np.linspace(-7.0, 7.0, 29), np.linspace(-70.0, 70.0, 23))
    for ctl in (wavg, centroid):
        s = ctl.surface(e, ec)
        assert s.shape == e.shape
        ref = np.array(
            [[ctl(a, b) for a, b in zip(ra, rb, strict=True)] for ra, rb in zip(e, ec, strict=True)]
        )
        np.testing.assert_allclose(s, ref, rtol=0, atol=1e-9)


def test_nan_input_raises(wavg: FuzzyDampingInference) -> None:
    with pytest.raises(ValueError, match="NaN"):
        wavg(float("nan"), 0.0)
    with pytest.raises(ValueError, match="NaN"):
        wavg.surface(np.array([0.0, np.nan]), np.zeros(2))


# --- behaviour --------------------------------------------------------------------------


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_damping_rises_as_error_shrinks(wavg, centroid, sign: float) -> None:
    errors = sign * np.linspace(X_E, 0.0, 301)  # |e_f| decreasing from X_e to 0
    # Steps that START inside the ZO label's support (|E| < 1). Masking on the step's end
    # instead would include the step 1.0167 -> 1.0 (in E), which is flat (both on the NB
    # plateau) yet can pass |e_f| < X_e / 3 after rounding of the linspace point.
    near = np.abs(errors[:-1]) < X_E / 3.0
    assert np.count_nonzero(near) >= 99  # the 100 steps of |E| in (0, 1)
    plateau = np.abs(errors) >= X_E / 3.0  # |E| >= 1: every fired rule is NB
    for ctl in (wavg, centroid):
        db = np.array([ctl(e, 0.0) for e in errors])
        assert np.all(np.diff(db)[near] > 0.0), ctl.params.defuzzification
        assert db[-1] - db[0] > Y_B / 3.0  # low at |e_f| = X_e, clearly higher at 0
    # Weighted average: flat -Y_b on the plateau, so non-decreasing everywhere and the rise
    # is all inside |E| < 1 (">=": the |E| = 1 point may round to either side).
    db = np.array([wavg(e, 0.0) for e in errors])
    assert np.all(np.diff(db) >= -1e-9)
    assert np.all(db[plateau] == pytest.approx(-Y_B, rel=1e-12))
    assert db[~plateau].min() >= db[plateau].max() - 1e-9
    # Centroid: on the plateau only NB fires, with strength h = max over the two fired
    # rows = max(t, 1 - t) in [0.5, 1], so the aggregate is the NB shoulder (half triangle
    # on [-3, -2]) clipped at h and the output ripples between label peaks (h = 1:
    # centroid -3 + 1/3 = -8/3) and midpoints (h = 0.5: rectangle 0.5 x 0.5 at -2.75 plus
    # triangle 0.125 at -2.5 + 0.5/3 -> (-0.6875 - 0.125 * 7/3) / 0.375 = -47/18). Not
    # monotone there (max aggregation), but bounded by hand to [-8/3, -47/18] K_b.
    db = np.array([centroid(e, 0.0) for e in errors[plateau]])
    tol = (6.0 / 600) ** 2 * K_B  # trapezoid discretisation, h^2 (see the skfuzzy test)
    assert db.min() >= -8.0 / 3.0 * K_B - tol
    assert db.max() <= -47.0 / 18.0 * K_B + tol
    assert db.max() - db.min() > 0.9 * (8.0 / 3.0 - 47.0 / 18.0) * K_B  # ripple is reached
    # By hand (C = 0): |E| >= 1 fires only NB (-3); |E| < 1 fires ZO -> PS (+1) with
    # 1 - |E| and PS/NS -> NB with |E|, so wavg gives Δb* = 1 - 4|E|: -3 at |e_f| = X_e,
    # -1 at |E| = 0.5 (e_f = 2.5/3 N), +1 at 0.
    assert wavg(sign * X_E, 0.0) == pytest.approx(-Y_B, rel=1e-12)
    assert wavg(sign * 0.5 * X_E / 3.0, 0.0) == pytest.approx(-K_B, rel=1e-12)
    assert wavg(0.0, 0.0) == pytest.approx(K_B, rel=1e-12)


def test_converging_rate_gives_more_damping(wavg, centroid) -> None:
    # For E != 0 every row has base -3, so rule(E, C) = clamp(-3 - sign(E) C): the
    # converging side (sign(C) = -sign(E)) gives -3 + |C| in NB..ZO, the diverging side is
    # saturated at NB. The ZO row (fires for |E| < 1) is 1 + |C|, symmetric in C.
    # Weighted average: mirrored C memberships give identical ZO-row terms, and each
    # nonzero-row term gains |C_label| > 0, so converging > diverging for all E, C != 0.
    # Centroid: only where the symmetric ZO row does not fire, |E| >= 1 (|e_f| >= X_e/3).
    # For |E| < 1 the max aggregation absorbs the diverging side's second NB rule while the
    # converging side adds an NM..ZO area below the (positive) centroid of the ZO row's
    # PS..PB consequents, and the NB shoulder has only half a triangle's area, so the
    # centroid can come out LOWER when converging (e.g. e_f = 0.3 N, |ec_f| = 2 N/s).
    # For |E| >= 1 the diverging side is the NB shoulder alone (centroid in
    # [-8/3, -5/2]), the converging side NB clipped no higher plus labels peaking above -3.
    for ctl, mags in (
        (wavg, (0.3, 1.0, 1.7, 2.5, 3.0, 5.0, 7.0)),  # |e_f| [N], beyond X_e too
        (centroid, (1.7, 2.0, 2.5, 3.0, 4.2, 5.0, 7.0)),  # |e_f| >= X_e / 3 = 5/3 N
    ):
        for mag in mags:
            for rate in (2.0, 10.0, 25.0, 40.0, 50.0):  # |ec_f| [N/s]
                for s in (1.0, -1.0):
                    e = s * mag
                    converging = ctl(e, -s * rate)  # d|e_f|/dt < 0
                    diverging = ctl(e, s * rate)
                    assert converging > diverging, (ctl.params.defuzzification, e, rate)
    # By hand, wavg at e_f = 0.3 N, ec_f = -/+2 N/s: E = 0.18 (ZO 0.82, PS 0.18).
    # Converging C = -0.12 (NS 0.12, ZO 0.88): ZO/NS -> PM (2) @ 0.12, ZO/ZO -> PS (1)
    #   @ 0.82, PS/NS -> -3 + 1 = NM (-2) @ 0.12, PS/ZO -> NB (-3) @ 0.18
    #   -> (0.24 + 0.82 - 0.24 - 0.54) / 1.24 = 0.28 / 1.24 = 7/31.
    # Diverging C = +0.12 (ZO 0.88, PS 0.12): ZO/ZO -> PS @ 0.82, ZO/PS -> PM @ 0.12,
    #   PS/ZO -> NB @ 0.18, PS/PS -> NB @ 0.12 -> (0.82 + 0.24 - 0.54 - 0.36) / 1.24 = 4/31.
    assert wavg(0.3, -2.0) == pytest.approx(7.0 / 31.0 * K_B, rel=1e-12)
    assert wavg(0.3, 2.0) == pytest.approx(4.0 / 31.0 * K_B, rel=1e-12)
    # At E = 0 there is no direction: the ZO row 1 + |C| is symmetric in C.
    for ctl in (wavg, centroid):
        for rate in (2.0, 25.0, 50.0):
            assert ctl(0.0, -rate) == pytest.approx(ctl(0.0, rate), rel=1e-12)


def test_point_symmetry_and_bounds(wavg, centroid) -> None:
    rng = np.random.default_rng(7)
    pts = rng.uniform([-2 * X_E, -2 * X_EC], [2 * X_E, 2 * X_EC], size=(500, 2))
    for ctl in (wavg, centroid):
        for e, ec in pts:
            db = ctl(e, ec)
            assert isinstance(db, float)
            assert db == pytest.approx(ctl(-e, -ec), rel=1e-12, abs=1e-9)
            # The new table saturates at NB over the whole |E| >= 1, a <= 0 region, where
            # Δb = K_b * (-3) = (Y_b / 3) * (-3) can round one ulp past -Y_b: allow 1e-9.
            assert -Y_B - 1e-9 <= db <= Y_B + 1e-9


# --- centroid option against scikit-fuzzy ------------------------------------------------

# Output universe step h = 6 / (n - 1). skfuzzy inserts the clip corners of every
# consequent into its universe and integrates the piecewise-linear result exactly; ours
# uses the trapezoid rule on the fixed grid. The difference is pure discretisation and
# scales with h^2: a corner inside a cell costs <= h^2/8 of area, and the trapezoid
# moment error of a piecewise-linear mu telescopes to <= h^2/6, so with <= 8 corners and
# an aggregated area >= 0.375 the worst case is ~16 h^2. Over 20 000 random points the
# observed maximum is 2.56 h^2 at n = 301, 601 and 1201 (constant ratio => h^2 error, not
# a logic error). The test uses 4 h^2 (4e-4 in Δb* at n = 601, i.e. 0.05 N s/m in Δb).
SKFUZZY_TOL_H2 = 4.0


def _skfuzzy_system(n: int):
    pytest.importorskip("skfuzzy")
    from avic_drake.benchmarking import skfuzzy_reference_system

    return skfuzzy_reference_system(n)  # the SAME rule file as the package's


@pytest.fixture(scope="module", params=[301, 601], ids=lambda n: f"n{n}")
def skfuzzy_case(request):
    n = request.param
    return n, _skfuzzy_system(n)


@pytest.mark.filterwarnings("ignore:Passing more than 2 positional arguments:DeprecationWarning")
def test_centroid_matches_skfuzzy(skfuzzy_case) -> None:
    from skfuzzy import control as ctrl

    n, system = skfuzzy_case
    ours = FuzzyDampingInference(FuzzyParams(defuzzification="centroid", centroid_resolution=n))
    pts = np.random.default_rng(2024).uniform(-3.0, 3.0, size=(1000, 2))
    sim = ctrl.ControlSystemSimulation(system, cache=False)
    sim.input["E"] = pts[:, 0]  # array inputs: one compute() for all points
    sim.input["C"] = pts[:, 1]
    sim.compute()
    ref = np.asarray(sim.output["B"])
    got = np.array([ours.normalised(E, C) for E, C in pts])
    h = 6.0 / (n - 1)
    err = np.abs(got - ref)
    assert err.max() <= SKFUZZY_TOL_H2 * h**2, (err.max(), pts[err.argmax()])


def test_centroid_hand_values(centroid: FuzzyDampingInference) -> None:
    h = 6.0 / 600
    # Only ZO x ZO -> clamp(1 + 0) = PS fires with strength 1: full triangle on [0, 2],
    # centroid 1 (exact: the grid is symmetric about 1).
    assert centroid.normalised(0.0, 0.0) == pytest.approx(1.0, abs=1e-12)
    # Only PB x ZO -> clamp(-3 - 0) = NB: half triangle on [-3, -2], centroid -3 + 1/3
    # (trapezoid: +h^2/3).
    assert centroid.normalised(3.0, 0.0) == pytest.approx(-8.0 / 3.0, abs=h**2 / 2)
    # Only ZO x PB -> clamp(1 + 3) = PB: half triangle on [2, 3], centroid 3 - 1/3.
    assert centroid.normalised(0.0, 3.0) == pytest.approx(8.0 / 3.0, abs=h**2 / 2)
    # Only PB x NB -> clamp(-3 + 3) = ZO: full triangle on [-1, 1], centroid 0 (exact).
    assert centroid.normalised(3.0, -3.0) == pytest.approx(0.0, abs=1e-12)


# --- bad input ---------------------------------------------------------------------------


def _default_doc() -> dict:
    return yaml.safe_load(default_rule_file().read_text())


def _write(tmp_path, doc) -> str:
    path = tmp_path / "rules.yaml"
    path.write_text(yaml.safe_dump(doc))
    return str(path)


def test_rule_file_six_rows(tmp_path) -> None:
    doc = _default_doc()
    doc["rules"] = doc["rules"][:6]
    path = _write(tmp_path, doc)
    with pytest.raises(FuzzyConfigError, match=r"rules\.yaml.*list of 7 rows.*got 6"):
        load_rule_table(path)
    with pytest.raises(FuzzyConfigError, match="list of 7 rows"):
        FuzzyDampingInference(FuzzyParams(rule_file=path))


def test_rule_file_short_row(tmp_path) -> None:
    doc = _default_doc()
    doc["rules"][2] = doc["rules"][2][:6]
    with pytest.raises(FuzzyConfigError, match=r"row 3 \(e_f NS\) must have 7 entries.*got 6"):
        load_rule_table(_write(tmp_path, doc))


def test_rule_file_unknown_label(tmp_path) -> None:
    doc = _default_doc()
    doc["rules"][5][1] = "XX"
    with pytest.raises(
        FuzzyConfigError,
        match=r"unknown label 'XX' in rules row 6 \(e_f PM\), column 2 \(ec_f NM\)",
    ):
        load_rule_table(_write(tmp_path, doc))


def test_rule_file_missing(tmp_path) -> None:
    path = tmp_path / "nope.yaml"
    with pytest.raises(FuzzyConfigError, match=r"nope\.yaml.*not found"):
        load_rule_table(path)
    with pytest.raises(FuzzyConfigError, match="not found"):
        FuzzyDampingInference(FuzzyParams(rule_file=str(path)))


def test_rule_file_structure_errors(tmp_path) -> None:
    path = tmp_path / "list.yaml"
    path.write_text("- [NB, NB]\n")
    with pytest.raises(FuzzyConfigError, match="expected a mapping"):
        load_rule_table(path)
    doc = _default_doc()
    del doc["rules"]
    with pytest.raises(FuzzyConfigError, match="missing key 'rules'"):
        load_rule_table(_write(tmp_path, doc))
    doc = _default_doc()
    doc["rate_labels"] = list(reversed(LABELS))
    with pytest.raises(FuzzyConfigError, match="rate_labels must be exactly"):
        load_rule_table(_write(tmp_path, doc))


@pytest.mark.parametrize(
    ("field", "symbol", "value"),
    [
        ("error_range", "X_e", -1.0),
        ("error_range", "X_e", 0.0),
        ("rate_range", "X_ec", 0.0),
        ("rate_range", "X_ec", -3.0),
        ("output_range", "Y_b", -380.0),
    ],
)
def test_non_positive_ranges(field: str, symbol: str, value: float) -> None:
    params = FuzzyParams(**{field: value})
    msg = rf"fuzzy\.{field} \({symbol}\) must be > 0, got {value!r}"
    with pytest.raises(FuzzyConfigError, match=msg):
        params.validate()
    with pytest.raises(FuzzyConfigError, match=msg):
        FuzzyDampingInference(params)


def test_other_bad_params() -> None:
    with pytest.raises(FuzzyConfigError, match=r"fuzzy\.defuzzification must be one of.*'mean'"):
        FuzzyParams(defuzzification="mean").validate()
    with pytest.raises(FuzzyConfigError, match=r"fuzzy\.error_range \(X_e\) must be finite"):
        FuzzyParams(error_range=float("inf")).validate()
    with pytest.raises(
        FuzzyConfigError, match=r"fuzzy\.centroid_resolution.*in \[101, 10001\].*got 50"
    ):
        FuzzyParams(centroid_resolution=50).validate()
    with pytest.raises(FuzzyConfigError, match=r"shape \(7, 7\)"):
        FuzzyDampingInference(FuzzyParams(), rules=np.zeros((6, 7), dtype=int))
    with pytest.raises(FuzzyConfigError, match=r"-3\.\.3"):
        FuzzyDampingInference(FuzzyParams(), rules=np.full((7, 7), 4))


def test_explicit_rules_and_custom_file(tmp_path) -> None:
    table = designed_rule_table()
    a = FuzzyDampingInference(FuzzyParams(), rules=table)
    path = _write(tmp_path, _default_doc())
    b = FuzzyDampingInference(FuzzyParams(rule_file=path))
    for e, ec in [(0.7, -3.0), (-4.2, 20.0), (1.9, 33.0)]:
        assert a(e, ec) == b(e, ec)
    with pytest.raises(ValueError):
        a.rules[0, 0] = 1  # read-only


def test_rule_file_edited_between_loads_is_seen(tmp_path) -> None:
    """The parse is cached per file text, so an edit (same size, same second) is read."""
    doc = _default_doc()
    path = _write(tmp_path, doc)
    first = load_rule_table(path)
    first[0, 0] = 99  # the caller's copy: the next load is not affected
    np.testing.assert_array_equal(load_rule_table(path), load_rule_table())
    row = doc["rules"][0]
    row[0], row[-1] = row[-1], row[0]  # NB and ZO: two labels of the same length
    assert row[0] != row[-1]
    _write(tmp_path, doc)
    edited, default = load_rule_table(path), load_rule_table()
    assert edited[0, 0] == default[0, -1] != default[0, 0] == edited[0, -1]
    doc["rules"][0][0] = "XX"
    _write(tmp_path, doc)
    for _ in range(2):  # an error every time, never a cached table
        with pytest.raises(FuzzyConfigError, match="unknown label 'XX'"):
            load_rule_table(path)
