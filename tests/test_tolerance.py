"""Tolerance studies: reproducible draws; each sample's peaks and events are those of its
own frequency response (recomputed independently here); bad input is refused."""
import dataclasses
import re

import numpy as np
import pytest

import hypoidlib as hl

GP = hl.presets.seed_hypoid()
VARY = {"te": ("normal", 1.0e-6, 0.15e-6), "torque_pinion": ("uniform", 20.0, 80.0),
        "damping_ratio": ("uniform", 0.04, 0.06)}


@pytest.fixture(scope="module")
def study():
    return hl.tolerance_study(GP, samples=4, vary=VARY, seed=7, progress=False, speeds=120,
                              diagram=False)


def test_the_study_is_reproducible_and_the_seed_matters(study):
    again = hl.tolerance_study(GP, samples=4, vary=VARY, seed=7, progress=False, speeds=120,
                               diagram=False)
    assert np.array_equal(again.peak_dte_um, study.peak_dte_um)
    assert np.array_equal(again.contact_loss, study.contact_loss)
    other = hl.tolerance_study(GP, samples=2, vary=VARY, seed=8, progress=False, speeds=10,
                               diagram=False)
    assert not np.array_equal(other.values["te"], study.values["te"][:2])
    # the draws follow numpy's default_rng(seed) in the order of vary
    rng = np.random.default_rng(7)
    assert study.values["te"] == pytest.approx(rng.normal(1e-6, 0.15e-6, 4), rel=1e-15)
    assert study.values["torque_pinion"] == pytest.approx(rng.uniform(20, 80, 4), rel=1e-15)


def test_each_sample_is_its_own_frequency_response(study):
    assert not study.failed
    for i in range(len(study)):
        pair = dataclasses.replace(GP, te=[study.values["te"][i]],
                                   torque_pinion=study.values["torque_pinion"][i],
                                   damping_ratio=study.values["damping_ratio"][i])
        br = hl.frequency_response(pair.model(), omega=(0.3, 2.5), max_amplitude=10.0)
        st = br.stable
        # the peak: the largest over the stable branch points, the grid readings and the
        # located folds and period doublings that end a stable run
        ends = [p.u_max - p.u_min for p in br.special_points
                if p.kind in ("fold", "period-doubling") and
                (br.stable[p.index - 1] or br.stable[min(p.index, len(br) - 1)])]
        dte = max(np.max(br.u_max[st] - br.u_min[st]), *ends)
        assert study.peak_dte_um[i] == pytest.approx(
            max(pair.dte_um(dte), np.nanmax(study.reading("dte_pp_um")[i])), rel=1e-12)
        # the force over every stable branch point (integrated here) is at most the peak,
        # which exceeds the largest of them by no more than the grid readings' and the
        # located ends' excess (within 1 % on this smooth resonance)
        force = br.mesh_force_extremes()[st, 0].max() * pair.force_scale
        assert force * (1 - 1e-12) <= study.peak_force_n[i] <= force * 1.01
        assert study.peak_force_n[i] >= np.nanmax(study.reading("force_max_n")[i])
        # a jump exactly between the folds (away from the fold frequencies by 1e-3)
        folds = sorted(p.omega for p in br.folds())
        assert len(folds) % 2 == 0
        inside = np.zeros(len(study.omega), bool)
        for a, b in zip(folds[::2], folds[1::2]):
            inside |= (study.omega > a) & (study.omega < b)
        far = np.all([np.abs(study.omega - w) > 1e-3 for w in folds], axis=0) \
            if folds else np.ones(len(study.omega), bool)
        assert np.array_equal(study.jump[i][far], inside[far])
    for ev in ("jump", "contact_loss", "back_flank"):
        p = study.probability(ev)
        assert p.shape == study.rpm.shape and np.all((p >= 0) & (p <= 1))
    # at 20–80 N·m, above the no-separation window 10.2–18.7 N·m of the seed pair's map
    # (notebook 10), the resonance loses contact in every sample
    assert study.probability("contact_loss").max() == 1.0


