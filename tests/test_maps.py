"""Operating maps of the seed pair (5–200 N·m): the cusps are where two folds of the
one-parameter response merge; a brute-force regime map on the same axes agrees with the
continued boundaries to its grid spacing; Wang & Lim's jump criterion is tested."""
import numpy as np
import pytest

import hypoidlib as hl

GP = hl.presets.seed_hypoid()
SEED = GP.model()


@pytest.fixture(scope="module")
def seed_map():
    return hl.operating_map(GP, omega=(0.3, 2.5), torque=(5, 200))


def test_the_map_has_the_boundaries_of_the_seed_pair(seed_map):
    m = seed_map
    assert m.load == pytest.approx(tuple(GP.load_from_torque([5.0, 200.0])), rel=1e-12)
    assert len(m.cusps()) == 2 and len(m.of("period-doubling")) == 2
    assert m.of("grazing", "u_min=1") and m.of("grazing", "u_min=-1")
    # in contact the period-2 tongue is Hill's band at every load (docs/validation.md §6.3)
    for F in (0.2, 1.0, 4.0):
        (a, b), = m.subharmonic_intervals(F)
        assert (a, b) == pytest.approx((1.883144, 2.106392), abs=1e-6)


@pytest.mark.parametrize("which", [0, 1])
def test_each_cusp_is_where_two_folds_of_the_frequency_response_merge(seed_map, which):
    w_c, F_c = seed_map.cusps()[which]
    near = []
    for F in (F_c * 0.99, F_c * 1.01):
        br = hl.frequency_response(SEED.replace(load=F), omega=(0.3, 2.5))
        folds = sorted(p.omega for p in br.folds() if abs(p.omega - w_c) < 0.05)
        near.append(folds)
        if folds:  # the map's fold crossings at this load are these folds
            cross = [w for w in seed_map.crossings(F, "fold") if abs(w - w_c) < 0.05]
            assert cross == pytest.approx(folds, abs=1e-4)
    # two folds close to the cusp on one side, none on the other
    assert sorted(len(f) for f in near) == [0, 2]
    two = max(near, key=len)
    assert two[1] - two[0] < 0.03 and min(two) < w_c + 0.03 and max(two) > w_c - 0.03


def test_a_brute_force_regime_map_agrees_with_the_boundaries(seed_map):
    grid = np.arange(0.5, 2.4, 0.02)
    loads = np.array([0.15, 0.3, 0.6, 1.2, 2.4, 4.0])
    rm = hl.regime_map(SEED, grid, loads, progress=False)
    h = grid[1] - grid[0]
    checked = 0
    for j, F in enumerate(loads):
        cross = np.array(sum((seed_map.crossings(F, k, b) for k, b in hl.studies.maps.MAP_BOUNDARIES),
                             []))
        for i in range(len(grid) - 1):
            if rm.code[j, i] != rm.code[j, i + 1] and rm.period[j, i] == rm.period[j, i + 1] == 1:
                # a change of the period-1 up-sweep's regime: a boundary lies within a step
                assert np.any((cross > grid[i] - h) & (cross < grid[i + 1] + h)), (F, grid[i])
                checked += 1
        # inside the period-2 tongue (by a grid step) the up-sweep is not period 1
        (a, b), = seed_map.subharmonic_intervals(F)
        inside = (grid > a + h) & (grid < b - h)
        assert np.all(rm.period[j, inside] != 1)
    assert checked >= 10


def test_wang_and_lim_jump_criterion_contact_loss_is_necessary_not_sufficient(seed_map):
    # Wang & Lim (2011): the jump occurs when the dynamic mesh force exceeds the mean one,
    # i.e. when the teeth separate.  Here every fold orbit has lost contact (u_min < 1) ...
    for c in seed_map.of("fold"):
        assert np.all(c.u_min < 1.0)
    # ... but at each cusp the contact-loss region reaches beyond the jump region: a band
    # of loads with tooth separation and no jump
    for w_c, F_c in seed_map.cusps():
        fold = [c for c in seed_map.of("fold") if any(p.kind == "cusp" and
                                                      abs(p.value - F_c) < 1e-9
                                                      for p in c.special_points)][0]
        jumps_below = fold.values.max() < F_c + 1e-9
        g = [c for c in seed_map.of("grazing", "u_min=1")
             if c.omega.min() < w_c < c.omega.max()
             and c.values.min() < F_c < c.values.max()]
        assert len(g) == 1
        edge = g[0].values.max() if jumps_below else g[0].values.min()
        assert 0.03 < abs(edge - F_c) / F_c < 0.2  # the band: a few per cent of the load
        F_between = 0.5 * (edge + F_c)
        br = hl.frequency_response(SEED.replace(load=F_between), omega=(0.3, 2.5))
        assert br.grazings() and not [p for p in br.folds() if abs(p.omega - w_c) < 0.1]


