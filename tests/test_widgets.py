"""The explorer driven programmatically: controls -> callbacks -> plotted branch."""
import numpy as np
import pytest

import hypoidlib as hl

pytest.importorskip("ipywidgets")


def test_model_explorer_plots_the_frequency_response_of_its_controls():
    ex = hl.explore(hl.Model(zeta=0.05, load=0.1, te=[0.02]), omega=(0.5, 1.5))
    png0 = ex.response_image.value
    ex.controls["load"].value = 0.2  # triggers the callback synchronously
    ex.controls["zeta"].value = 0.06
    want = hl.frequency_response(hl.Model(zeta=0.06, load=0.2, te=[0.02]), omega=(0.5, 1.5),
                                 **hl.widgets.WIDGET_CONTINUATION)
    np.testing.assert_array_equal(ex.branch.omega, want.omega)
    np.testing.assert_array_equal(ex.branch.u_max, want.u_max)
    assert [p.omega for p in ex.branch.special_points] == [p.omega for p in want.special_points]
    assert ex.response_image.value != png0 and ex.message.value == ""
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
    png_eng = ex.response_image.value
    ex.controls["units"].value = "nondimensional"
    assert ex.response_image.value != png_eng
    ex.overlay_sweep()
    assert ex.sweeps is not None and len(ex.sweeps) == 2
    png_dte = ex.response_image.value
    ex.controls["quantity"].value = "mesh force"
    assert ex.response_image.value != png_dte and ex.message.value == ""


def test_invalid_value_shows_a_message_and_keeps_the_last_result():
    ex = hl.explore(hl.presets.kahraman_singh_1991(), omega=(0.5, 1.5))
    good = ex.branch
    png = ex.response_image.value
    ex.controls["stiffness"].value = 0.9  # with 0.1 + 0.05 the stiffness could vanish
    assert "stiffness" in ex.message.value and "Not updated" in ex.message.value
    assert ex.branch is good and ex.response_image.value == png
    ex.controls["stiffness"].value = 0.2
    assert ex.message.value == ""


def test_explore_rejects_other_objects():
    with pytest.raises(ValueError, match="Model or a GearPair"):
        hl.explore("not a model")
