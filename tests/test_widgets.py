"""The explorer driven programmatically: controls -> callbacks -> plotted branch."""
import html

import numpy as np
import pytest

import hypoidlib as hl

pytest.importorskip("ipywidgets")


def test_model_explorer_plots_the_frequency_response_of_its_controls():
    ex = hl.explore(hl.Model(zeta=0.05, load=0.1, te=[0.02]), omega=(0.5, 1.5))
    png0 = ex.response_png()
    ex.controls["load"].value = 0.2  # triggers the callback synchronously
    ex.controls["zeta"].value = 0.06
    want = hl.frequency_response(hl.Model(zeta=0.06, load=0.2, te=[0.02]), omega=(0.5, 1.5),
                                 **hl.widgets.WIDGET_CONTINUATION)
    np.testing.assert_array_equal(ex.branch.omega, want.omega)
    np.testing.assert_array_equal(ex.branch.u_max, want.u_max)
    assert [p.omega for p in ex.branch.special_points] == [p.omega for p in want.special_points]
    assert ex.response_png() != png0 and ex.message.value == ""
    # no period doubling here: nothing more to draw before the search, every stage timed
    assert len(ex.diagram.branches) == 1
    assert list(ex.last_update_seconds) == ["period 1", "orbit", "period doublings",
                                            "complete"]
    # the picked orbit is the periodic orbit at that frequency
    ex.controls["pick"].value = 0.9
    o = hl.periodic_orbit(ex.model, 0.9)
    assert ex.orbit.u_max == pytest.approx(o.u_max, abs=1e-9)


def test_gear_pair_explorer_units_and_torque():
    gp = hl.presets.seed_hypoid()
    ex = hl.explore(gp, omega=(0.6, 1.2))
    ex.controls["torque"].value = 20.0
    want = hl.frequency_response(
        hl.presets.seed_hypoid(torque_pinion=20.0).model(), omega=(0.6, 1.2),
        **hl.widgets.WIDGET_CONTINUATION)
    np.testing.assert_allclose(ex.branch.u_max, want.u_max, rtol=0, atol=1e-12)
    assert ex.model.load == pytest.approx(want.model.load, rel=1e-14)
    png_eng = ex.response_png()
    ex.controls["units"].value = "nondimensional"
    assert ex.response_png() != png_eng
    ex.overlay_sweep()
    assert ex.sweeps is not None and len(ex.sweeps) == 2
    png_dte = ex.response_png()
    ex.controls["quantity"].value = "mesh force"
    assert ex.response_png() != png_dte and ex.message.value == ""


def test_invalid_value_shows_a_message_and_keeps_the_last_result():
    ex = hl.explore(hl.presets.kahraman_singh_1991(), omega=(0.5, 1.5))
    good = ex.branch
    png = ex.response_png()
    ex.controls["stiffness"].value = 0.9  # with 0.1 + 0.05 the stiffness could vanish
    assert "stiffness" in ex.message.value and "Not updated" in ex.message.value
    assert ex.branch is good and ex.response_png() == png
    ex.controls["stiffness"].value = 0.2
    assert ex.message.value == ""


def test_explore_rejects_other_objects():
    with pytest.raises(ValueError, match="a Model, a GearPair or a GearSystem"):
        hl.explore("not a model")
    # a SystemModel: the sliders move a system's parts, so it takes the GearSystem
    with pytest.raises(ValueError, match="give its GearSystem"):
        hl.explore(hl.SystemModel(hl.presets.seed_driveline()))
    gs = hl.presets.seed_driveline()
    rev = gs.__class__(gs.bodies, gs.shafts, gs.meshes, tuple(reversed(gs.torques)), gs.name)
    with pytest.raises(ValueError, match="list the driving torque first"):
        hl.explore(rev)