def test_operating_map_refuses_bad_input():
    with pytest.raises(ValueError, match="needs bounds"):
        hl.operating_map(GP, parameter="te[0]")
    with pytest.raises(ValueError, match="parameter must be one of"):
        hl.operating_map(GP, parameter="mass", bounds=(0, 1))
    with pytest.raises(ValueError, match="exactly one of load"):
        hl.operating_map(GP, load=(0.1, 1), torque=(5, 200))
    with pytest.raises(ValueError, match="torque= needs a GearPair"):
        hl.operating_map(SEED, torque=(5, 200))
    with pytest.raises(ValueError, match="above zero"):
        hl.operating_map(SEED, load=(0.0, 1.0))
    with pytest.raises(ValueError, match="probes"):
        hl.operating_map(SEED, load=(0.1, 1.0), probes=0)
    with pytest.raises(ValueError, match="client must be"):
        hl.operating_map(SEED, load=(0.1, 1.0), client="tcp://scheduler:8786")


def test_a_map_over_the_te_amplitude_at_50_nm(seed_map):
    # the fold curve in (Ω, ε) crosses ε = 0.1 (the seed's TE) at the folds of the
    # seed's response at 50 N·m
    tm = hl.operating_map(GP, parameter="te[0]", bounds=(0.01, 0.4), probes=4)
    assert tm.parameter == "te[0]" and len(tm.cusps()) >= 1
    br = hl.frequency_response(SEED, omega=(0.3, 2.5))
    folds = sorted(p.omega for p in br.folds())
    assert tm.crossings(SEED.te[0], "fold") == pytest.approx(folds, abs=1e-4)
    with pytest.raises(ValueError, match="not the load"):
        _ = tm.load



def test_the_map_draws_over_a_regime_map(seed_map):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rm = hl.regime_map(SEED, np.linspace(0.5, 2.4, 20), [0.3, 1.2], periods=20, record=4,
                       progress=False)
    fig, ax = plt.subplots()
    seed_map.plot(ax, x="rpm", regime_map=rm)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "single-sided (teeth separate)" in labels and "cusp" in labels
    # the unbounded band is hatched, and at 200 N·m no bounded attractor exists in part of it
    assert "unbounded: parametric instability of the engaged mesh" in labels
    band, bare = seed_map.unbounded_at(seed_map.bounds[1])
    assert band == [pytest.approx((1.883144, 2.106392), abs=1e-6)]
    assert bare and bare[0][0] == pytest.approx(1.883144, abs=1e-6) and bare[0][1] < 2.106392
    assert seed_map.unbounded_at(seed_map.bounds[0])[1] == []  # light load: bounded throughout
    assert ax.get_ylabel() == "pinion torque [N m]" and ax.get_xlabel() == "pinion speed [rpm]"
    plt.close(fig)
    tm = hl.operating_map(SEED, parameter="te[0]", bounds=(0.05, 0.3), probes=2,
                          subharmonics=False)
    with pytest.raises(ValueError, match="needs a map over the load"):
        tm.plot(regime_map=rm)


