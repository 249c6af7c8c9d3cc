"""Curves through grazing corners (issue 18 §4; docs/validation.md §6.11) on
Model(ζ = 0.05, F, α = 0.3, ε = 0.1).

Independent checks: every sampled point of a curve, on both sides of a corner, is a special
point of the one-parameter response at its own load (``frequency_response``, 1e-8); at a
corner the orbit is periodic and its grazing extremum lies on the flank boundary, both
checked with SciPy's DOP853 (rtol 1e-12, region switches located as events, 1e-8), and the
curve's test function vanishes there (1e-8); the number of flank crossings per period, counted
by the same SciPy integration, changes across the corner; in permanent contact the
period-doubling curve is vertical at Hill's transition frequencies (SciPy, 1e-8); the
operating map's period-2 tongue is where the one-parameter response is flip-unstable."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import hypoidlib as hl

Z, ALPHA, EPS = 0.05, 0.3, 0.1
MODEL = hl.Model(Z, 0.05, stiffness=[ALPHA], te=[EPS])


def _scipy_period(F, omega, state, periods=1):
    """One orbit of u'' + 2ζu' + k(τ) f(u) = F + εΩ² cos Ωτ, k = 1 + α cos Ωτ, over
    ``periods`` periods from ``state`` at τ = 0 by DOP853 (rtol 1e-12, steps of at most
    T/2000 so that no excursion across a flank deeper than ~1e-6 hides inside a step),
    restarted at each crossing of u = ±1: (end state, [(τ, u) of each extremum], number of
    crossings)."""
    def rhs(region):
        def f(t, y):
            k = 1 + ALPHA * np.cos(omega * t)
            force = F + EPS * omega**2 * np.cos(omega * t)
            back = (y[0] - 1) if region == 1 else ((y[0] + 1) if region == -1 else 0.0)
            return [y[1], force - 2 * Z * y[1] - k * back]
        return f

    def boundary(c, direction):
        def e(t, y):
            return y[0] - c
        e.terminal, e.direction = True, direction
        return e

    def turning(t, y):
        return y[1]

    t, T, y = 0.0, periods * 2 * np.pi / omega, np.array(state, float)
    region = 1 if y[0] > 1 else (-1 if y[0] < -1 else 0)
    extrema, crossings = [], 0
    while True:
        events = {1: [boundary(1.0, -1)], -1: [boundary(-1.0, 1)],
                  0: [boundary(1.0, 1), boundary(-1.0, -1)]}[region]
        sol = solve_ivp(rhs(region), (t, T), y, method="DOP853", rtol=1e-12, atol=1e-13,
                        max_step=T / (2000 * periods), events=[turning] + events)
        extrema += [(te, ye[0]) for te, ye in zip(sol.t_events[0], sol.y_events[0])]
        hits = [(ts[0], ys[0]) for ts, ys in zip(sol.t_events[1:], sol.y_events[1:])
                if len(ts)]
        if sol.status != 1 or not hits:
            return sol.y[:, -1], extrema, crossings
        t, y = min(hits, key=lambda h: h[0])
        crossings += 1
        if region == 0:
            region = 1 if y[0] > 0 else -1
        else:
            region = 0


def _nearest(branch, kind, omega):
    return min((abs(p.omega - omega) for p in branch.special_points if p.kind == kind),
               default=np.inf)


def _check_corner(curve, corner, flank, det_shift):
    """At a corner: the orbit is periodic (SciPy, 1e-8), an extremum lies on u = flank
    (SciPy, 1e-8) and det(M + det_shift I) = 0 (the library's monodromy, 1e-8)."""
    i = curve.index_of(corner)
    s, w, F = curve.state[i], curve.omega[i], curve.values[i]
    end, extrema, _ = _scipy_period(F, w, s)
    assert np.max(np.abs(end - s)) < 1e-8
    assert min(abs(u - flank) for _, u in extrema) < 1e-8
    fl = hl.flow(MODEL.replace(load=F), w, s, variational=True)
    assert abs(np.linalg.det(fl.monodromy + det_shift * np.eye(2))) < 1e-8
    return w, F


# ---------------------------------------------------------------------------------------
# the upper fold curve of the light-load resonance
# ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def upper_fold():
    br = hl.frequency_response(MODEL, omega=(0.3, 1.2))
    fold = max(br.folds(), key=lambda p: p.omega)  # Ω ≈ 0.673 at F = 0.05
    return hl.fold_curve(MODEL, fold, bounds=(0.02, 0.3), omega=(0.3, 2.5))


def test_the_upper_fold_curve_passes_its_corner_down_to_load_0_02(upper_fold):
    c = upper_fold
    corner, = c.corners()
    k = c.index_of(corner)
    # it used to stop at F = 0.02536 (Ω 0.5592); now it reaches the bound on the far side
    assert c.values[0] == pytest.approx(0.02, abs=1e-12) and k > 2
    assert np.all(c.values[:k] < corner.value) and "continued" in corner.note
    assert "u=1 (a local maximum)" in corner.note
    # every point beyond the corner, the corner and points before it are folds of the
    # one-parameter response at their load (1e-8)
    for i in list(range(k + 1)) + [k + 1, k + 4, k + 10, len(c) // 2]:
        b = hl.frequency_response(MODEL.replace(load=c.values[i]), omega=(0.3, 1.2))
        assert _nearest(b, "fold", c.omega[i]) < 1e-8, (i, c.omega[i], c.values[i])
        assert np.min(np.abs(c.multipliers[i] - 1.0)) < 1e-8
    # beyond the corner the orbit re-enters drive contact once more per period: four
    # crossings of u = 1 instead of two (SciPy)
    crossings = [_scipy_period(c.values[i], c.omega[i], c.state[i])[2] for i in (0, k + 6)]
    assert crossings == [4, 2]


def test_the_fold_corner_is_where_the_fold_orbit_grazes(upper_fold):
    corner, = upper_fold.corners()
    w, F = _check_corner(upper_fold, corner, 1.0, -1.0)
    # within 1e-8 of the value located here, Ω = 0.5592073372, F = 0.0253554658; the old
    # curve stalled 3e-6 above it in load
    assert (w, F) == pytest.approx((0.5592073372, 0.0253554658), abs=1e-9)
    b = hl.frequency_response(MODEL.replace(load=F), omega=(0.3, 1.2))
    assert _nearest(b, "fold", w) < 1e-8


# ---------------------------------------------------------------------------------------
# the period-2 tongue
# ---------------------------------------------------------------------------------------
def _hill_det(omega):
    """det(M + I) of y'' + 2ζy' + (1 + α cos Ωτ) y = 0 (DOP853, 1e-12)."""
    def rhs(t, y):
        return [y[1], -2 * Z * y[1] - (1 + ALPHA * np.cos(omega * t)) * y[0]]
    T = 2 * np.pi / omega
    cols = [solve_ivp(rhs, (0, T), e, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
            for e in ([1.0, 0.0], [0.0, 1.0])]
    return np.linalg.det(np.column_stack(cols) + np.eye(2))


HILL = [brentq(_hill_det, *b, xtol=1e-13) for b in ((1.85, 1.95), (2.05, 2.15))]


@pytest.fixture(scope="module")
def tongue():
    m = MODEL.replace(load=0.2)
    left = min(hl.frequency_response(m, omega=(1.5, 2.5)).period_doublings(),
               key=lambda p: p.omega)
    return hl.period_doubling_curve(m, left, bounds=(0.05, 0.3))


def test_the_tongue_is_one_closed_curve_with_two_corners(tongue):
    c = tongue
    right, left = c.corners()  # in curve order: from the right edge's top
    i_r, i_l = c.index_of(right), c.index_of(left)
    # both ends on the upper bound, one on each of Hill's edges (1e-8)
    assert c.values[0] == c.values[-1] == pytest.approx(0.3, abs=1e-12)
    assert c.omega[0] == pytest.approx(HILL[1], abs=1e-8)
    assert c.omega[-1] == pytest.approx(HILL[0], abs=1e-8)
    # vertical in contact on both sides of the arc
    for part, hill in ((slice(0, i_r + 1), HILL[1]), (slice(i_l, None), HILL[0])):
        assert np.max(np.abs(c.omega[part] - hill)) < 1e-8
        assert np.all(c.u_min[part] >= 1.0)
    # the bottom arc joins the corners with the teeth just separated (0 < 1 − u_min < 2e-3),
    # below the left corner's load and down to the right corner: the bottom of the tongue
    arc = slice(i_r + 1, i_l)
    assert i_l - i_r > 5 and np.all(c.u_min[arc] < 1.0) and np.all(c.u_min[arc] > 0.998)
    assert np.all(np.diff(c.omega[i_r:i_l + 1]) < 0)
    assert c.values.min() == right.value < left.value
    assert np.all(c.values[arc] > right.value) and np.all(c.values[arc] < left.value)
    # old stall points: 0.1070538 (left) and 0.10181166 (right)
    assert (left.omega, left.value) == pytest.approx((1.883144017, 0.1070517078), abs=1e-9)
    assert (right.omega, right.value) == pytest.approx((2.106392378, 0.1018096218),
                                                       abs=1e-9)
    # every point of the arc and points of both edges are period doublings of the
    # one-parameter response at their load (1e-8)
    for i in [2, i_r - 2] + list(range(i_r + 1, i_l + 1)) + [i_l + 2, len(c) - 3]:
        b = hl.frequency_response(MODEL.replace(load=c.values[i]), omega=(1.5, 2.5))
        assert _nearest(b, "period-doubling", c.omega[i]) < 1e-8, (i, c.omega[i])
        assert np.min(np.abs(c.multipliers[i] + 1.0)) < 1e-8
    # the arc's orbits separate once per period, those of the edges stay in contact (SciPy)
    assert _scipy_period(c.values[i_r + 3], c.omega[i_r + 3], c.state[i_r + 3])[2] == 2
    assert _scipy_period(c.values[i_l + 3], c.omega[i_l + 3], c.state[i_l + 3])[2] == 0


@pytest.mark.parametrize("which", [0, 1])
def test_each_corner_of_the_tongue_is_where_the_orbit_grazes_contact_loss(tongue, which):
    corner = tongue.corners()[which]
    assert "u_min=1" in corner.note
    w, F = _check_corner(tongue, corner, 1.0, 1.0)
    assert w == pytest.approx(HILL[1 - which], abs=1e-8)  # on the edge in contact
    fl = hl.flow(MODEL.replace(load=F), w, tongue.state[tongue.index_of(corner)])
    assert fl.u_min == pytest.approx(1.0, abs=1e-8)


def test_corners_stop_ends_the_curve_at_the_located_corner():
    # the old behaviour, kept as an option: the curve ends at its first corner, now located
    m = MODEL.replace(load=0.2)
    left = min(hl.frequency_response(m, omega=(1.5, 2.5)).period_doublings(),
               key=lambda p: p.omega)
    c = hl.period_doubling_curve(m, left, bounds=(0.05, 0.3), corners="stop")
    end = c.special_points[0]
    assert end.kind == "corner" and "corners='stop'" in end.note
    assert (end.omega, end.value) == pytest.approx((1.883144017, 0.1070517078), abs=1e-9)
    with pytest.raises(ValueError, match="corners must be one of 'continue', 'stop'"):
        hl.period_doubling_curve(m, left, corners="pass")


# ---------------------------------------------------------------------------------------
# the operating map draws the closed tongue
# ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tongue_map():
    return hl.operating_map(MODEL, omega=(1.5, 2.5), load=(0.09, 0.3), regions=0,
                            subharmonics=False)


def test_the_map_closes_the_tongue_from_below(tongue_map, tongue):
    pd, = tongue_map.of("period-doubling")
    assert len(pd.corners()) == 2
    F_r, F_l = (p.value for p in tongue.corners())
    for F in (0.1040, 0.1065):  # between the corners: from the arc to Hill's right edge
        (a, b), = tongue_map.subharmonic_intervals(F)
        assert b == pytest.approx(HILL[1], abs=1e-8) and HILL[0] + 0.005 < a < b
        # the one-parameter response is flip-unstable (a multiplier below −1) inside,
        # stable against flips just outside
        br = hl.frequency_response(MODEL.replace(load=F), omega=(1.8, 2.2), ds=0.002,
                                    ds_max=0.005)
        mu = np.min(br.multipliers.real, axis=1)
        assert np.all(mu[(br.omega > a + 2e-3) & (br.omega < b - 2e-3)] < -1.0)
        outside = ((br.omega < a - 2e-3) & (br.omega > a - 0.05)) | (br.omega > b + 2e-3)
        assert outside.sum() > 5 and np.all(mu[outside] > -1.0)
        assert _nearest(br, "period-doubling", a) < 2e-3
    # below the bottom of the tongue no interval, and no flip instability
    assert tongue_map.subharmonic_intervals(F_r - 3e-4) == []
    br = hl.frequency_response(MODEL.replace(load=F_r - 3e-4), omega=(1.8, 2.2),
                               ds=0.002, ds_max=0.005)
    assert np.all(np.min(br.multipliers.real, axis=1) > -1.0)
    # just above the bottom, below the old corner at F_l, the tongue is there
    assert tongue_map.subharmonic_intervals(F_r + 1e-4)
    assert tongue_map.subharmonic_intervals(0.5 * (F_r + F_l))


def test_the_map_plot_shades_a_tongue_closed_by_one_curve(tongue_map, tongue):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.path import Path
    fig, ax = plt.subplots()
    tongue_map.plot(ax)
    line, = [ln for ln in ax.get_lines() if ln.get_label() == "period doubling"]
    xy = line.get_xydata()
    # one line from the top of one edge round the bottom arc to the top of the other
    assert xy[0, 1] == xy[-1, 1] == pytest.approx(0.3)
    F_r, F_l = (p.value for p in tongue.corners())
    assert xy[:, 1].min() == pytest.approx(F_r, abs=1e-12)
    closed = Path(np.vstack([xy, xy[:1]]))
    strips, = [c for c in ax.collections if c.get_label() == "period-2 tongue"]
    boxes = [p.vertices for p in strips.get_paths()]
    bottoms = np.array([v[:, 1].min() for v in boxes])
    height = np.ptp(boxes[0][:, 1])
    # every strip's centre lies inside the closed curve; strips reach down to the bottom
    # of the tongue, below the old flat cut at the left corner
    for v in boxes:
        centre = (0.5 * (v[:, 0].min() + v[:, 0].max()), v[:, 1].mean())
        if centre[1] > F_r + height:
            assert closed.contains_point(centre), centre
    assert bottoms.min() < F_l - 2 * height and bottoms.min() <= F_r + height
    assert np.all(bottoms > F_r - height)
    plt.close(fig)