def test_a_driveline_explorer_moves_its_parts(tmp_path):
    # a GearSystem: the sliders set its first torque and its mesh's backlash, TE and α₁
    # (the parts' fields); each update is the SystemModel's diagram (periods 1 and 2)
    gs = hl.presets.seed_driveline()
    ex = hl.explore(gs, omega=(0.9, 1.3))
    assert "zeta" not in ex.controls and ex.sweep_button.disabled
    assert ex.system == gs and ex.message.value == ""
    ex.controls["torque"].value = 80.0
    ex.controls["te"].value = 2.0
    want = hl.presets.seed_driveline(torque_pinion=80.0)
    assert [t.value for t in ex.system.torques] == pytest.approx(
        [t.value for t in want.torques], rel=1e-15)
    assert ex.system.meshes[0].te == (2.0e-6,)
    assert ex.system.bodies == gs.bodies and ex.system.shafts == gs.shafts
    ref = hl.frequency_response(hl.SystemModel(ex.system), omega=(0.9, 1.3))
    np.testing.assert_array_equal(ex.branch.omega, ref.omega)
    np.testing.assert_array_equal(ex.branch.u_max, ref.u_max)
    # engineering units: DTE in µm over the pinion's rpm, the orbit in ms and N
    ex.controls["units"].value = "engineering"
    assert "rpm" in ex._response_axes[1].get_xlabel()
    ex.controls["pick"].value = 1.1
    o = hl.periodic_orbit(ex.model, 1.1, guess=ex.orbit.state0)
    assert ex.orbit.u_max == pytest.approx(o.u_max, abs=1e-9)
    assert "µm" in ex.controls["orbit"].options[0][0]
    assert ex._orbit_axes[0].get_xlabel() == "time [ms]"
    # the sweep is the mesh model's batch kernel: refused with a message
    ex.overlay_sweep()
    assert "not built for a system" in html.unescape(ex.message.value)
    # the view as code reproduces the diagram
    ns = {}
    exec(ex.as_code(), ns)
    assert [len(b) for b in ns["diagram"].branches] == [len(b) for b in ex.diagram.branches]
    np.testing.assert_array_equal(ns["diagram"].branches[0].u_max, ex.branch.u_max)
    # the export: the diagram in engineering units, the figures and the code
    import json
    paths = ex.export(tmp_path)
    assert sorted(p.name for p in paths) == ["diagram.csv", "diagram.json", "orbit.png",
                                             "response.png", "view.py"]
    doc = json.loads((tmp_path / "diagram.json").read_text())
    assert doc["model"]["system"]["bodies"][0] == {"name": "input", "inertia": 1e-3}


def test_seed_pair_explorer_draws_the_period_2_branches_and_reports_early_ends():
    ex = hl.explore(hl.presets.seed_hypoid())
    # the period-2 branches grow without bound towards the edges of the unbounded band
    assert "unbounded" in ex.message.value and "Ω* = 1.883144" in ex.message.value
    ex.controls["torque"].value = 30.0
    want = hl.response_diagram(hl.presets.seed_hypoid(torque_pinion=30.0).model(),
                               omega=(0.3, 2.5), **hl.widgets.WIDGET_DIAGRAM)
    assert [b.period for b in ex.diagram.branches] == [b.period for b in want.branches]
    assert 2 in [b.period for b in ex.diagram.branches] and ex.branch is ex.diagram.branches[0]
    early = [b.end_reason for b in ex.diagram.branches
             if any(e is not hl.Status.BOUND for e in b.ends)]
    assert early and all(html.escape(r) in ex.message.value for r in early)
    assert "Not updated" not in ex.message.value
    assert ex.envelope.dte_pp_um is not None and np.all(ex.envelope.dte_pp_um > 0)


def test_orbit_pick_takes_the_stable_period_2_orbit_where_period_1_is_unstable():
    ex = hl.explore(hl.presets.seed_hypoid())
    ex.controls["pick"].value = 2.0
    o = ex.orbit
    assert o.period == 2 and ex.diagram.branches[ex.orbit_branch].period == 2
    assert o.stable and np.all(np.abs(o.multipliers) < 1)
    ref = hl.periodic_orbit(ex.model, 2.0, period=2, guess=o.state0)
    np.testing.assert_allclose(o.state0, ref.state0, rtol=0, atol=1e-8)
    assert "period 2" in ex._orbit_axes[0].get_title()
    p1 = ex.branch
    i = int(np.argmin(np.abs(p1.omega - 2.0)))
    assert not hl.periodic_orbit(ex.model, 2.0, guess=p1.state[i]).stable


