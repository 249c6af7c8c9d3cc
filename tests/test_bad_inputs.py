"""Every public call either returns a correct answer or says why: a table of bad inputs
across the public API, each expected to raise the stated exception naming the parameter
(and, where there is one, its allowed range).  (No timing is asserted: a cold numba cache
compiles kernels inside a call.)"""
import dataclasses
import math
import warnings

import numpy as np
import pytest

import hypoidlib as hl

M = hl.Model(zeta=0.05, load=0.1, stiffness=[0.3], te=[0.1])
GRID = np.linspace(0.5, 1.0, 4)
ORB = None  # an Orbit, made once (module fixture below) for the calls that need one


def orbit():
    global ORB
    if ORB is None:
        ORB = hl.periodic_orbit(M, 0.75)
    return ORB


DIAGRAM = None


def diagram():
    """A small diagram of M (no search), made once."""
    global DIAGRAM
    if DIAGRAM is None:
        DIAGRAM = hl.response_diagram(M, omega=(0.6, 0.9), search=False, progress=False)
    return DIAGRAM


def hill_pd():
    br = hl.frequency_response(hl.Model(zeta=0.05, load=1.0, stiffness=[0.4], te=[0.02]),
                               omega=(1.5, 2.5), guess=[2.0, 0.0])
    return br.period_doublings()[0]


def _gp(**changes):
    """The seed pair with some fields changed (validated again)."""
    return dataclasses.replace(hl.presets.seed_hypoid(), **changes)


nan, inf = float("nan"), float("inf")
V, T = ValueError, TypeError