def test_tolerance_study_refuses_bad_input():
    with pytest.raises(ValueError, match="gear_pair must be a GearPair"):
        hl.tolerance_study(GP.model(), vary=VARY)
    with pytest.raises(ValueError, match="vary must be a non-empty dict"):
        hl.tolerance_study(GP, vary={})
    with pytest.raises(ValueError, match="unknown parameter 'mass'"):
        hl.tolerance_study(GP, vary={"mass": ("normal", 1, 0.1)})
    with pytest.raises(ValueError, match="distribution must be one of"):
        hl.tolerance_study(GP, vary={"te": ("gamma", 1, 0.1)})
    with pytest.raises(ValueError, match="uniform needs low < high"):
        hl.tolerance_study(GP, vary={"te": ("uniform", 2e-6, 1e-6)})
    with pytest.raises(ValueError, match=r"vary\['backlash'\] drew .* backlash must be"):
        hl.tolerance_study(GP, vary={"backlash": ("normal", 0.0, 1e-6)}, samples=20)
    with pytest.raises(ValueError, match="samples"):
        hl.tolerance_study(GP, vary=VARY, samples=0)


def test_with_the_response_diagram_the_peaks_can_only_grow():
    # the envelope over every attractor of the diagram (period 1 and the period-2 branches)
    # contains the period-1 branch: its peaks are at least those of the period-1 study
    kw = dict(samples=2, vary=VARY, seed=7, progress=False, speeds=120)
    p1 = hl.tolerance_study(GP, diagram=False, **kw)
    full = hl.tolerance_study(GP, **kw)
    assert not full.failed
    assert np.all(full.peak_dte_um >= p1.peak_dte_um * (1 - 1e-12))
    assert np.all(full.peak_force_n >= p1.peak_force_n * (1 - 1e-12))


def test_responses_beyond_the_amplitude_bound_are_flagged_not_capped():
    # TE of 25–35 µm on 20 µm of backlash: the resonance exceeds max_amplitude; its peak is
    # unbounded (+inf), not the bound, and the speeds it skipped are not counted
    st = hl.tolerance_study(GP, samples=3, vary={"te": ("uniform", 2.5e-5, 3.5e-5)},
                            speeds=23, progress=False, diagram=False)
    assert np.all(np.isinf(st.peak_dte_um)) and len(st.notes) == 3
    assert all("exceeds max_amplitude" in n for n in st.notes)
    assert not st.covered.all() and np.isnan(st.probability("contact_loss")).any()
    assert "3 beyond max_amplitude" in st.summary()
    assert np.all(np.isinf(st.quantiles()["peak_dte_um"]))


def test_samples_without_an_answer_are_failed_with_the_reason():
    st = hl.tolerance_study(GP, samples=2, vary={"damping_ratio": ("normal", 0.0, 0.0)},
                            speeds=10, progress=False, diagram=False)
    assert st.failed == [0, 1] and "no stable orbit" in st.notes[0]
    assert np.all(np.isnan(st.probability("jump"))) and "no sample computed" in st.summary()
    assert st.rows()[0]["jump_anywhere"] is None
    import scipy.stats
    with pytest.raises(ValueError, match="must be frozen"):
        hl.tolerance_study(GP, vary={"te": scipy.stats.norm})
    with pytest.raises(ValueError, match=r"q must be quantiles in \[0, 1\]"):
        st.quantiles(q=2)


def test_a_study_in_local_worker_processes_equals_in_process(tmp_path):
    # workers=2: the samples' chunks in two spawned processes, the same compiled code:
    # every array of the study, and the streamed rows, are identical to this process's
    gp = hl.presets.seed_hypoid()
    vary = {"te": ("normal", 1.0e-6, 0.15e-6), "torque_pinion": ("uniform", 20.0, 80.0)}
    kw = dict(samples=10, vary=vary, seed=3, progress=False, speeds=50)
    here = hl.tolerance_study(gp, rows_to=tmp_path / "here.csv", **kw)
    there = hl.tolerance_study(gp, rows_to=tmp_path / "there.csv", workers=2, **kw)
    for name in ("peak_dte_um", "peak_force_n", "per_speed", "flags", "mean_force_n"):
        assert np.array_equal(getattr(here, name), getattr(there, name), equal_nan=True), name
    assert here.notes == there.notes and here.failed == there.failed
    assert (tmp_path / "here.csv").read_bytes() == (tmp_path / "there.csv").read_bytes()