def test_coexisting_orbits_are_choosable_and_shown_in_engineering_units(tmp_path):
    # seed pair at 50 N·m, Ω = 0.82: inside the hysteresis band three period-1 orbits coexist
    ex = hl.explore(hl.presets.seed_hypoid())
    ex.controls["pick"].value = 0.82
    options = ex.controls["orbit"].options
    labels = [lab for lab, _ in options]
    assert len(options) == 3 and sum("unstable" in lab for lab in labels) == 1
    assert all("µm" in lab for lab in labels)
    unstable = [j for lab, j in options if "unstable" in lab][0]
    ex.controls["orbit"].value = unstable
    assert not ex.orbit.stable
    k, period, _, _, guess = ex.orbits_at(0.82)[unstable]
    want = hl.periodic_orbit(ex.model, 0.82, period=period, guess=guess)
    assert ex.orbit.u_max == pytest.approx(want.u_max, abs=1e-12)
    axs = ex._orbit_axes
    assert axs[0].get_xlabel() == "time [ms]" and axs[0].get_ylabel() == "DTE [µm]"
    assert "rpm" in axs[0].get_title()
    ex.controls["units"].value = "nondimensional"
    ex.controls["orbit"].value = 0
    assert axs[0].get_ylabel() == "u [-]"
    # copy as code reproduces the view
    ns = {}
    exec(ex.as_code(), ns)
    assert [len(b) for b in ns["diagram"].branches] == [len(b) for b in ex.diagram.branches]
    assert ns["orbit"].u_max == pytest.approx(ex.orbit.u_max, abs=1e-12)
    # export writes the view
    names = sorted(p.name for p in ex.export(tmp_path))
    assert names == ["diagram.csv", "diagram.json", "orbit.png", "response.png", "view.py"]
    assert (tmp_path / "response.png").read_bytes()[:4] == b"\x89PNG"


def test_the_previous_curve_stays_faint_for_comparison():
    ex = hl.explore(hl.Model(zeta=0.05, load=0.1, te=[0.02]), omega=(0.5, 1.5))
    assert ex._previous is None
    ex.controls["load"].value = 0.2
    prev_system, prev_diagram = ex._previous
    assert prev_system.load == 0.1 and prev_diagram.branches[0].model.load == 0.1
    labels = [line.get_label() for line in ex._response_axes[0].get_lines()]
    assert "previous setting (period 1)" in labels