CASES = [
    # -- Model / GearPair ---------------------------------------------------------------
    ("Model zeta NaN", lambda: hl.Model(zeta=nan, load=0.1), V, "zeta"),
    ("Model zeta 1", lambda: hl.Model(zeta=1.0, load=0.1), V, "zeta"),
    ("Model zeta bool", lambda: hl.Model(zeta=True, load=0.1), V, "zeta"),
    ("Model load negative", lambda: hl.Model(zeta=0.05, load=-1), V, "load"),
    ("Model load string", lambda: hl.Model(zeta=0.05, load="1"), V, "load"),
    ("Model stiffness string", lambda: hl.Model(0.05, 0.1, stiffness="0.3"), V, "stiffness"),
    ("Model stiffness sum ≥ 1", lambda: hl.Model(0.05, 0.1, stiffness=[0.6, 0.5]), V,
     "stiffness"),
    ("Model te inf", lambda: hl.Model(0.05, 0.1, te=[inf]), V, "te[0]"),
    ("Model te_phase length", lambda: hl.Model(0.05, 0.1, te=[0.1], te_phase=[0, 1]), V,
     "te_phase"),
    ("Model coast_ratio 0", lambda: hl.Model(0.05, 0.1, coast_ratio=0), V, "coast_ratio"),
    ("GearPair teeth 2.5", lambda: hl.presets.seed_hypoid().__class__(
        **{**hl.presets.seed_hypoid().__dict__, "teeth_pinion": 2.5}), V, "teeth_pinion"),
    ("GearPair backlash 0", lambda: hl.presets.seed_hypoid().__class__(
        **{**hl.presets.seed_hypoid().__dict__, "backlash": 0.0}), V, "backlash"),
    # -- GearPair magnitudes (SI units, range and hint in the message) -----------------
    ("GearPair backlash 20 (µm as m)", lambda: _gp(backlash=20), V, "backlash is the total"),
    ("GearPair backlash 1e-9", lambda: _gp(backlash=1e-9), V, "backlash = 1e-09 m"),
    ("GearPair inertia 1e6", lambda: _gp(inertia_gear=1e6), V, "inertia_gear = 1e+06 kg m²"),
    ("GearPair radius 16 (mm as m)", lambda: _gp(radius_pinion=16), V, "16 mm is 0.016"),
    ("GearPair radius 1e-6", lambda: _gp(radius_gear=1e-6), V, "radius_gear"),
    ("GearPair stiffness 250 (N/µm as N/m)", lambda: _gp(mesh_stiffness=250), V,
     "mesh_stiffness is in N/m"),
    ("GearPair stiffness 1e15", lambda: _gp(mesh_stiffness=1e15), V, "mesh_stiffness"),
    ("GearPair te 1 (µm as m)", lambda: _gp(te=[1.0]), V, "te[0] = 1 m"),
    ("GearPair torque 1e12", lambda: _gp(torque_pinion=1e12), V, "torque_pinion"),
    ("GearPair teeth 1e30", lambda: _gp(teeth_pinion=1e30), V, "teeth_pinion"),
    ("GearPair teeth inf", lambda: _gp(teeth_pinion=inf), V, "teeth_pinion"),
    ("GearPair teeth NaN", lambda: _gp(teeth_gear=nan), V, "teeth_gear"),
    ("GearPair teeth 'abc'", lambda: _gp(teeth_gear="abc"), V, "teeth_gear"),
    ("GearPair name 5", lambda: _gp(name=5), T, "name must be a str"),
    ("GearPair mesh_force_n NaN", lambda: _gp().mesh_force_n(nan), V, "u must be finite"),
    ("GearPair pinion_rpm -1", lambda: _gp().pinion_rpm(-1), V, "omega must be ≥ 0"),
    ("GearPair omega_from_rpm -5", lambda: _gp().omega_from_rpm(-5), V, "rpm must be ≥ 0"),
    # -- no silent coercion -------------------------------------------------------------
    ("Model te dict", lambda: hl.Model(0.05, 0.1, te={0.1: 1}), T, "te must be a sequence"),
    ("Model te 2-D array", lambda: hl.Model(0.05, 0.1, te=np.array([[0.1, 0.2]])), V,
     "te must be a 1-D"),
    ("sweep omega 2-D grid", lambda: hl.sweep(M, GRID.reshape(2, 2)), V, "not flattened"),
    ("fit harmonics 2.7", lambda: hl.fit_mesh_series(np.linspace(0, 1, 50), np.ones(50),
                                                     harmonics=2.7), V, "harmonics"),
    ("fit positions 0…1e-9", lambda: hl.fit_mesh_series(
        np.linspace(0, 1e-9, 50), np.cos(np.arange(50.0))), V, "whole mesh cycle"),
    ("fit positions in degrees", lambda: hl.fit_mesh_series(
        np.linspace(0, 360, 50), np.ones(50)), V, "in [0, 1]"),
    ("fit relative of zero mean", lambda: hl.fit_mesh_series(
        np.arange(50) / 50, np.cos(2 * np.pi * np.arange(50) / 50)).relative(), V,
     "not positive"),
    ("HB amplitudes negative", lambda: hl.harmonic_balance_response(
        hl.Model(0.05, 0.1, te=[0.1]), amplitudes=[-1, 0.5]), V, "amplitudes"),
    ("HB model GearPair", lambda: hl.harmonic_balance_response(_gp()), T, "model"),
    # -- derived start states: the parameter is named, not "state" ----------------------
    ("orbit load 1e300", lambda: hl.periodic_orbit(M.replace(load=1e300), 0.75), V,
     "load = 1e+300 is too large"),
    ("orbit load 1e15", lambda: hl.periodic_orbit(M.replace(load=1e15), 0.75), V,
     "load = 1e+15 is too large"),
    ("orbit te 1e8", lambda: hl.periodic_orbit(M.replace(te=[1e8]), 0.75), V,
     "te[0] = 1e+08 is too large"),
    ("orbit te 1e200", lambda: hl.periodic_orbit(M.replace(te=[1e200]), 0.75), V,
     "te[0] = 1e+200 is too large"),
    ("orbit external_force 1e300", lambda: hl.periodic_orbit(
        M.replace(external_force=[1e300]), 0.75), V, "external_force[0] = 1e+300"),
    ("response te 1e8", lambda: hl.frequency_response(M.replace(te=[1e8])), V, "te[0]"),
    ("sweep load 1e300", lambda: hl.sweep(M.replace(load=1e300), GRID), V, "load = 1e+300"),
    ("flow default start load 1e300", lambda: hl.time_response(M.replace(load=1e300), 0.9),
     V, "load = 1e+300"),
    ("Model coast_ratio 1e300", lambda: M.replace(coast_ratio=1e300), V, "coast_ratio"),
    ("Model coast_ratio 1e-300", lambda: M.replace(coast_ratio=1e-300), V, "coast_ratio"),
    # -- zero load: floating motions are a continuum, not orbits --------------------------
    ("orbit load 0 floats", lambda: hl.periodic_orbit(M.replace(load=0.0), 0.75),
     hl.ShootingError, "touches neither flank"),
    ("orbit load 1e-300 floats", lambda: hl.periodic_orbit(M.replace(load=1e-300), 0.75),
     hl.ShootingError, "no mean load"),
    ("load_response from load 0", lambda: hl.load_response(M, 1.0, load=(0, 3)), V,
     "low > 0"),
    # -- response diagram options -----------------------------------------------------
    ("diagram max_period 64 vs record", lambda: hl.response_diagram(M, max_period=64), V,
     "max_period = 64 and record = 48 conflict"),
    ("diagram probes 10000×1000", lambda: hl.response_diagram(
        M, probe_frequencies=10000, probe_states=1000), V, "probe_frequencies × probe_states"),
    ("diagram sweep_step 1e-9", lambda: hl.response_diagram(M, sweep_step=1e-9), V,
     "sweep_step"),
    ("envelope(Model)", lambda: diagram().envelope(M), T, "gear_pair must be"),
    ("envelope('gp')", lambda: diagram().envelope("gp"), T, "gear_pair must be"),
    ("envelope(pair of another model)", lambda: diagram().envelope(_gp()), V,
     "does not belong"),
    ("envelope n 2.5", lambda: diagram().envelope(n=2.5), V, "n (points"),
    ("envelope n -5", lambda: diagram().envelope(n=-5), V, "n (points"),
    ("envelope n 1e9", lambda: diagram().envelope(n=10 ** 9), V, "n (points"),
    ("envelope force 'no'", lambda: diagram().envelope(force="no"), V, "force"),
    ("to_csv gear_pair=Model", lambda: diagram().to_csv("/nonexistent/x.csv", gear_pair=M), T,
     "gear_pair"),
    ("to_csv without branches", lambda: dataclasses.replace(diagram(), branches=[]).to_csv(
        "/nonexistent/x.csv"), V, "no branch points"),
    ("summary gear_pair='x'", lambda: diagram().summary(gear_pair="x"), T, "gear_pair"),
    ("plot quantity nonsense", lambda: diagram().plot(quantity="nonsense"), V, "quantity"),
    ("envelope plot quantity", lambda: diagram().envelope().plot(quantity="nonsense"), V,
     "quantity"),
    ("attractor_of NaN", lambda: diagram().attractor_of(nan, 1, 1.0, 1.0), V, "omega"),
    ("attractor_of u_max NaN", lambda: diagram().attractor_of(0.7, 1, nan, 1.0), V, "u_max"),
    # -- flow ---------------------------------------------------------------------------
    ("flow omega 0", lambda: hl.flow(M, 0, [1.1, 0]), V, "omega"),
    ("flow omega NaN", lambda: hl.flow(M, nan, [1.1, 0]), V, "omega"),
    ("flow omega 1e-6 (unbounded grid)", lambda: hl.flow(M, 1e-6, [1.1, 0]), V, "omega"),
    ("flow omega string", lambda: hl.flow(M, "1", [1.1, 0]), V, "omega"),
    ("flow state NaN", lambda: hl.flow(M, 1.0, [nan, 0]), V, "state"),
    ("flow state 3 values", lambda: hl.flow(M, 1.0, [1, 2, 3]), V, "state"),
    ("flow state huge", lambda: hl.flow(M, 1.0, [1e160, 0]), V, "state"),
    ("flow periods 0", lambda: hl.flow(M, 1.0, [1.1, 0], periods=0), V, "periods"),
    ("flow periods 2.5", lambda: hl.flow(M, 1.0, [1.1, 0], periods=2.5), V, "periods"),
    ("flow steps 2", lambda: hl.flow(M, 0.9, [1.1, 0], steps_per_period=2), V,
     "steps_per_period"),
    ("flow steps -8", lambda: hl.flow(M, 0.9, [1.1, 0], steps_per_period=-8), V,
     "steps_per_period"),
    ("flow steps 1e9", lambda: hl.flow(M, 0.9, [1.1, 0], steps_per_period=10 ** 9), V,
     "steps_per_period"),
    ("flow record_from > periods", lambda: hl.flow(M, 1.0, [1.1, 0], periods=2,
                                                   record_from=5), V, "record_from"),
    ("flow record_from = periods (nothing recorded)",
     lambda: hl.flow(M, 1.0, [1.1, 0], periods=2, record_from=2), V, "record_from"),
    ("system flow record_from = periods",
     lambda: hl.SystemModel(hl.presets.seed_driveline()).flow(1.0, hl.SystemModel(
         hl.presets.seed_driveline()).default_start(), periods=2, record_from=2), V,
     "record_from"),
    ("flow phase inf", lambda: hl.flow(M, 1.0, [1.1, 0], phase=inf), V, "phase"),
    ("flow sensitivity_to", lambda: hl.flow(M, 1.0, [1.1, 0], sensitivity=True,
                                            sensitivity_to="zeta"), V, "sensitivity_to"),
    ("flow history too long", lambda: hl.flow(M, 1.0, [1.1, 0], periods=10 ** 7,
                                              history=True), V, "history"),
    ("flow model GearPair", lambda: hl.flow(hl.presets.seed_hypoid(), 1.0, [1.1, 0]), T,
     "model"),
    ("flow_many states shape", lambda: hl.flow_many(M, 1.0, [[1, 2, 3]]), V, "states"),
    ("flow_many states NaN", lambda: hl.flow_many(M, 1.0, [[nan, 0]]), V, "states"),
    ("flow_many omega count", lambda: hl.flow_many(M, [0.5, 1.0, 1.5], [[1, 0], [1, 0]]), V,
     "omega"),
    ("flow_many periods 0", lambda: hl.flow_many(M, 1.0, [[1, 0]], periods=0), V, "periods"),
    # -- periodic_orbit -----------------------------------------------------------------
    ("orbit omega -1", lambda: hl.periodic_orbit(M, -1.0), V, "omega"),
    ("orbit omega 1e-6", lambda: hl.periodic_orbit(M, 1e-6), V, "omega"),
    ("orbit period 2.5", lambda: hl.periodic_orbit(M, 0.75, period=2.5), V, "period"),
    ("orbit period 0", lambda: hl.periodic_orbit(M, 0.75, period=0), V, "period"),
    ("orbit guess 1e160", lambda: hl.periodic_orbit(M, 0.75, guess=[1e160, 0]), V, "guess"),
    ("orbit guess NaN", lambda: hl.periodic_orbit(M, 0.75, guess=[nan, 0]), V, "guess"),
    ("orbit max_iter -1", lambda: hl.periodic_orbit(M, 0.75, max_iter=-1), V, "max_iter"),
    ("orbit tol 0", lambda: hl.periodic_orbit(M, 0.75, tol=0), V, "tol"),
    ("orbit tol NaN", lambda: hl.periodic_orbit(M, 0.75, tol=nan), V, "tol"),
    ("orbit steps 3", lambda: hl.periodic_orbit(M, 0.75, steps_per_period=3), V,
     "steps_per_period"),
    ("orbit settle -1", lambda: hl.periodic_orbit(M, 0.75, settle=-1), V, "settle"),
    ("orbit model None", lambda: hl.periodic_orbit(None, 0.75), T, "model"),
    # -- time_response, Lyapunov ----------------------------------------------------------
    ("time_response omega 0", lambda: hl.time_response(M, 0), V, "omega"),
    ("time_response steps 2", lambda: hl.time_response(M, 0.9, steps_per_period=2), V,
     "steps_per_period"),
    ("time_response periods 0", lambda: hl.time_response(M, 0.9, periods=0), V, "periods"),
    ("time_response transient -1", lambda: hl.time_response(M, 0.9, transient=-1), V,
     "transient"),
    ("time_response state NaN", lambda: hl.time_response(M, 0.9, state=[nan, 0]), V,
     "state"),
    ("lyapunov periods 0", lambda: hl.lyapunov_exponents(M, 1.0, periods=0), V, "periods"),
    ("lyapunov steps 2", lambda: hl.lyapunov_exponents(M, 1.0, steps_per_period=2), V,
     "steps_per_period"),
    ("lyapunov state NaN", lambda: hl.lyapunov_exponents(M, 1.0, state=[nan, 0]), V,
     "state"),
    ("lyapunov_spectrum periods 0", lambda: hl.lyapunov_spectrum(M, GRID, periods=0), V,
     "periods"),
    ("lyapunov_spectrum omega NaN", lambda: hl.lyapunov_spectrum(M, [nan, 1.0]), V, "omega"),
    ("lyapunov_spectrum states count", lambda: hl.lyapunov_spectrum(
        M, GRID, states=[[1.1, 0]]), V, "states"),
    # -- sweeps, regime map ---------------------------------------------------------------
    ("sweep omega empty", lambda: hl.sweep(M, []), V, "omega"),
    ("sweep omega 0", lambda: hl.sweep(M, [0.0, 1.0]), V, "omega"),
    ("sweep direction", lambda: hl.sweep(M, GRID, direction="sideways"), V, "direction"),
    ("sweep record ≥ periods", lambda: hl.sweep(M, GRID, periods=10, record=10), V,
     "record"),
    ("sweep periods 2.5", lambda: hl.sweep(M, GRID, periods=2.5), V, "periods"),
    ("sweep steps -8", lambda: hl.sweep(M, GRID, steps_per_period=-8), V,
     "steps_per_period"),
    ("sweep state NaN", lambda: hl.sweep(M, GRID, state=[nan, 0.0]), V, "state"),
    ("sweep rtol 0", lambda: hl.sweep(M, GRID, rtol=0), V, "rtol"),
    ("bifurcation_diagram both", lambda: hl.bifurcation_diagram(M, GRID, direction="both"),
     V, "direction"),
    ("regime_map load empty", lambda: hl.regime_map(M, GRID, []), V, "load"),
    ("regime_map load negative", lambda: hl.regime_map(M, GRID, [-1.0]), V, "load"),
    ("regime_map record", lambda: hl.regime_map(M, GRID, [0.1], periods=10, record=20), V,
     "record"),
    ("regime_map omega NaN", lambda: hl.regime_map(M, [nan], [0.1]), V, "omega"),
    # -- basins ---------------------------------------------------------------------------
    ("basins no attractors", lambda: hl.basins_of_attraction(M, 0.75, []), V, "attractors"),
    ("basins attractors wrong", lambda: hl.basins_of_attraction(M, 0.75, [1, 2]), V,
     "attractors"),
    ("basins n 1", lambda: hl.basins_of_attraction(M, 0.75, [orbit()], n=(1, 5)), V, "n[0]"),
    ("basins n 2.5", lambda: hl.basins_of_attraction(M, 0.75, [orbit()], n=(2.5, 5)), V,
     "n[0]"),
    ("basins u_range", lambda: hl.basins_of_attraction(M, 0.75, [orbit()], u_range=(4, 2)),
     V, "u_range"),
    ("basins omega mismatch", lambda: hl.basins_of_attraction(M, 0.9, [orbit()]), V,
     "omega"),
    ("basins periods 0", lambda: hl.basins_of_attraction(M, 0.75, [orbit()], periods=0), V,
     "periods"),
    # -- continuation -----------------------------------------------------------------------
    ("response omega reversed", lambda: hl.frequency_response(M, omega=(1.0, 0.5)), V,
     "omega"),
    ("response omega from 0", lambda: hl.frequency_response(M, omega=(0.0, 1.0)), V,
     "omega"),
    ("response omega NaN", lambda: hl.frequency_response(M, omega=(nan, 1.0)), V, "omega"),
    ("response omega scalar", lambda: hl.frequency_response(M, omega=1.0), V, "omega"),
    ("response period 2.5", lambda: hl.frequency_response(M, period=2.5), V, "period"),
    ("response start", lambda: hl.frequency_response(M, start="middle"), V, "start"),
    ("response ds NaN", lambda: hl.frequency_response(M, ds=nan), V, "ds"),
    ("response ds inf", lambda: hl.frequency_response(M, ds=inf), V, "ds"),
    ("response ds_max NaN", lambda: hl.frequency_response(M, ds_max=nan), V, "ds_max"),
    ("response ds < 0", lambda: hl.frequency_response(M, ds=-0.01), V, "ds"),
    ("response ds > ds_max", lambda: hl.frequency_response(M, ds=0.2), V, "ds_max"),
    ("response max_points 1", lambda: hl.frequency_response(M, max_points=1), V,
     "max_points"),
    ("response max_points 2.5", lambda: hl.frequency_response(M, max_points=2.5), V,
     "max_points"),
    ("response max_angle 0", lambda: hl.frequency_response(M, max_angle=0), V, "max_angle"),
    ("response unknown option", lambda: hl.frequency_response(M, step=0.1), T,
     "unknown continuation option"),
    ("response steps 3", lambda: hl.frequency_response(M, steps_per_period=3), V,
     "steps_per_period"),
    ("response guess NaN", lambda: hl.frequency_response(M, guess=[nan, 0]), V, "guess"),
    ("load_response load negative", lambda: hl.load_response(M, 1.0, load=(-1, 2)), V,
     "load"),
    ("load_response omega 0", lambda: hl.load_response(M, 0.0), V, "omega"),
    ("load_response ds NaN", lambda: hl.load_response(M, 1.0, ds=nan), V, "ds"),
    ("pd branch point None", lambda: hl.period_doubling_branch(M, None), V, "point"),
    ("pd branch outside range", lambda: hl.switch(hill_pd(), omega=(0.3, 1.0)), V, "outside"),
    ("pd branch model differs", lambda: hl.period_doubling_branch(M, hill_pd()), V,
     "model differs"),
    ("continue_orbit not an orbit", lambda: hl.continue_orbit("orbit"), V, "orbit"),
    ("continue_orbit outside", lambda: hl.continue_orbit(orbit(), omega=(1.0, 2.0)), V,
     "outside"),
    ("continue_orbit amplitude", lambda: hl.continue_orbit(orbit(), max_amplitude=-1), V,
     "max_amplitude"),
    ("settings ds_min > ds", lambda: hl.ContinuationSettings(ds_min=0.1), V, "ds_min"),
    ("settings tol NaN", lambda: hl.ContinuationSettings(tol=nan), V, "tol"),
    ("pseudo_arclength bad start", lambda: hl.pseudo_arclength(
        hl.ShootingProblem(M), [5.0, 5.0], 0.75, (0.5, 1.0)), hl.ContinuationError,
     "does not solve"),
    ("shooting_problem parameter", lambda: hl.ShootingProblem(M, parameter="zeta"), V,
     "parameter"),
    # -- response diagram ----------------------------------------------------------------
    ("diagram model", lambda: hl.response_diagram("seed"), V, "model"),
    ("diagram max_period 0", lambda: hl.response_diagram(M, max_period=0), V, "max_period"),
    ("diagram max_period 2.5", lambda: hl.response_diagram(M, max_period=2.5), V,
     "max_period"),
    ("diagram sweep_step NaN", lambda: hl.response_diagram(M, sweep_step=nan), V,
     "sweep_step"),
    ("diagram max_amplitude 0", lambda: hl.response_diagram(M, max_amplitude=0), V,
     "max_amplitude"),
    ("diagram record", lambda: hl.response_diagram(M, periods=100, record=200), V, "record"),
    ("diagram omega reversed", lambda: hl.response_diagram(M, omega=(2.5, 0.3)), V,
     "omega"),
    ("diagram on_stage not callable", lambda: hl.response_diagram(M, on_stage="draw"), V,
     "on_stage"),
]


