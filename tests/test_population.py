"""Population studies: per-speed readings (any stable attractor, run-up), exceedance with
SciPy's confidence interval, quantile curves, sensitivities and the exports, against closed
forms, an independent sweep and the recomputed response of each sample."""
import csv
import dataclasses

import numpy as np
import pytest
import scipy.stats

import hypoidlib as hl
from hypoidlib.analysis.readings import speed_readings

SEED = hl.presets.seed_model()
GP = hl.presets.seed_hypoid()
# In permanent contact with constant stiffness the pair is linear: the DTE is linear in the
# TE amplitude e, u_pp = 2 ε Ω² |H(Ω)|, |H| = 1/√((1 − Ω²)² + (2ζΩ)²), and the dynamic mesh
# force peaks at F + ε Ω² |H| √(1 + (2ζΩ)²).  200 N·m (F ≈ 5) keeps contact for ε ≤ 0.3.
LINEAR = dataclasses.replace(hl.presets.seed_hypoid(200.0), stiffness_variation=[0.0])
TE = ("normal", 1.0e-6, 0.15e-6)


@pytest.fixture(scope="module")
def linear():
    return hl.tolerance_study(LINEAR, omega=(0.5, 1.6), samples=40, vary={"te": TE,
                              "backlash": ("uniform", 1.8e-5, 2.2e-5)}, seed=11,
                              progress=False, speeds=45)


def _closed_dte_um(study):
    w, z = study.omega, LINEAR.model().zeta
    H = 1.0 / np.sqrt((1 - w ** 2) ** 2 + (2 * z * w) ** 2)
    return 2e6 * study.values["te"][:, None] * w ** 2 * H


def test_linear_population_readings_are_the_closed_form(linear):
    assert not linear.failed and not linear.notes
    closed = _closed_dte_um(linear)
    for reading in ("any", "run-up"):  # one attractor per speed: both readings agree
        np.testing.assert_allclose(linear.reading("dte_pp_um", reading), closed, rtol=1e-8)
    w, z = linear.omega, LINEAR.model().zeta
    H = 1.0 / np.sqrt((1 - w ** 2) ** 2 + (2 * z * w) ** 2)
    # F = F_eq/(k b) and ε = e/b with each sample's half backlash b
    F = np.array([dataclasses.replace(LINEAR, backlash=2 * b).model().load
                  for b in linear.values["backlash"] / 2])[:, None]
    eps = linear.values["te"][:, None] / (linear.values["backlash"][:, None] / 2)
    dyn = (F + eps * w ** 2 * H * np.sqrt(1 + (2 * z * w) ** 2)) / F
    # the force is sampled on the integration grid: relative error ≤ π²/(2N²) ≈ 4e-4
    np.testing.assert_allclose(linear.reading("dynamic_factor"), dyn, rtol=4e-4)
    assert not linear.jump.any() and not linear.contact_loss.any()
    assert np.all(linear.probability("unbounded") == 0)