def test_map_queries_and_plots_check_their_arguments(seed_map):
    with pytest.raises(ValueError, match="kind and boundary must be one of"):
        seed_map.of("folds")
    with pytest.raises(ValueError, match="load_from_torque"):
        seed_map.jump_intervals(50.0)  # a torque where the nondimensional load is expected
    with pytest.raises(ValueError, match="value of load"):
        seed_map.crossings(float("nan"), "fold")
    with pytest.raises(ValueError, match="x must be 'omega', 'rpm' or 'hz'"):
        seed_map.plot(x="load")
    with pytest.raises(ValueError, match="regime_map must be a RegimeMap"):
        seed_map.plot(regime_map="x")
    with pytest.raises(ValueError, match="shade"):
        seed_map.plot(shade="no")
    with pytest.raises(ValueError, match="gear_pair must be a GearPair"):
        seed_map.curves[0].rows(gear_pair="x")
    with pytest.raises(ValueError, match="bounds go with parameter"):
        hl.operating_map(SEED, load=(0.1, 1.0), bounds=(0, 1))
    with pytest.raises(ValueError, match="load"):
        hl.operating_map(SEED, load=(0.1, 1e6))
    with pytest.raises(TypeError, match="Model, GearPair, GearSystem or SystemModel"):
        hl.operating_map("seed", load=(0.1, 1.0))
    assert "pinion torque 5–200 [N m]" in seed_map.summary()


def test_the_impact_fill_ends_on_the_traced_boundaries(seed_map):
    # the fill rows come from period-1 responses; each end of an interval in which a stable
    # orbit loses contact (or strikes the back flank) lies on a traced grazing or fold curve
    # or on the end of an amplitude-bounded segment (linear interpolation between points)
    ends = 0
    for F, separated, back in seed_map.regimes:
        if not (seed_map.bounds[0] < F < seed_map.bounds[1]):
            continue
        marks = np.array(sum((seed_map.crossings(F, k, b) for k, b in hl.studies.maps.MAP_BOUNDARIES),
                             []))
        br = hl.frequency_response(SEED.replace(load=F), max_amplitude=10.0)
        seg_ends = [br.omega[br.segment == s][i] for s in np.unique(br.segment) for i in (0, -1)]
        marks = np.concatenate([marks, seg_ends])
        for a, b in separated + back:
            for w in (a, b):
                assert np.min(np.abs(marks - w)) < 2e-3, (F, w)
                ends += 1
    assert ends > 40


def test_where_the_map_finds_no_bounded_attractor_every_run_escapes(seed_map):
    # independent of the map: runs from 6 states at the middle of the bare interval at
    # 200 N·m all pass the escape threshold within 800 periods; in the covered part of the
    # band (Ω = 2.05) the run from equilibrium stays bounded and settles
    F = seed_map.bounds[1]
    m = SEED.replace(load=F)
    (a, b), = seed_map.unbounded_at(F)[1]
    w = 0.5 * (a + b)
    states = np.array([[1 + F, 0.0], [1 + F + 0.5, 0.0], [1 + F, 1.0], [0.0, 0.0],
                       [1 + F + 3.0, -2.0], [-1.5, 0.0]])
    fb = hl.flow_many(m, w, states, periods=800, record_from=0)
    limit = hl.analysis.unbounded.escape_threshold(m)
    assert np.all(np.abs(fb.poincare).max(axis=(1, 2)) > limit)
    fl = hl.flow(m, 2.05, [1 + F, 0.0], periods=800)
    assert np.abs(fl.poincare).max() < limit
    assert hl.detect_period(fl.poincare[-40:], 1e-6) in (1, 2)


@pytest.mark.parametrize("torque", [20.0, 50.0])
def test_period_2_coexists_with_period_1_from_the_lowest_period_2_fold_to_the_tongue(
        seed_map, torque):
    # independent: the complete response at this torque (period-2 branches switched at the
    # period doublings, their folds located on the branches, not on the fold curves)
    F = GP.load_from_torque(torque)
    d = hl.response_diagram(SEED.replace(load=F), omega=(0.3, 2.5), max_period=2,
                            progress=False)
    p1 = d.branches[0]
    folds2 = [p.omega for b in d.branches if b.period == 2 for p in b.folds()]
    lower_edge = min(p.omega for p in p1.period_doublings())
    (a, b), = seed_map.coexistence_intervals(F)
    # the map's crossing interpolates linearly between curve points: to 1e-4 in Ω
    assert (a, b) == pytest.approx((min(folds2), lower_edge), abs=1e-4)
    # inside it: the period-1 orbit is stable and a stable period-2 orbit exists
    w = 0.5 * (a + b)
    assert p1.stable[np.argmin(np.abs(p1.omega - w))]
    assert any(b2.period == 2 and b2.stable[(b2.omega > w - 0.01) & (b2.omega < w + 0.01)].any()
               for b2 in d.branches)
