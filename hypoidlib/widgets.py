"""Interactive explorer for JupyterLab (notebook 08): ``explore(model_or_gear_pair)``.

Sliders for damping, mean load (or pinion torque), stiffness variation, TE, backlash, coast
ratio and the frequency range; the frequency response is recomputed by continuation when a
slider is released (``continuous_update=False`` debounces dragging); a button overlays the
up/down swept response; a frequency slider picks the orbit shown below (time history, phase
portrait with the contact boundaries, spectrum, multipliers).  Invalid values or a failed
continuation show a message in the widget and keep the last good result on screen.
Figures are rendered to PNG ``Image`` widgets, so no interactive matplotlib backend is needed.
"""
from __future__ import annotations

import io
import time
from dataclasses import replace

import numpy as np

from .continuation import ContinuationError
from .model import GearPair, Model
from .response import frequency_response
from .shooting import ShootingError, periodic_orbit
from .sweep import sweep

__all__ = ["explore", "Explorer", "WIDGET_CONTINUATION"]

# coarser than the library default (fewer points, same located special points): live updates
WIDGET_CONTINUATION = dict(ds_max=0.1, max_angle=0.3)


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=72)
    return buf.getvalue()


class Explorer:
    """The explorer's state and widgets; ``.widget`` is the layout (displayed by Jupyter)."""

    def __init__(self, system, omega=(0.3, 2.5)):
        import ipywidgets as W
        self.gear_pair = system if isinstance(system, GearPair) else None
        if self.gear_pair is None and not isinstance(system, Model):
            raise ValueError("explore() takes a Model or a GearPair, got "
                             f"{type(system).__name__}")
        self._base = system
        m = self.model_for(system)
        lo, hi = omega
        style = {"description_width": "150px"}
        lay = W.Layout(width="420px")
        sl = dict(continuous_update=False, style=style, layout=lay)
        c = {}
        c["zeta"] = W.FloatSlider(value=m.zeta, min=0.005, max=0.3, step=0.005,
                                  description="damping ratio ζ", readout_format=".3f", **sl)
        if self.gear_pair is not None:
            g = self.gear_pair
            c["torque"] = W.FloatSlider(value=g.torque_pinion, min=0.0, max=400.0, step=1.0,
                                        description="pinion torque [N·m]", **sl)
            c["backlash"] = W.FloatSlider(value=g.backlash * 1e6, min=2.0, max=200.0, step=1.0,
                                          description="backlash 2b [µm]", **sl)
            c["te"] = W.FloatSlider(value=(g.te[0] if g.te else 0.0) * 1e6, min=0.0, max=10.0,
                                    step=0.1, description="TE amplitude [µm]", **sl)
        else:
            c["load"] = W.FloatSlider(value=m.load, min=0.0, max=5.0, step=0.01,
                                      description="mean load F", **sl)
            c["te"] = W.FloatSlider(value=m.te[0] if m.te else 0.0, min=0.0, max=0.6,
                                    step=0.005, description="TE ε₁ = e₁/b", readout_format=".3f",
                                    **sl)
        c["stiffness"] = W.FloatSlider(value=m.stiffness[0] if m.stiffness else 0.0, min=0.0,
                                       max=0.9, step=0.01, description="stiffness variation α₁",
                                       **sl)
        c["coast_ratio"] = W.FloatSlider(value=m.coast_ratio, min=0.1, max=3.0, step=0.05,
                                         description="coast/drive ratio κ_c", **sl)
        c["omega"] = W.FloatRangeSlider(value=(lo, hi), min=0.1, max=4.0, step=0.05,
                                        description="frequency range Ω", **sl)
        c["units"] = W.ToggleButtons(options=["nondimensional", "engineering"],
                                     value="engineering" if self.gear_pair else "nondimensional",
                                     description="units", style=style)
        if self.gear_pair is None:
            c["units"].disabled = True
        c["quantity"] = W.ToggleButtons(options=["DTE", "mesh force"], value="DTE",
                                        description="plot", style=style)
        c["pick"] = W.FloatSlider(value=0.5 * (lo + hi), min=lo, max=hi, step=0.005,
                                  description="orbit at Ω", readout_format=".3f", **sl)
        self.controls = c
        self.sweep_button = W.Button(description="overlay up/down sweep", icon="line-chart")
        self.message = W.HTML(value="")
        self.timing = W.HTML(value="")
        self.response_image = W.Image(format="png")
        self.orbit_image = W.Image(format="png")
        self.branch = None
        self.sweeps = None
        self.orbit = None
        self.model = m
        for k in ("zeta", "torque", "backlash", "load", "te", "stiffness", "coast_ratio",
                  "omega"):
            if k in c:
                c[k].observe(self._on_change, names="value")
        c["units"].observe(lambda ch: self.redraw(), names="value")
        c["quantity"].observe(lambda ch: self.redraw(), names="value")
        c["pick"].observe(lambda ch: self.show_orbit(), names="value")
        self.last_update_seconds = (0.0, 0.0)  # (response shown, orbit shown) after a change
        self.sweep_button.on_click(lambda b: self.overlay_sweep())
        left = W.VBox([c[k] for k in ("zeta", "torque", "load", "backlash", "te", "stiffness",
                                      "coast_ratio", "omega") if k in c]
                      + [c["units"], c["quantity"], self.sweep_button, self.message,
                         self.timing])
        self.widget = W.VBox([W.HBox([left, self.response_image]),
                              W.HBox([c["pick"]]), self.orbit_image])
        self.update()

    # -- model from controls ---------------------------------------------------------------
    @staticmethod
    def model_for(system):
        return system.model() if isinstance(system, GearPair) else system

    def current_system(self):
        c = self.controls
        alpha = c["stiffness"].value
        if self.gear_pair is not None:
            g = self.gear_pair
            return replace(g, damping_ratio=c["zeta"].value, damping=None,
                           torque_pinion=c["torque"].value,
                           backlash=c["backlash"].value * 1e-6,
                           te=[c["te"].value * 1e-6] + list(g.te[1:]),
                           stiffness_variation=[alpha] + list(g.stiffness_variation[1:]),
                           coast_ratio=c["coast_ratio"].value)
        m = self._base
        return m.replace(zeta=c["zeta"].value, load=c["load"].value,
                         te=[c["te"].value] + list(m.te[1:]),
                         stiffness=[alpha] + list(m.stiffness[1:]),
                         coast_ratio=c["coast_ratio"].value)

    # -- callbacks ---------------------------------------------------------------------------
    def _on_change(self, change):
        self.update()

    def _fail(self, err):
        self.message.value = (f"<span style='color:#b00020'><b>Not updated:</b> {err}</span>"
                              " — showing the last good result.")

    def update(self):
        """Recompute the frequency response for the current controls."""
        t0 = time.perf_counter()
        try:
            system = self.current_system()
            model = self.model_for(system)
            lo, hi = self.controls["omega"].value
            br = frequency_response(model, omega=(lo, hi), **WIDGET_CONTINUATION)
        except (ValueError, ShootingError, ContinuationError) as e:
            self._fail(e)
            return False
        self.system, self.model, self.branch, self.sweeps = system, model, br, None
        pick = self.controls["pick"]
        with pick.hold_trait_notifications():
            pick.min, pick.max = min(lo, pick.min), max(hi, pick.max)
            pick.value = min(max(pick.value, lo), hi)
            pick.min, pick.max = lo, hi
        self.message.value = ""
        t1 = time.perf_counter()
        self.redraw()  # the response reaches the browser first, the orbit panel follows
        t2 = time.perf_counter()
        self.show_orbit(redraw=False)
        self.timing.value = (f"<small>continuation {1e3 * (t1 - t0):.0f} ms, response shown "
                             f"after {1e3 * (t2 - t0):.0f} ms; {len(br)} points, "
                             f"{len(br.special_points)} special points</small>")
        self.last_update_seconds = (t2 - t0, time.perf_counter() - t0)
        return True

    def overlay_sweep(self):
        lo, hi = self.controls["omega"].value
        try:
            self.sweeps = sweep(self.model, np.linspace(lo, hi, 111), direction="both")
        except ValueError as e:
            self._fail(e)
            return
        self.redraw()

    def _engineering(self):
        return self.controls["units"].value == "engineering" and self.gear_pair is not None

    def redraw(self):
        from matplotlib.figure import Figure

        from .plotting import plot_branch, plot_sweep
        br = self.branch
        if getattr(self, "_response_fig", None) is None:
            self._response_fig = Figure(figsize=(6.4, 4.2))
            self._response_ax = self._response_fig.add_subplot()
        fig, ax = self._response_fig, self._response_ax
        ax.cla()
        gp = self.system if isinstance(getattr(self, "system", None), GearPair) else None
        eng = self._engineering() and gp is not None
        x = "rpm" if eng else "omega"
        force = self.controls["quantity"].value == "mesh force"
        if force:  # dynamic mesh force from the orbits' time histories (computed on demand)
            q = "force_max_n" if eng else "mesh_force_max"
        else:
            q = "dte_pp_um" if eng else "half_peak_to_peak"
        plot_branch(br, ax=ax, quantity=q, x=x, gear_pair=gp, color="C0", label="period 1")
        for sw in () if force else (self.sweeps or ()):
            plot_sweep(sw, ax=ax, quantity=q, x=x, gear_pair=gp, color="0.5")
        ax.axvline((gp.pinion_rpm(self.controls["pick"].value) if eng
                    else self.controls["pick"].value), color="C3", lw=0.8, ls=":")
        ax.set_title("solid stable, dashed unstable, ○ fold, □ period doubling", fontsize=9)
        fig.subplots_adjust(left=0.12, right=0.97, bottom=0.13, top=0.92)
        self.response_image.value = _png(fig)

    def show_orbit(self, redraw=True):
        """Orbit at the picked frequency (closest branch point as the Newton guess); with
        ``redraw`` also moves the frequency marker on the response."""
        br = self.branch
        w = float(self.controls["pick"].value)
        i = int(np.argmin(np.abs(br.omega - w)))
        try:
            orb = periodic_orbit(self.model, w, guess=br.state[i])
        except (ValueError, ShootingError) as e:
            self._fail(e)
            return
        self.orbit = orb
        tau, u, du, k = orb.time_history(periods=2)
        x = u[:-1] - u[:-1].mean()
        amp = 2 * np.abs(np.fft.rfft(x)) / len(x)
        if getattr(self, "_orbit_fig", None) is None:
            self._build_orbit_figure()
        a = self._orbit_artists
        a["u"].set_data(tau * w / (2 * np.pi), u)
        a["phase"].set_data(u, du)
        a["spec"].set_data(np.arange(len(amp)) / 2, amp + 1e-16)
        a["mu"].set_data(orb.multipliers.real, orb.multipliers.imag)
        axs = self._orbit_axes
        for ax in axs[:2]:
            ax.relim()
            ax.autoscale_view()
        axs[0].set_title(f"Ω = {w:.3f}: {orb.regime}")
        axs[3].set_title("stable" if orb.stable else "unstable")
        r = max(1.1, 1.1 * float(np.max(np.abs(orb.multipliers))))
        axs[3].set_xlim(-r, r)
        axs[3].set_ylim(-r, r)
        self.orbit_image.value = _png(self._orbit_fig)
        if redraw:
            self.redraw()

    def _build_orbit_figure(self):
        """Figure and artists of the orbit panel, created once and updated in place (a new
        figure per update would cost most of the update time)."""
        from matplotlib.figure import Figure
        fig = Figure(figsize=(12, 3.0))
        axs = fig.subplots(1, 4)
        art = {"u": axs[0].plot([], [])[0], "phase": axs[1].plot([], [])[0],
               "spec": axs[2].semilogy([1], [1])[0]}
        axs[0].set(xlabel="mesh cycles [-]", ylabel="u [-]")
        for b in (-1, 1):
            axs[1].axvline(b, color="k", lw=0.6, ls="--")
        axs[1].set(xlabel="u [-]", ylabel="u' [-]", title="phase portrait")
        axs[2].set(xlim=(0, 5), ylim=(1e-6, 10), xlabel="mesh order [-]", ylabel="|U| [-]",
                   title="spectrum")
        from matplotlib.ticker import LogLocator, NullLocator
        axs[2].yaxis.set_major_locator(LogLocator(numticks=4))
        axs[2].yaxis.set_minor_locator(NullLocator())  # minor log ticks cost drawing time
        th = np.linspace(0, 2 * np.pi, 200)
        axs[3].plot(np.cos(th), np.sin(th), "k-", lw=0.8)
        art["mu"] = axs[3].plot([], [], "x", ms=8)[0]
        axs[3].set_aspect("equal")
        axs[3].set(xlabel="Re μ", ylabel="Im μ")
        fig.subplots_adjust(left=0.05, right=0.99, bottom=0.18, top=0.88, wspace=0.35)
        self._orbit_fig, self._orbit_axes, self._orbit_artists = fig, axs, art

    def _ipython_display_(self):
        from IPython.display import display
        display(self.widget)


def explore(system, omega=(0.3, 2.5)) -> Explorer:
    """Interactive frequency-response explorer for a ``Model`` or a ``GearPair``."""
    return Explorer(system, omega=omega)