def test_exceedance_is_the_population_share_with_scipys_interval(linear):
    closed = _closed_dte_um(linear)
    target = 15.0
    ex = linear.exceedance(target_dte_um=target, confidence=0.9, limit=0.25)
    # the same fraction from the drawn TE amplitudes (the DTE is linear in e)
    far = np.all(np.abs(closed - target) > 1e-6 * target, axis=0)
    np.testing.assert_array_equal(ex.exceeding[far], (closed > target).sum(axis=0)[far])
    assert np.all(ex.known == len(linear))
    for j in (0, len(ex.rpm) // 2, len(ex.rpm) - 1):
        ci = scipy.stats.binomtest(int(ex.exceeding[j]), len(linear)).proportion_ci(
            0.9, method="wilson")
        assert (ex.low[j], ex.high[j]) == (ci.low, ci.high)
    np.testing.assert_array_equal(ex.over_limit, ex.rpm[ex.fraction > 0.25])
    # against the population it was drawn from: P(e > e*(Ω)) for e ~ N(1, 0.15) µm, within
    # the 99.99 % interval of 40 samples at every speed
    e_star = target / (closed[0] / linear.values["te"][0])
    p = scipy.stats.norm.sf(e_star, 1.0e-6, 0.15e-6)
    wide = linear.exceedance(target_dte_um=target, confidence=0.9999)
    assert np.all((p >= wide.low - 1e-12) & (p <= wide.high + 1e-12))


def test_quantile_curves_and_sensitivity_of_a_linear_population(linear):
    closed = _closed_dte_um(linear)
    qc = linear.quantile_curves((0.05, 0.5, 0.95))
    np.testing.assert_allclose(qc["dte_pp_um"], np.quantile(closed, (0.05, 0.5, 0.95),
                                                            axis=0), rtol=1e-8)
    sens = linear.sensitivity(bands=3)
    # the DTE is proportional to e and independent of the backlash (in permanent contact)
    np.testing.assert_allclose(sens.rho["te"], 1.0, atol=1e-12)
    assert np.all(np.abs(sens.rho["backlash"]) < 0.5)
    assert all(order[0] == "te" for order in sens.ranking)
    assert "te +1.00" in sens.table()


def test_runup_follows_an_up_sweep():
    # the seed model: hysteresis (folds 0.770/0.878), period doublings into the Hill band,
    # period-2 branches; an independent up-sweep settled 400 periods at each speed
    d = hl.response_diagram(SEED, (0.5, 2.5), max_period=2, search=False, progress=False)
    w = np.linspace(0.5, 2.5, 201)
    r = speed_readings(d.branches, w, force=False)
    sw = hl.sweep(SEED, w, "up", periods=400, record=8)
    special = np.array([p.omega for p in d.special_points
                        if p.kind in ("fold", "period-doubling")])
    far = np.min(np.abs(w[:, None] - special[None, :]), axis=1) > 0.03  # slow transients
    assert r.refined.all() and np.isfinite(r.runup_dte_pp).all()
    np.testing.assert_allclose(r.runup_dte_pp[far], (sw.u_max - sw.u_min)[far], rtol=1e-6,
                               atol=1e-7)
    # two stable orbits coexist exactly in the hysteresis band; the curve bends to lower Ω
    # (contact loss softens the mesh), so the run-up stays on the small orbit there and
    # jumps up at the upper fold
    hyst = (w > 0.7701) & (w < 0.8777)
    np.testing.assert_array_equal(r.attractors[(w > 0.6) & (w < 1.0)] >= 2,
                                  hyst[(w > 0.6) & (w < 1.0)])
    assert np.all(r.runup_dte_pp[hyst] < 0.6 * r.dte_pp[hyst])  # 2.63 against 4.87 at most
    assert np.all(r.dte_pp >= r.runup_dte_pp)


def test_in_the_tongue_the_study_reads_the_period_2_motion():
    # 22.5–25.2 krpm: every sample's period-1 orbit is unstable; its period-2 motion loses
    # contact, which the period-1 branch alone does not show
    kw = dict(samples=3, vary={"te": TE}, seed=5, progress=False, speeds=60)
    st = hl.tolerance_study(GP, **kw)
    p1 = hl.tolerance_study(GP, diagram=False, **kw)
    tongue = (st.rpm > 22800) & (st.rpm < 25000)
    assert np.all(st.probability("contact_loss")[tongue] == 1.0)
    assert np.all(st.probability("contact_loss", "run-up")[tongue] == 1.0)
    assert np.all(p1.probability("contact_loss")[tongue] == 0.0)
    # the unbounded band lies inside: a run started large enough escapes there
    band = hl.unbounded_band(GP.model())
    assert np.all(st.probability("unbounded")[band.contains(st.omega)] == 1.0)


def test_each_sample_is_its_own_response():
    st = hl.tolerance_study(GP, samples=2, vary={"te": TE}, seed=5, progress=False,
                            speeds=40)
    for i in range(2):
        pair = dataclasses.replace(GP, te=[st.values["te"][i]])
        d = hl.response_diagram(pair.model(), (0.3, 2.5), max_period=2, search=False,
                                progress=False, max_amplitude=10.0)
        r = speed_readings(d.branches, st.omega)
        np.testing.assert_allclose(st.reading("dte_pp_um")[i], pair.dte_um(r.dte_pp),
                                   rtol=1e-12)
        np.testing.assert_allclose(st.reading("force_max_n", "run-up")[i],
                                   pair.force_scale * r.runup_force_max, rtol=1e-12)


def test_exports_one_row_per_sample_and_speed(linear, tmp_path):
    rows = linear.speed_rows()
    assert len(rows) == len(linear) * len(linear.rpm)
    path = linear.to_csv(tmp_path / "rows.csv", per="speed")
    with path.open() as fh:
        back = list(csv.DictReader(fh))
    assert len(back) == len(rows) and float(back[3]["dte_pp_um"]) == rows[3]["dte_pp_um"]
    assert float(back[3]["te"]) == linear.values["te"][0]
    pq = pytest.importorskip("pyarrow.parquet")
    table = pq.read_table(linear.to_parquet(tmp_path / "rows.parquet"))
    assert table.num_rows == len(rows)
    np.testing.assert_array_equal(table.column("dte_pp_um").to_numpy(),
                                  linear.reading("dte_pp_um").ravel())


@pytest.mark.parametrize("call, match", [
    (lambda s: s.exceedance(target_dte_um=0.0), "target_dte_um"),
    (lambda s: s.exceedance(target_force_n=-5.0), "target_force_n"),
    (lambda s: s.exceedance(), "exactly one"),
    (lambda s: s.exceedance(target_dte_um=1.0, target_force_n=1.0), "exactly one"),
    (lambda s: s.exceedance(target_dte_um=1.0, confidence=1.0), "confidence"),
    (lambda s: s.exceedance(target_dte_um=1.0, confidence=0.0), "confidence"),
    (lambda s: s.exceedance(target_dte_um=1.0, limit=1.5), "limit"),
    (lambda s: s.quantile_curves(q=(0.5, 1.2)), r"q must be quantiles in \[0, 1\]"),
    (lambda s: s.reading("dte_pp_um", "run-down"), "reading"),
    (lambda s: s.sensitivity(bands=0), "bands"),
    (lambda s: s.sensitivity(bands=[20000.0, 10000.0]), "bands"),
    (lambda s: s.probability("unbounded", reading="max"), "reading"),
    (lambda s: s.to_csv("x.csv", per="row"), "per"),
    (lambda s: s.to_parquet("rows.csv"), "ends in .csv, but this writes parquet"),
    (lambda s: s.to_csv("rows.parquet", per="speed"), "ends in .parquet, but this writes csv"),
])
def test_bad_population_questions(linear, call, match):
    with pytest.raises(ValueError, match=match):
        call(linear)


def test_the_memory_bound_is_checked_before_any_sample():
    with pytest.raises(ValueError, match="samples = 100000 at speeds = 200.*rows_to="):
        hl.tolerance_study(GP, samples=100_000, speeds=200, vary={"te": TE}, progress=False)


@pytest.mark.parametrize("rows_to, match", [
    ("rows.txt", "rows_to must name a .csv or .parquet file"),
    ("/nonexistent/folder/rows.csv", "rows_to: the folder '/nonexistent/folder' does not"),
    (3, "rows_to must be a file path"),
    ("/tmp", "rows_to must name a .csv or .parquet file"),
])
def test_a_bad_rows_file_is_refused_before_any_sample(rows_to, match):
    with pytest.raises(ValueError, match=match):
        hl.tolerance_study(GP, samples=100_000, speeds=200, vary={"te": TE}, progress=False,
                           rows_to=rows_to)


STREAM = dict(omega=(0.5, 1.6), samples=20, vary={"te": TE}, seed=3, progress=False,
              speeds=30)


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_streamed_rows_are_the_study_rows(linear, tmp_path, suffix):
    # the rows written chunk by chunk while the study runs equal those the finished study
    # writes at once (the same columns, row for row)
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    st = hl.tolerance_study(LINEAR, rows_to=tmp_path / f"streamed{suffix}", **STREAM)
    assert st.rows_file == tmp_path / f"streamed{suffix}" and st.per_speed is not None
    whole = (st.to_csv(tmp_path / "whole.csv", per="speed") if suffix == ".csv" else
             st.to_parquet(tmp_path / "whole.parquet"))
    assert st.rows_file.read_bytes() != b"" and len(st.speed_rows()) == 20 * 30
    if suffix == ".csv":
        assert st.rows_file.read_text() == whole.read_text()
    else:
        import pyarrow.parquet as pq
        assert pq.read_table(st.rows_file).equals(pq.read_table(whole))


def test_beyond_the_memory_bound_the_rows_stream_and_the_events_stay(tmp_path, monkeypatch):
    import hypoidlib.studies.tolerance as tolerance
    here = hl.tolerance_study(LINEAR, **STREAM)
    monkeypatch.setattr(tolerance, "MAX_BYTES", 20 * 30 * 11 * 8 - 1)  # one float short
    with pytest.raises(ValueError, match="rows_to="):
        hl.tolerance_study(LINEAR, **STREAM)
    st = hl.tolerance_study(LINEAR, rows_to=tmp_path / "rows.csv", **STREAM)
    assert st.per_speed is None
    with (tmp_path / "rows.csv").open() as fh:
        back = list(csv.DictReader(fh))
    assert len(back) == 20 * 30
    np.testing.assert_array_equal([float(r["dte_pp_um"]) for r in back],
                                  here.reading("dte_pp_um").ravel())
    assert [int(r["sample"]) for r in back[::30]] == list(range(20))
    for event in ("jump", "contact_loss", "back_flank", "unbounded"):
        for reading in ("any", "run-up"):
            np.testing.assert_array_equal(st.probability(event, reading),
                                          here.probability(event, reading))
    np.testing.assert_array_equal(st.peak_dte_um, here.peak_dte_um)
    with pytest.raises(ValueError, match="streamed to .*rows.csv"):
        st.exceedance(target_dte_um=10.0)


def test_the_sign_off_figure(linear):
    import matplotlib
    matplotlib.use("Agg")
    axes = linear.plot_population(target_dte_um=15.0, limit=0.2)
    assert [ax.get_ylabel().split(" [")[0] for ax in axes] == [
        "fraction of samples (run-up)", "peak-to-peak DTE", "dynamic factor"]
    assert axes[-1].get_xlabel() == "pinion speed [rpm]"
    # the median curve drawn is the run-up's 50 % quantile
    mid = [ln for ln in axes[1].lines if ln.get_label() == "50 %"][0]
    np.testing.assert_array_equal(mid.get_ydata(),
                                  linear.quantile_curves(reading="run-up")["dte_pp_um"][1])
    matplotlib.pyplot.close("all")


# A seed-population sample whose period-2 branch, born at the period doubling near Ω 1.90,
# runs to the one near Ω 2.09 (a grazing corner) and on through the other stroboscopic
# point of its orbits: the same attractor appears on two stretches of the branch, shifted
# by one forcing period.
LAPPING = {"te": 1.0957442111392322e-06, "backlash": 1.9587044363200824e-05,
           "stiffness_variation": 0.27539974449320276, "torque_pinion": 35.693182778708,
           "damping_ratio": 0.0493994182481234}


def _pair(values):
    gp = GP
    for name, v in values.items():
        gp = hl.pair_axis(name).set(gp, v)
    return gp


def test_an_orbit_is_one_attractor_whatever_its_phase():
    # the count of stable attractors per speed equals that of the diagram's attractor
    # identity (analysis.attractors: shooting from each stretch lands on the same orbit up
    # to the shift), an independent method; counting stretches would give 3 in 1.54–1.90
    m = _pair({k: float(f"{v:.4g}") for k, v in LAPPING.items()}).model()
    d = hl.response_diagram(m, (0.3, 2.5), max_period=2, search=False, progress=False,
                            max_amplitude=10.0)
    grid = np.linspace(0.3, 2.5, 200)
    r = speed_readings(d.branches, grid)
    attractors = d.attractors()
    assert sorted(a.period for a in attractors) == [1, 1, 1, 2]
    count = [sum(a.end("down").omega <= w <= a.end("up").omega for a in attractors)
             for w in grid]
    assert np.array_equal(r.attractors, count)
    assert r.attractors.max() == 2 and r.refined.all()


def test_the_readings_do_not_depend_on_the_continuation_step():
    # with steps up to 0.2 instead of 0.03 the period-2 branch of this sample laps its
    # family many times (2981 points) and its stable stretches end elsewhere; the readings
    # are the same orbits (Newton at the grid speeds, to the shooting tolerance 1e-10 in
    # the state: 1e-8 in the extremes), the grid speeds between a stretch's last stable
    # point and the period doubling where it ends included
    m = _pair(LAPPING).model()
    grid = np.linspace(0.3, 2.5, 200)
    fine, coarse = (speed_readings(hl.response_diagram(
        m, (0.3, 2.5), max_period=2, search=False, progress=False, max_amplitude=10.0,
        settings=s).branches, grid) for s in (None, hl.ContinuationSettings(ds_max=0.2)))
    assert np.array_equal(fine.attractors, coarse.attractors)
    for k in ("dte_pp", "u_min", "force_max", "runup_dte_pp", "runup_u_min"):
        np.testing.assert_allclose(getattr(coarse, k), getattr(fine, k), rtol=0, atol=1e-8)
    assert fine.refined.all() and coarse.refined.all()
    assert np.isfinite(fine.dte_pp).all()


def test_a_period_2_branch_that_misses_its_branch_point_ends_after_one_lap():
    # at the period doubling near Ω 2.09 the period-1 orbit is in contact (linear): the
    # period-2 family is a vertical segment there and the branch-point watch sees no sign
    # change; the branch ends when it comes back to the doubling where it was born
    # (it used to lap its family until max_points = 3000)
    m = _pair({k: float(f"{v:.4g}") for k, v in LAPPING.items()}).model()
    d = hl.response_diagram(m, (0.3, 2.5), max_period=2, search=False, progress=False,
                            max_amplitude=10.0)
    (b2,) = [b for b in d.branches if b.period == 2]
    birth = [p for p in d.branches[0].period_doublings() if abs(p.omega - 1.8995) < 1e-3]
    assert b2.status is hl.Status.MERGED and "where it was born" in b2.end_reason
    assert len(b2) < 500
    assert abs(b2.omega[-1] - birth[0].omega) < 0.05
    # and it went through both stroboscopic points of its orbits, both counted once
    assert b2.omega.max() == pytest.approx(2.0910, abs=1e-3)