@pytest.mark.parametrize("bad", [0, -1, 2.0, True, "2", 10_000])
def test_bad_worker_counts_are_refused(bad):
    gp = hl.presets.seed_hypoid()
    with pytest.raises(ValueError, match="workers must be None .this process. or a number"):
        hl.tolerance_study(gp, samples=2, vary={"te": ("normal", 1e-6, 1e-7)}, workers=bad)


# A tolerance study of a GearSystem: the parts' fields scattered (model.axes.SystemAxis)

DRIVELINE_VARY = {"mesh.te": ("normal", 1.0e-6, 0.15e-6),
                  "input shaft.stiffness": ("normal", 4.879e4, 4.0e3),
                  "torque": ("uniform", 40.0, 60.0)}


def test_system_axes_set_the_parts_fields():
    from hypoidlib.model.axes import system_axis
    gs = hl.presets.seed_driveline()
    g = system_axis("torque").set(gs, 80.0)
    assert [t.value for t in g.torques] == pytest.approx([80.0, gs.torques[1].value * 1.6],
                                                         rel=1e-15)
    assert system_axis("input shaft.stiffness").set(gs, 6e4).shafts[0].stiffness == 6e4
    m = system_axis("mesh.te[1]").set(gs, 2e-7).meshes[0]
    assert m.te == (1e-6, 2e-7) and m.te_phase == (0.0, 0.0)
    assert system_axis("mesh.backlash").get(gs) == gs.meshes[0].backlash
    for bad, why in (("nope.x", "no part named 'nope'"),
                     ("mesh.foo", "has no number field 'foo'; its fields: radius_pinion"),
                     ("torque2", "must be 'torque' or '<part>.<field>'"),
                     ("mesh.backlash[1]", "only te, stiffness_variation, radius_variation"),
                     ("mesh.name", "has no number field 'name'"),
                     ("mesh.contact", "has no number field 'contact'"),
                     ("mesh.te[01]", "without leading zeros"),
                     ("mesh.te[64]", "must be below 64")):
        with pytest.raises(ValueError, match=why):
            system_axis(bad).set(gs, 1.0)
    with pytest.raises(ValueError, match="teeth_pinion is a whole number"):
        system_axis("mesh.teeth_pinion").set(gs, 13.5)
    with pytest.raises(ValueError, match="shaft 'input shaft': stiffness"):
        system_axis("input shaft.stiffness").set(gs, -1.0)