@pytest.mark.parametrize("name, call, exc, needle", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_refused_with_a_message_naming_it(name, call, exc, needle):
    orbit(), diagram()  # made once
    with pytest.raises(exc) as info:
        call()
    assert needle in str(info.value), f"{name}: {info.value}"


def test_the_table_is_large_enough():
    assert len(CASES) >= 80


def test_messages_state_the_allowed_range():
    with pytest.raises(ValueError, match=r"omega .* in \[0\.01, 100\]"):
        hl.flow(M, 1e-6, [1.1, 0])
    with pytest.raises(ValueError, match=r"steps_per_period .* in \[16, 100000\]"):
        hl.flow(M, 0.9, [1.1, 0], steps_per_period=2)
    with pytest.raises(ValueError, match=r"period .* integer ≥ 1|period .* in \[1, 1024\]"):
        hl.periodic_orbit(M, 0.75, period=2.5)


def test_overflow_is_never_a_converged_orbit():
    # the largest allowed guess integrates to finite numbers or fails loudly: never an
    # "orbit" with u of 1e160 accepted because inf ≤ tol·inf
    try:
        o = hl.periodic_orbit(M, 0.75, guess=[1e6, 0], max_iter=5)
    except hl.ShootingError as e:
        assert "Ω = 0.75" in str(e)
    else:
        assert math.isfinite(o.u_max) and o.residuals[-1] <= 1e-10 * max(1, abs(o.u_max))


def test_zero_load_says_why():
    with pytest.raises((hl.ShootingError, hl.ContinuationError), match="no mean load"):
        hl.frequency_response(hl.Model(zeta=0.05, load=0.0, stiffness=[0.3], te=[0.1]))


def test_plausible_pairs_are_accepted_silently():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for gp in (hl.presets.seed_hypoid(), hl.presets.kahraman_singh_1991(),
                   _gp(backlash=3e-6), _gp(backlash=40e-6, torque_pinion=5.0),
                   _gp(inertia_gear=50.0, radius_gear=0.5, teeth_gear=200)):
            assert gp.model().load > 0
        assert _gp(backlash=2e-4).backlash == 2e-4


@pytest.mark.parametrize("changes, needle", [
    (dict(backlash=5e-3), "backlash = 0.005 m is unusual"),
    (dict(inertia_gear=1e3), "inertia_gear = 1000 kg m² is unusual"),
    (dict(radius_pinion=5e-4), "radius_pinion"),
    (dict(mesh_stiffness=5e10), "mesh_stiffness"),
    (dict(te=[3e-4], backlash=1e-3), "te[0] = 0.0003 m is unusual"),
    (dict(te=[3e-5]), "exceed the total backlash"),
    (dict(torque_pinion=5e5), "torque_pinion"),
    (dict(teeth_gear=2000), "teeth_gear = 2000 is unusual"),
])
def test_unusual_pairs_warn_with_the_range(changes, needle):
    with pytest.warns(hl.ImplausibleInputWarning, match="") as rec:
        gp = _gp(**changes)
    assert any(needle in str(w.message) for w in rec), [str(w.message) for w in rec]
    assert all(getattr(gp, k) == (tuple(v) if isinstance(v, list) else v)
               for k, v in changes.items())


def test_search_false_ignores_sweep_step():
    d = hl.response_diagram(M, omega=(0.6, 0.9), search=False, sweep_step=5, progress=False)
    assert len(d.branches) == 1 and not d.sweeps


def test_envelope_of_the_pair_the_diagram_was_computed_for():
    gp = hl.presets.seed_hypoid()
    d = hl.response_diagram(gp, omega=(0.6, 0.9), search=False, progress=False)
    env = d.envelope(gp)
    np.testing.assert_array_equal(env.rpm, gp.pinion_rpm(env.omega))
    assert "rpm" in d.summary(gp)


@pytest.mark.parametrize("name, text, needle", [
    ("empty.toml", "", "is empty"),
    ("list.json", "[1, 2]", "got a list"),
    ("bad.toml", "inertia_pinion = [1,", "not valid TOML"),
    ("bad.json", "{", "not valid JSON"),
    ("pair.yaml", "inertia_pinion: 1", "must be .toml or .json"),
    ("missing.json", '{"inertia_pinion": 5e-4}', "missing GearPair field(s)"),
    ("inf.json", None, "teeth_pinion"),
    ("abc.json", None, "teeth_gear"),
    ("unit.json", None, "backlash is the total backlash 2b in metres"),
])
def test_read_pair_names_the_file(tmp_path, name, text, needle):
    from hypoidlib.ui import cli
    gp = {k: v for k, v in hl.presets.seed_hypoid().__dict__.items() if k != "notes"}
    gp = {k: (list(v) if isinstance(v, tuple) else v) for k, v in gp.items()
          if not k.startswith("_")}
    if text is None:
        import json
        change = {"inf.json": {"teeth_pinion": inf}, "abc.json": {"teeth_gear": "abc"},
                  "unit.json": {"backlash": 20}}[name]
        text = json.dumps({**gp, **change})
    f = tmp_path / name
    f.write_text(text)
    with pytest.raises(ValueError) as info:
        cli.read_pair(f)
    assert str(f) in str(info.value) and needle in str(info.value), str(info.value)
    with pytest.raises(ValueError, match="cannot read"):
        cli.read_pair(tmp_path / "absent.toml")


def test_cli_names_the_parameter_behind_a_bad_start(tmp_path, capsys):
    from hypoidlib.ui import cli
    assert cli.main(["response", "--te", "1e6", "--no-search", "--max-period", "1",
                     "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "te[0]" in err and "state must be" not in err


def test_an_empty_operating_map_says_so():
    om = hl.operating_map(M, load=(999, 1000), probes=2, regions=0, progress=False)
    assert not om.curves and any(n.startswith("empty map") for n in om.notes)
    full = hl.operating_map(hl.presets.seed_hypoid(), torque=(30, 60), probes=2, regions=0,
                            progress=False)
    assert full.curves and not any(n.startswith("empty map") for n in full.notes)


@pytest.mark.parametrize("argv, needle", [
    (["response", "--zeta", "-0.1"], "zeta (damping ratio) must be in [0, 1), got -0.1"),
    (["example", "--zeta", "1.5"], "--zeta: damping_ratio must be in [0, 1), got 1.5"),
    (["example", "--omega", "2", "1"], "--omega must be a (low, high) pair in [0.01, 100]"),
    (["example", "--rpm", "30000", "3000"],
     "--rpm LO HI must be pinion speeds with LO < HI in [120, 1197174] rpm"),
    (["example", "--rpm", "50", "3000"], "in [120, 1197174] rpm"),
    (["response", "--rpm", "3000", "30000"], "--rpm needs a dimensional pair"),
    (["example", "--max-period", "0"], "--max-period (longest period followed) must be an "
                                       "integer in [1, 64], got 0"),
    (["example", "--torque", "20", "--load", "0.5"], "give either --torque"),
    (["response", "--torque", "20"], "--torque needs a dimensional pair"),
    (["example", "--torque", "-5"], "--torque: torque_pinion must be ≥ 0"),
    (["example", "--load", "-1"], "--load (mean load F = F_mean/(k_mean b)) must be a finite "
                                  "real number ≥ 0"),
    (["example", "--stiffness", "0.7", "0.4"], "--stiffness: stiffness: the sum of |alpha_r| "
                                               "must be < 1"),
    (["example", "--te", "200"], "--te: te[0] = 0.002 m"),
    (["example", "--coast-ratio", "0"], "--coast-ratio: coast_ratio (coast/drive stiffness) "
                                        "must be in [0.001, 1000]"),
    (["example", "--preset", "seed", "--pair", "p.toml"], "give either --preset or --pair"),
    (["response", "--pair", "absent.toml"], "absent.toml: cannot read the gear pair file"),
    (["response", "--te", "1e6", "--no-search"], "te[0]"),  # refused by the computation
])
def test_cli_refuses_bad_input_without_creating_the_output_directory(tmp_path, capsys, argv,
                                                                      needle):
    from hypoidlib.ui import cli
    assert cli.main([*argv, "--out", str(tmp_path / "results" / "run")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hypoid: error: ") and needle in err, err
    assert not (tmp_path / "results").exists()