def test_clicking_a_curve_picks_the_orbit_of_that_branch():
    from matplotlib.backend_bases import MouseEvent
    ex = hl.explore(hl.presets.seed_hypoid())
    if ex._canvas is None:
        pytest.skip("ipympl not installed: no interactive canvas")
    # the unstable middle orbit inside the hysteresis band, where the slider alone would
    # show a stable one
    b = ex.diagram.branches[0]
    mid = [i for i in range(len(b)) if not b.stable[i] and 0.80 < b.omega[i] < 0.86]
    i = mid[len(mid) // 2]
    x, y = ex.pixel_of(0, i)
    H = ex._response_fig.bbox.height
    ev = MouseEvent("button_press_event", ex._canvas, x, H - y, button=1)
    ex._canvas.callbacks.process("button_press_event", ev)
    assert ex.controls["pick"].value == pytest.approx(b.omega[i], abs=1e-12)
    assert not ex.orbit.stable and ex.orbit_branch == 0
    want = hl.periodic_orbit(ex.model, b.omega[i], guess=b.state[i])
    np.testing.assert_allclose(ex.orbit.state0, want.state0, atol=1e-9)
    assert "unstable" in ex.controls["orbit"].label
    # a click far from every curve changes nothing
    before = ex.orbit
    ev = MouseEvent("button_press_event", ex._canvas, 5, 5, button=1)
    ex._canvas.callbacks.process("button_press_event", ev)
    assert ex.orbit is before


def test_low_damping_covers_the_whole_range_and_says_where_the_response_is_unbounded():
    ex = hl.explore(hl.presets.seed_hypoid())
    ex.controls["zeta"].value = 0.01  # near the bottom of the slider's range
    b = ex.diagram.branches[0]
    assert b.omega.min() == pytest.approx(0.3) and b.omega.max() == pytest.approx(2.5)
    assert "unbounded" in ex.message.value and "Not updated" not in ex.message.value
    edges = hl.unbounded_band(ex.model).edges
    assert b.unbounded and all(np.min(np.abs(edges - w)) == 0 for w in b.asymptotes)
    assert np.all(b.half_peak_to_peak <= 20.1)  # cut at response_diagram's max_amplitude
    ex.controls["torque"].value = 0.0  # no mean load: floats, or rattles; says which
    assert "no mean load" in ex.message.value


def test_the_explorer_finds_what_the_cli_finds_at_50_and_20_nm():
    # `hypoid example --torque T` computes response_diagram of the seed pair at T with
    # periods ≤ 8 and the attractor search; the explorer shows that diagram, bit for bit
    from test_diagram import assert_same_diagram, assert_same_envelope
    ex = hl.explore(hl.presets.seed_hypoid())
    for torque in (50.0, 20.0):
        ex.controls["torque"].value = torque
        gp = hl.presets.seed_hypoid(torque_pinion=torque)
        assert ex.system == gp  # the sliders did not round the pair's fields
        want = hl.response_diagram(gp, (0.3, 2.5), max_period=8, search=True, progress=False)
        assert_same_diagram(ex.diagram, want)
        assert_same_envelope(ex.envelope, want.envelope(gp, force=False), force=False)
    # at 20 N·m the search adds an isolated period-2 branch growing without bound towards
    # both band edges; its stable part is cut where (u_max − u_min)/2 passes max_amplitude
    # = 20, so the envelope reaches 40 b = 400 µm (b = 10 µm)
    assert [b.period for b in ex.diagram.branches] == [1, 2, 2]
    assert ex.diagram.branches[2].unbounded and ex.diagram.branches[2].stable.any()
    assert ex.system.dte_um(40.0) == pytest.approx(400.0, rel=1e-12)
    assert np.nanmax(ex.envelope.dte_pp_um) > ex.system.dte_um(40.0)
    # the mesh force is integrated only when it is plotted
    assert all(b.mesh_force is None for b in ex.diagram.branches)
    ex.controls["quantity"].value = "mesh force"
    assert_same_envelope(ex.envelope, want.envelope(gp))


def test_the_period_1_branch_and_its_orbit_are_shown_first():
    ex = hl.explore(hl.presets.seed_hypoid())
    events = []
    show, orbit = ex._show_response, ex._draw_orbit
    env_ax = ex._response_axes[1]
    ex._show_response = lambda: (events.append(
        ("response", [b.period for b in ex.diagram.branches],
         any(t.get_text() == hl.widgets.PARTIAL for t in env_ax.texts))), show())
    ex._draw_orbit = lambda orb, k: (events.append(("orbit", orb.period)), orbit(orb, k))
    ex.controls["torque"].value = 20.0
    # the envelope says "so far" until the search has run
    assert events == [("response", [1], True), ("orbit", 1), ("response", [1, 2], True),
                      ("response", [1, 2, 2], False)]
    assert list(ex.last_update_seconds) == ["period 1", "orbit", "period doublings",
                                            "complete"]


def test_export_goes_outside_the_repository_and_writes_the_cli_files(tmp_path, monkeypatch):
    from hypoidlib.ui.cli import main
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    ex = hl.explore(hl.presets.seed_hypoid())
    paths = ex.export()  # default: ~/hypoidlib_exports
    assert all(p.parent == tmp_path / "home" / "hypoidlib_exports" for p in paths)
    assert main(["example", "--out", str(tmp_path / "cli")]) == 0
    # the same diagram and the same mesh forces: the same CSV as the hypoid command's
    (cli,) = [p.read_bytes() for p in (tmp_path / "cli").glob("*_response_diagram.csv")]
    assert (tmp_path / "home" / "hypoidlib_exports" / "diagram.csv").read_bytes() == cli


def test_the_explorer_takes_settings_as_the_diagram_does():
    # the explorer's diagram is response_diagram(model, omega, settings=...): the same
    # branches bit for bit, the view as code names them, and bad settings are refused
    m = hl.Model(zeta=0.05, load=0.1, te=[0.1])
    coarse = hl.DEFAULT_SETTINGS.replace(ds=0.05, ds_max=0.1)
    ex = hl.explore(m, omega=(0.5, 1.5), settings={1: coarse})
    want = hl.response_diagram(m, omega=(0.5, 1.5), progress=False, settings={1: coarse})
    assert len(ex.diagram.branches) == len(want.branches)
    for a, b in zip(ex.diagram.branches, want.branches):
        np.testing.assert_array_equal(a.omega, b.omega)
        np.testing.assert_array_equal(a.state, b.state)
    assert ex.diagram.branches[0].settings is coarse
    with pytest.raises(TypeError, match="settings"):
        hl.explore(m, settings="fine")


def test_orbits_at_a_frequency_are_the_branches_orbits_there():
    seed = hl.presets.seed_hypoid()
    ex = hl.explore(seed)
    choices = ex.orbits_at(0.82)  # inside the hysteresis band of period 1
    p1 = [c for c in choices if c[0] == 0]
    assert len(p1) == 3 and [c[2] for c in p1].count(True) == 2
    for (k, period, stable, pp, state), o in zip(p1, ex.diagram.branches[0].at(0.82)):
        assert stable == o.stable and pp == o.u_max - o.u_min
        np.testing.assert_array_equal(state, o.state)
    k, state = ex.stable_guess(0.82)
    assert max(c[3] for c in choices if c[2]) == max(
        o.u_max - o.u_min for b in ex.diagram.branches for o in b.at(0.82) if o.stable)
    assert any(np.array_equal(state, c[4]) for c in choices if c[2] and c[0] == k)