def test_a_driveline_study_equals_each_samples_own_response():
    # each sample's readings equal its own response computed here from its parts (the
    # same code path, so exactly); its peak shaft torques are the largest over its stable
    # branch points, and at least the torque the shaft carries on average
    from hypoidlib.analysis.diagram import response_diagram
    from hypoidlib.analysis.readings import speed_readings
    from hypoidlib.analysis.unbounded import unbounded_band
    from hypoidlib.model.axes import system_axis
    from hypoidlib.studies.tolerance import _per_speed
    from hypoidlib.studies.units import SystemUnits
    # the mesh stiffness moves the mesh natural frequency: each sample is read at the
    # study's pinion speeds, that is at its own Ω = rpm / (its rpm per unit Ω)
    gs = hl.presets.seed_driveline()
    vary = dict(DRIVELINE_VARY, **{"mesh.mesh_stiffness": ("uniform", 2.6e8, 2.8e8)})
    st = hl.tolerance_study(gs, omega=(1.0, 1.25), samples=3, vary=vary, seed=1,
                            progress=False, speeds=20)
    assert not st.failed and st.per_speed.shape == (3, len(st.per_speed[0]), 20)
    per_omega = float(SystemUnits(gs).pinion_rpm(1.0))
    for i in range(3):
        system = gs
        for name, v in st.values.items():
            system = system_axis(name).set(system, v[i])
        sm = hl.SystemModel(system)
        scale = per_omega / float(SystemUnits(system).pinion_rpm(1.0))
        assert abs(scale - 1.0) > 1e-2  # the sample's Ω scale differs
        window = (1.0 * scale, 1.25 * scale)
        branches = response_diagram(sm, window, max_period=2, progress=False,
                                    max_amplitude=10.0).branches
        rows = _per_speed(SystemUnits(system), branches,
                          speed_readings(branches, st.omega * scale),
                          unbounded_band(sm, window))
        np.testing.assert_allclose(st.per_speed[i], rows, rtol=1e-12, atol=0)
        applied = abs(system.torques[0].value)
        assert st.shaft_torque_nm["input shaft"][i] >= applied
        assert st.shaft_torque_nm["output shaft"][i] >= abs(system.torques[1].value)
        stable = [(b, k) for b in branches for k in np.flatnonzero(b.stable)]
        b, k = stable[len(stable) // 2]
        lo, hi = sm.loads(float(b.omega[k]), b.state[k], period=b.period).shaft_torque_nm[
            "input shaft"][1::-1]
        assert st.shaft_torque_nm["input shaft"][i] >= max(abs(lo), abs(hi))
    assert st.mean_force_n == pytest.approx([SystemUnits(gs).mean_force * t / 50.0
                                             for t in st.values["torque"]], rel=1e-12)


def test_a_study_refuses_what_it_cannot_read():
    gs = hl.presets.seed_driveline()
    with pytest.raises(ValueError, match="give the GearSystem itself, not its SystemModel"):
        hl.tolerance_study(hl.SystemModel(gs), samples=2, vary=DRIVELINE_VARY)
    soft = dataclasses.replace(gs, meshes=(dataclasses.replace(gs.meshes[0],
                                                               coast_ratio=0.5),))
    with pytest.raises(ValueError, match="needs its mesh's unbounded band.*coast_ratio = 1"):
        hl.tolerance_study(soft, samples=2, vary=DRIVELINE_VARY)
    with pytest.raises(ValueError, match="vary: parameter 'pinion shaft.stiffness': no part"):
        hl.tolerance_study(gs, samples=2, vary={"pinion shaft.stiffness": ("normal", 1, 0.1)})
    with pytest.raises(ValueError, match="vary\\['input shaft.stiffness'\\] drew"):
        hl.tolerance_study(gs, samples=20, vary={"input shaft.stiffness":
                                                 ("normal", 1e3, 2e3)})
    with pytest.raises(ValueError, match="vary: 'mesh.te' and 'mesh.te.0.' are the same"):
        hl.tolerance_study(gs, samples=2, vary={"mesh.te": ("normal", 1e-6, 1e-7),
                                                "mesh.te[0]": ("normal", 5e-6, 1e-7)})
    # draws valid one by one but not together, or that no study can read, are refused
    # before any sample is computed, naming the sample and its values
    for vary, why in (({"mesh.stiffness_variation[0]": ("uniform", 0.5, 0.6),
                        "mesh.stiffness_variation[1]": ("uniform", 0.45, 0.49)}, "Σ|α_r| < 1"),
                      ({"torque": ("uniform", -55.0, -45.0)}, "drive flank"),
                      ({"mesh.damping": ("uniform", 1e6, 1.1e6)}, "overdamped"),
                      ({"mesh.coast_ratio": ("uniform", 0.5, 0.6)}, "coast_ratio = 1")):
        with pytest.raises(ValueError, match=f"vary: sample 0 drew .*{re.escape(why)}"):
            hl.tolerance_study(gs, samples=3, vary=vary)
    rev = dataclasses.replace(gs, torques=tuple(reversed(gs.torques)))
    with pytest.raises(ValueError, match="list the driving torque first"):
        hl.operating_map(rev, omega=(0.95, 1.2), torque=(30.0, 70.0))
