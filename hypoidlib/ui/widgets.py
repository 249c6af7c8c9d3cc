"""Interactive explorer for JupyterLab (notebook 08): ``explore(model_or_gear_pair)``, or a
``GearSystem`` (notebook 12: the sliders move its first torque and its mesh's backlash, TE
and stiffness variation; the diagram is its ``SystemModel``'s to period 2, without the sweep).

Sliders for damping, mean load (or pinion torque), stiffness variation, TE, backlash, coast
ratio and the frequency range; when a slider is released (``continuous_update=False``
debounces dragging) the response diagram is recomputed: every branch and attractor, as
``response_diagram`` with its defaults (``WIDGET_DIAGRAM``; what the ``hypoid`` command
computes), drawn above the envelope of the stable attractors.  It is drawn as it grows: the
period-1 branch first (with its orbit), then the branches born at its period doublings, then
what the attractor search adds.  A button overlays the up/down swept response.  The orbit
shown below (time history with the mesh force, phase portrait with the contact boundaries,
spectrum, multipliers; in µm, ms and N with a gear pair) is picked by clicking a curve of the
response (the orbit of that branch at that point), or by the frequency slider and the orbit
menu, which lists every coexisting orbit there (default: the stable one of the largest
response).  Branches that end before the frequency bound are reported in the message area;
invalid values or a failed continuation show a message there and keep the last good result on
screen (or, after period 1 was shown, the branches found so far).  The response figure is an ipympl canvas (chosen over
bqplot because every figure of the library is matplotlib: the same plotting code draws the
notebooks, the exports and the explorer, and ipympl delivers matplotlib's pick events to
Python); both figures are also rendered to PNG (export, ``snapshot()`` for saved notebooks).
Exports go to the directory in the "export to" box (default ``~/hypoidlib_exports``, outside
the repository).
"""
from __future__ import annotations

import html
import io
import re
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..solvers.continuation import ContinuationError, Status, settings_per_level
from ..analysis.diagram import response_diagram
from ..model.axes import system_axis
from ..model.mesh import GearPair, Model
from ..model.system import GearSystem
from ..studies.units import SystemUnits
from ..solvers.shooting import ShootingError, periodic_orbit
from ..analysis.sweep import sweep

__all__ = ["explore", "Explorer", "WIDGET_DIAGRAM", "WIDGET_CONTINUATION"]

# the explorer's diagram is response_diagram(model, omega, **WIDGET_DIAGRAM): its defaults, the
# diagram of the hypoid command (period doublings up to period 8, the attractor search)
WIDGET_DIAGRAM = dict(progress=False)
# a GearSystem's: period 1 and the period-2 branches of its doublings (its attractor search
# integrates the whole system, seconds per update)
WIDGET_SYSTEM_DIAGRAM = dict(progress=False, max_period=2, search=False)
# response_diagram continues with the library defaults, so the explorer's period-1 branch is
# frequency_response(model, omega, **WIDGET_CONTINUATION)
WIDGET_CONTINUATION = {}
DEFAULT_EXPORT_DIR = Path("~") / "hypoidlib_exports"  # outside any repository
# short y labels of the envelope panel
_ENVELOPE_YLABEL = {"dte_pp": "envelope p-p DTE [-]", "dte_pp_um": "envelope p-p DTE [µm]",
                    "force_max": "envelope max force / (k b) [-]",
                    "force_max_n": "envelope max force [N]"}


PNG_DPI = 100  # crisp on screen; the figures are sized for it
LIVE_PNG = {"compress_level": 1}  # the live orbit panel: fast zlib (about 10 ms less)


def _png(fig, **pil_kwargs) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=PNG_DPI, pil_kwargs=pil_kwargs or None)
    return buf.getvalue()


def _clear(ax, keep=()):
    """Remove what the last drawing put on ``ax`` except ``keep`` and rescale from the
    rest (what ``ax.cla()`` does for the data, without rebuilding the axes)."""
    for a in (*ax.lines, *ax.patches, *ax.collections, *ax.texts):
        if not any(a is k for k in keep):
            a.remove()
    if ax.legend_ is not None:
        ax.legend_.remove()
    ax.relim()
    ax.autoscale(True)


_STYLE = {"description_width": "150px"}  # the controls' label width
_WIDTH = "420px"                         # and their width


_SYSTEM_UNITS = {}  # the SystemUnits of the systems an explorer has shown (derived once)


def _units_of(system):
    """What converts ``system``'s results to engineering units: a GearPair itself, the
    ``SystemUnits`` of a GearSystem, else None."""
    if isinstance(system, GearPair):
        return system
    if isinstance(system, GearSystem):
        if system not in _SYSTEM_UNITS:
            if len(_SYSTEM_UNITS) > 64:
                _SYSTEM_UNITS.clear()
            _SYSTEM_UNITS[system] = SystemUnits(system)
        return _SYSTEM_UNITS[system]
    return None


def _controls(W, m, gear_pair, lo, hi) -> dict:
    """The explorer's sliders and toggles for model ``m`` (in SI units with a gear pair)
    over the frequency range (lo, hi), by name."""
    style, lay = dict(_STYLE), W.Layout(width=_WIDTH)
    sl = dict(continuous_update=False, style=style, layout=lay)
    c = {}
    if isinstance(gear_pair, SystemUnits):  # a system: its first torque and its mesh
        mesh, first = gear_pair.mesh, gear_pair.system.torques[0]
        c["torque"] = W.FloatSlider(value=first.value, min=0.0, max=400.0, step=1.0,
                                    description=f"torque on {first.body} [N·m]", **sl)
        c["backlash"] = W.FloatSlider(value=mesh.backlash * 1e6, min=2.0, max=200.0,
                                      step=1.0, description="backlash 2b [µm]", **sl)
        c["te"] = W.FloatSlider(value=(mesh.te[0] if mesh.te else 0.0) * 1e6, min=0.0,
                                max=10.0, step=0.1, description="TE amplitude [µm]", **sl)
        c["stiffness"] = W.FloatSlider(
            value=mesh.stiffness_variation[0] if mesh.stiffness_variation else 0.0,
            min=0.0, max=0.9, step=0.01, description="stiffness variation α₁", **sl)
        return _common_controls(W, c, gear_pair, lo, hi, style, sl)
    c["zeta"] = W.FloatSlider(value=m.zeta, min=0.005, max=0.3, step=0.005,
                              description="damping ratio ζ", readout_format=".3f", **sl)
    if gear_pair is not None:
        g = gear_pair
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
    return _common_controls(W, c, gear_pair, lo, hi, style, sl)


def _common_controls(W, c, gear_pair, lo, hi, style, sl) -> dict:
    """The frequency range, units, plotted quantity and orbit pick of every explorer."""
    c["omega"] = W.FloatRangeSlider(value=(lo, hi), min=0.1, max=4.0, step=0.05,
                                    description="frequency range Ω", **sl)
    c["units"] = W.ToggleButtons(options=["nondimensional", "engineering"],
                                 value="engineering" if gear_pair else "nondimensional",
                                 description="units", style=style)
    if gear_pair is None:
        c["units"].disabled = True
    c["quantity"] = W.ToggleButtons(options=["DTE", "mesh force"], value="DTE",
                                    description="plot", style=style)
    c["pick"] = W.FloatSlider(value=0.5 * (lo + hi), min=lo, max=hi, step=0.005,
                              description="orbit at Ω", readout_format=".3f", **sl)
    c["orbit"] = W.Dropdown(options=[], description="orbit", style=style,
                            layout=W.Layout(width="560px"))
    return c


class Explorer:
    """The explorer's state and widgets; ``.widget`` is the layout (displayed by Jupyter)."""

    def __init__(self, system, omega=(0.3, 2.5), settings=None):
        import ipywidgets as W
        settings_per_level(settings, 64)  # checked now, not at the first slider move
        self.settings = settings
        if isinstance(system, GearSystem):
            if not len(system.torques) or not system.torques[0].value > 0:
                raise ValueError("explore(): the torque slider moves the system's first torque "
                                 "(every torque scaled alike), which must drive it (> 0): "
                                 "list the driving torque first")
        self.gear_pair = _units_of(system)
        if self.gear_pair is None and not isinstance(system, Model):
            more = (" (for a system of several states give its GearSystem: the sliders move "
                    "its parts)" if hasattr(system, "shooting_map") else "")
            raise ValueError("explore() takes a Model, a GearPair or a GearSystem, got "
                             f"{type(system).__name__}{more}")
        self._base = system
        m = self.model_for(system)
        lo, hi = omega
        c = self.controls = _controls(W, m, self.gear_pair, lo, hi)
        style, lay = dict(_STYLE), W.Layout(width=_WIDTH)
        self._start = {k: w.value for k, w in c.items() if k in ("backlash", "te")}
        self.sweep_button = W.Button(description="up/down sweep", icon="line-chart",
                                     tooltip="overlay the swept response (run-up, run-down)")
        if isinstance(system, GearSystem):  # the sweep is the mesh model's batch kernel
            self.sweep_button.disabled = True
            self.sweep_button.tooltip = "not built for a system of several states"
        self.export_button = W.Button(description="export", icon="download",
                                      tooltip="write CSV, JSON, PNG and the Python code of "
                                              "this view to the 'export to' directory")
        self.export_dir = W.Text(value=str(DEFAULT_EXPORT_DIR), description="export to",
                                 style=style, layout=lay)
        self.code = W.Textarea(value="", description="as code", disabled=False,
                               layout=W.Layout(width="98%", height="150px"), style=style)
        self.message = W.HTML(value="")
        self.rpm_readout = W.HTML(value="")  # the Ω sliders in pinion rpm (a gear pair)
        self.timing = W.HTML(value="")
        self.response_image = W.Image(format="png")
        self.orbit_image = W.Image(format="png")
        self.diagram = self.envelope = self.branch = None
        self.sweeps = None
        self.orbit = self.orbit_branch = None
        self._shown = None  # (model, (Ω, branch, period, guess, units)) of the orbit drawn
        self._stage_shown = None  # the stage of response_diagram drawn last
        self._quiet = False  # set while an update moves the frequency slider
        self.model = m
        # seconds from a change until each stage was shown: "period 1" (the response),
        # "orbit", "period doublings", "complete" (the whole diagram and its envelope)
        self.last_update_seconds = {}
        self._wire()
        self._previous = None  # the last curve before the current one (drawn faint)
        self._build_response_figure()
        self.widget = self._layout(W)
        self.update()

    def _wire(self):
        """Every control's observer and the buttons' handlers."""
        c = self.controls
        for k in ("zeta", "torque", "backlash", "load", "te", "stiffness", "coast_ratio",
                  "omega"):
            if k in c:
                c[k].observe(self._on_change, names="value")
        c["units"].observe(lambda ch: (self.redraw(), self.show_orbit(redraw=False)),
                           names="value")
        c["quantity"].observe(lambda ch: self.redraw(), names="value")
        c["pick"].observe(lambda ch: self._quiet or self.show_orbit(), names="value")
        c["orbit"].observe(self._on_orbit_choice, names="value")
        self.sweep_button.on_click(lambda b: self.overlay_sweep())
        self.export_button.on_click(lambda b: self._export_clicked())

    def _layout(self, W):
        """The explorer's layout: the controls beside the response, the orbit below."""
        c = self.controls
        left = W.VBox([c[k] for k in ("zeta", "torque", "load", "backlash", "te", "stiffness",
                                      "coast_ratio", "omega") if k in c]
                      + [c["units"], c["quantity"],
                         W.HBox([self.sweep_button, self.export_button]), self.export_dir,
                         self.message,
                         self.timing])
        response = self._canvas if self._canvas is not None else self.response_image
        return W.VBox([W.HBox([left, response]),
                       W.HBox([c["pick"], self.rpm_readout, c["orbit"]]),
                       self.orbit_image, self.code])

    # -- model from controls ---------------------------------------------------------------
    @staticmethod
    def model_for(system):
        units = _units_of(system)
        return units.model() if units is not None else system

    def current_system(self):
        c = self.controls
        alpha = c["stiffness"].value
        if isinstance(self._base, GearSystem):
            s, mesh = self._base, self.gear_pair.mesh
            te = self._si("te", mesh.te[0] if mesh.te else 0.0)
            for name, v in (("torque", c["torque"].value),
                            (f"{mesh.name}.backlash", self._si("backlash", mesh.backlash)),
                            (f"{mesh.name}.te", te),
                            (f"{mesh.name}.stiffness_variation", alpha)):
                if name != "torque" or v != s.torques[0].value:
                    s = system_axis(name).set(s, v)
            return s
        if self.gear_pair is not None:
            g = self.gear_pair
            return replace(g, damping_ratio=c["zeta"].value, damping=None,
                           torque_pinion=c["torque"].value,
                           backlash=self._si("backlash", g.backlash),
                           te=[self._si("te", g.te[0] if g.te else 0.0)] + list(g.te[1:]),
                           stiffness_variation=[alpha] + list(g.stiffness_variation[1:]),
                           coast_ratio=c["coast_ratio"].value)
        m = self._base
        return m.replace(zeta=c["zeta"].value, load=c["load"].value,
                         te=[c["te"].value] + list(m.te[1:]),
                         stiffness=[alpha] + list(m.stiffness[1:]),
                         coast_ratio=c["coast_ratio"].value)

    def _si(self, key, value):
        """The pair's ``value`` [m] while the µm slider ``key`` shows what it started with,
        else the slider's value / 1e6 (so the pair is the given one, to the bit, until a
        slider moves)."""
        v = self.controls[key].value
        return value if v == self._start[key] else v / 1e6

    # -- callbacks ---------------------------------------------------------------------------
    def _on_change(self, change):
        self.update()

    def _fail(self, err, shown=False):
        what = ("<b>Incomplete:</b> {e} — showing the branches found before."
                if shown else "<b>Not updated:</b> {e} — showing the last good result.")
        self.message.value = ("<span style='color:#b00020'>"
                              f"{what.format(e=html.escape(str(err)))}</span>")

    def update(self):
        """Recompute the response diagram for the current controls, drawing it as it grows
        (``response_diagram``'s stages: period 1 with its orbit, the period doublings, the
        complete diagram with its envelope)."""
        t0 = time.perf_counter()
        self.last_update_seconds = {}
        try:
            system = self.current_system()
            model = self.model_for(system)
            lo, hi = self.controls["omega"].value
            d = response_diagram(model, omega=(lo, hi), **self._diagram_options(),
                                 settings=self.settings,
                                 on_stage=lambda name, d: self._stage(name, d, system, t0))
        except (ValueError, ShootingError, ContinuationError) as e:
            self._fail(e, shown="period 1" in self.last_update_seconds)
            return False
        return d is self.diagram  # the diagram shown is the one computed

    def _diagram_options(self):
        """``WIDGET_DIAGRAM``, or ``WIDGET_SYSTEM_DIAGRAM`` for a GearSystem."""
        return WIDGET_SYSTEM_DIAGRAM if isinstance(self._base, GearSystem) else WIDGET_DIAGRAM

    def _stage(self, name, d, system, t0):
        """Show a stage of the diagram being computed (``response_diagram``'s on_stage)."""
        if name == "period 1":
            if self.diagram is not None:
                self._previous = (self.system, self.diagram)
            self.system, self.model, self.diagram = system, d.model, d
            self.branch, self.sweeps = d.branches[0], None
            lo, hi = d.omega_range
            pick = self.controls["pick"]
            self._quiet = True
            try:
                with pick.hold_trait_notifications():
                    pick.min, pick.max = min(lo, pick.min), max(hi, pick.max)
                    pick.value = min(max(pick.value, lo), hi)
                    pick.min, pick.max = lo, hi
            finally:
                self._quiet = False
        seconds = self.last_update_seconds
        if name != "period doublings" or len(d.branches) > self._drawn_branches:
            self.envelope = None  # of the diagram as it is now (``_envelope``)
            self._stage_shown = name
            self.message.value = _early_ends(d)
            self.redraw()
        seconds[name] = time.perf_counter() - t0
        if name in ("period 1", "complete"):  # the default orbit may change with the branches
            self.show_orbit(redraw=False)
            seconds.setdefault("orbit", time.perf_counter() - t0)
        self.timing.value = _timing(d, seconds)

    def _envelope(self):
        """The envelope of the diagram shown; the mesh force only when it is plotted."""
        force = self.controls["quantity"].value == "mesh force"
        if self.envelope is None or (force and np.isnan(self.envelope.force_max).all()):
            gp = _units_of(self.system)
            if force:
                self.diagram.mesh_force_extremes()
            self.envelope = self.diagram.envelope(gp, force=force)
        return self.envelope

    def overlay_sweep(self):
        if isinstance(self._base, GearSystem):
            self._fail("the swept response runs the mesh model's batch kernel, which is not "
                       "built for a system of several states")
            return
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
        """Every branch of the diagram (top) and the envelope of the stable attractors; a
        branch that grows without bound runs off the top towards its asymptote."""
        from ..analysis.plotting import axis_values, bounded_envelope_top, bounded_top, \
            plot_sweep, quantity_of
        ax, ax_env = self._response_axes
        marks = self._pick_marks
        for a, mark in zip((ax, ax_env), marks):
            _clear(a, keep=(mark,))
        gp = _units_of(getattr(self, "system", None))
        eng = self._engineering() and gp is not None
        x = "rpm" if eng else "omega"
        force = self.controls["quantity"].value == "mesh force"
        env = self._envelope()
        if force:  # dynamic mesh force from the orbits' time histories (computed on demand)
            q, q_env = ("force_max_n", "force_max_n") if eng else ("mesh_force_max",
                                                                     "force_max")
        else:
            # both panels peak-to-peak (u_max − u_min), as the envelope
            q, q_env = ("dte_pp_um", "dte_pp_um") if eng else ("peak_to_peak", "dte_pp")
        tops = []  # of what must stay in view when a branch runs off the top
        if self._previous is not None and not force:
            p_sys, p_d = self._previous
            p_gp = _units_of(p_sys)
            b0 = p_d.branches[0]
            if not eng or p_gp is not None:
                py = p_gp.dte_um(b0.u_max - b0.u_min) if eng else b0.peak_to_peak
                ax.plot(p_gp.pinion_rpm(b0.omega) if eng else b0.omega, py, "-",
                        color="0.75", lw=2.5, zorder=0, label="previous setting (period 1)")
                tops.append(np.max(py))
        d = self.diagram
        d.plot(ax=ax, quantity=q, x=x, gear_pair=gp, sweeps=False, legend=False)
        # the plotted points of every branch, for picking an orbit by clicking
        self._plotted = [(k, axis_values(b.omega, x, gp, b.load), quantity_of(b, q, gp))
                         for k, b in enumerate(d.branches)]
        self._drawn_branches = len(d.branches)
        for sw in () if force else (self.sweeps or ()):
            plot_sweep(sw, ax=ax, quantity=q, x=x, gear_pair=gp, color="0.5")
        env.plot(ax=ax_env, quantity=q_env, x=x, alpha=0.8)
        if any(b.unbounded for b in d.branches):
            tops.append(bounded_top(d, lambda b: quantity_of(b, q, gp)))
            # and where each diverging branch starts, up to twice its lowest value
            tops += [2 * np.nanmin(quantity_of(b, q, gp)) for b in d.branches if b.unbounded]
            top = max([t for t in tops if t is not None] or [1e-9])
            ax.set_ylim(-0.05 * top, 1.15 * top)
            top = max(bounded_envelope_top(env, d, q_env), 1e-9)
            ax_env.set_ylim(-0.05 * top, 1.15 * top)
        ax_env.set_ylabel(_ENVELOPE_YLABEL[q_env])
        if self._stage_shown != "complete":
            ax_env.text(0.99, 0.96, PARTIAL, transform=ax_env.transAxes, fontsize=7,
                        ha="right", va="top", color="0.35")
        # one legend of the labelled curves, at a fixed place above the panel ("best"
        # searches at every draw; the line styles and markers are one line of text above
        # it, ``KEY``: each legend entry costs a few ms to draw)
        ax.legend(**LEGEND)
        self._move_pick_marks()
        ax.set_xlabel("")
        self._show_response()

    def _move_pick_marks(self):
        gp = _units_of(getattr(self, "system", None))
        w = self.controls["pick"].value
        x = gp.pinion_rpm(w) if self._engineering() and gp is not None else w
        for mark in self._pick_marks:
            mark.set_xdata([x, x])

    def _show_response(self):
        """Render the response figure: onto the canvas, which sends it to the browser now
        (not on the browser's request after the update), else into the PNG image.  Before
        a browser shows the canvas (ipympl's "initialized") it draws when it appears (a
        frame rendered earlier would be kept as a data URL that ipympl 0.10 leaves without
        its "data:image/png;base64," prefix, and the canvas would stay empty)."""
        if self._canvas is None:
            self.response_image.value = _png(self._response_fig)
        elif self._canvas.syncing_data_url:
            self._canvas.draw_idle()
        else:
            self._canvas.draw()

    def response_png(self) -> bytes:
        """The response figure as it is drawn now, as PNG."""
        return _png(self._response_fig)

    def _build_response_figure(self):
        """The response figure; on an interactive ipympl canvas (click a curve to pick an
        orbit) when ipympl is installed, else drawn to the PNG image only."""
        from matplotlib.figure import Figure
        fig = Figure(figsize=(6.4, 5.6), dpi=PNG_DPI)
        self._response_fig = fig
        self._response_axes = fig.subplots(2, 1, sharex=True,
                                           gridspec_kw=dict(height_ratios=[2.2, 1]))
        self._pick_marks = [a.axvline(np.nan, color="C3", lw=0.8, ls=":")
                            for a in self._response_axes]
        self._drawn_branches = 0
        fig.subplots_adjust(left=0.12, right=0.97, bottom=0.09, top=0.84, hspace=0.08)
        fig.text(0.12, 0.99, KEY, fontsize=8, va="top")
        self._canvas = None
        try:
            from ipympl.backend_nbagg import Canvas, FigureManager
        except ImportError:
            return
        self._canvas = Canvas(fig)
        FigureManager(self._canvas, 0)
        self._canvas.header_visible = False
        self._canvas.resizable = False
        self._canvas.toolbar_visible = False  # a click picks an orbit (no zoom or pan mode)
        self._canvas.mpl_connect("button_press_event", self._on_click)

    # -- picking by clicking -----------------------------------------------------------------
    PICK_RADIUS = 25.0  # [display px] a click farther than this from every curve is ignored

    def nearest_point(self, x_px, y_px):
        """(branch number, point index, distance in px) of the plotted branch point nearest
        to display coordinates (x_px, y_px) of the response figure (origin bottom left)."""
        ax = self._response_axes[0]
        best = (None, None, np.inf)
        for k, X, Y in self._plotted:
            ok = np.isfinite(X) & np.isfinite(Y)
            if not ok.any():
                continue
            d = ax.transData.transform(np.column_stack([X[ok], Y[ok]])) - (x_px, y_px)
            dist = np.hypot(d[:, 0], d[:, 1])
            j = int(np.argmin(dist))
            if dist[j] < best[2]:
                best = (k, int(np.flatnonzero(ok)[j]), float(dist[j]))
        return best

    def pixel_of(self, k, i):
        """Where branch point i of branch k is drawn: (x, y) in pixels from the top left of
        the response figure (what a click on the canvas uses)."""
        X, Y = self._plotted[k][1], self._plotted[k][2]
        x, y = self._response_axes[0].transData.transform((X[i], Y[i]))
        return float(x), float(self._response_fig.bbox.height - y)

    def _on_click(self, event):
        if event.inaxes is not self._response_axes[0]:
            return
        k, i, dist = self.nearest_point(event.x, event.y)
        if k is None or dist > self.PICK_RADIUS:
            return
        self.pick_point(k, i)

    def pick_point(self, k, i):
        """Show the orbit of point i of branch k (the frequency slider moves to its Ω and the
        orbit menu to that branch)."""
        b = self.diagram.branches[k]
        self._clicked = (k, b.state[i])
        try:
            pick = self.controls["pick"]
            w = float(b.omega[i])
            if pick.value != w:
                pick.value = w  # the observer shows the orbit
            else:
                self.show_orbit()
        finally:
            self._clicked = None

    def stable_guess(self, omega):
        """(branch number, state) of the largest stable orbit of the branches at ``omega``
        (``Branch.at``), else of the closest period-1 point."""
        best = (-np.inf, 0, None)
        for k, b in enumerate(self.diagram.branches):
            for o in b.at(omega):
                if o.stable and o.u_max - o.u_min > best[0]:
                    best = (o.u_max - o.u_min, k, o.state)
        if best[2] is not None:
            return best[1:]
        return 0, self.branch.state[int(np.argmin(np.abs(self.branch.omega - omega)))]

    def orbits_at(self, omega):
        """Every orbit of the diagram's branches at ``omega`` (``Branch.at``): a list of
        (branch number, period, stable, peak-to-peak u, state)."""
        out = []
        for k, b in enumerate(self.diagram.branches):
            for o in b.at(omega):
                if any(c[0] == k and np.linalg.norm(c[4] - o.state) < 1e-6 for c in out):
                    continue  # a branch point exactly at omega brackets twice
                out.append((k, b.period, o.stable, o.u_max - o.u_min, o.state))
        return out

    def _orbit_label(self, choice):
        k, period, stable, pp, _ = choice
        gp = _units_of(getattr(self, "system", None))
        size = (f"p-p DTE {float(gp.dte_um(pp)):.3g} µm" if self._engineering() and gp
                else f"p-p u {pp:.4g}")
        return f"branch {k}, period {period}, {'stable' if stable else 'unstable'}, {size}"

    def show_orbit(self, redraw=True):
        """The orbits at the picked frequency become the choices of the orbit menu (every
        branch crossing it, stable or not); the default is the stable one of the largest
        response (``stable_guess``).  With ``redraw`` also moves the frequency markers of
        the response figure."""
        w = float(self.controls["pick"].value)
        choices = self.orbits_at(w)
        k, guess = getattr(self, "_clicked", None) or self.stable_guess(w)
        if not choices:
            choices = [(k, self.diagram.branches[k].period, False, 0.0, guess)]
        default = min(range(len(choices)), key=lambda j: (choices[j][0] != k, np.linalg.norm(
            choices[j][4] - guess)))
        self._choices = choices
        self._show_rpm()
        menu = self.controls["orbit"]
        self._choosing = True
        try:
            menu.options = [(self._orbit_label(c), j) for j, c in enumerate(choices)]
            menu.value = default
        finally:
            self._choosing = False
        self._show_choice(default)
        if redraw:
            self._move_pick_marks()
            self._show_response()

    def _show_rpm(self):
        """The frequency range and the picked frequency in pinion rpm (gear pair only)."""
        gp = _units_of(getattr(self, "system", None))
        if gp is None:
            self.rpm_readout.value = ""
            return
        lo, hi = self.controls["omega"].value
        r = gp.pinion_rpm(np.array([lo, hi, self.controls["pick"].value]))
        self.rpm_readout.value = (f"<small>{r[2]:.0f} rpm (range {r[0]:.0f}–{r[1]:.0f} "
                                  "rpm)</small>")

    def _on_orbit_choice(self, change):
        if not getattr(self, "_choosing", False) and change["new"] is not None:
            self._show_choice(change["new"])

    def _show_choice(self, j):
        """Shoot the chosen orbit (Newton from its branch point) and draw the orbit panel
        (unless it is the orbit shown: same Ω, branch, period and guess)."""
        w = float(self.controls["pick"].value)
        k, period, _, _, guess = self._choices[j]
        shown = (self.model, (w, k, period, guess.tobytes(), self._engineering()))
        if self._shown is not None and self._shown[0] is shown[0] and \
                self._shown[1] == shown[1]:
            return
        try:
            orb = periodic_orbit(self.model, w, period=period, guess=guess)
        except (ValueError, ShootingError) as e:
            self._fail(e)
            return
        self.orbit, self.orbit_branch, self._shown = orb, k, shown
        self._draw_orbit(orb, k)
        self.code.value = self.as_code()

    def _draw_orbit(self, orb, k):
        n = 2 * orb.period  # excitation periods shown: two orbit periods
        w = orb.omega
        tau, u, du, kt = orb.time_history(periods=n)
        force = getattr(self.model, "response_mesh", self.model).mesh_force(u, du, kt)
        x = u[:-1] - u[:-1].mean()
        amp = 2 * np.abs(np.fft.rfft(x)) / len(x)
        if getattr(self, "_orbit_fig", None) is None:
            self._build_orbit_figure()
        a, axs = self._orbit_artists, self._orbit_axes
        gp = _units_of(getattr(self, "system", None))
        if self._engineering() and gp is not None:
            t = tau / gp.omega_n * 1e3
            a["u"].set_data(t, gp.dte_um(u))
            a["w"].set_data(t, gp.force_scale * force)
            a["phase"].set_data(gp.dte_um(u), gp.dte_um(du) * gp.omega_n * 1e-3)
            a["spec"].set_data(np.arange(len(amp)) / n, gp.dte_um(amp) + 1e-16)
            for line, b in zip(a["bounds"], (-1, 1)):
                line.set_xdata([gp.dte_um(b)] * 2)
            axs[0].set(xlabel="time [ms]", ylabel="DTE [µm]")
            a["w_ax"].set_ylabel("mesh force [N]")
            axs[1].set(xlabel="DTE [µm]", ylabel="DTE rate [mm/s]")
            axs[2].set(ylabel="|DTE| [µm]", ylim=(1e-6 * gp.dte_um(1.0), 10 * gp.dte_um(1.0)))
            where = f"{float(gp.pinion_rpm(w)):.0f} rpm (Ω = {w:.3f})"
        else:
            t = tau * w / (2 * np.pi)
            a["u"].set_data(t, u)
            a["w"].set_data(t, force)
            a["phase"].set_data(u, du)
            a["spec"].set_data(np.arange(len(amp)) / n, amp + 1e-16)
            for line, b in zip(a["bounds"], (-1, 1)):
                line.set_xdata([b, b])
            axs[0].set(xlabel="mesh cycles [-]", ylabel="u [-]")
            a["w_ax"].set_ylabel("mesh force / (k b) [-]")
            axs[1].set(xlabel="u [-]", ylabel="u' [-]")
            axs[2].set(ylabel="|U| [-]", ylim=(1e-6, 10))
            where = f"Ω = {w:.3f}"
        a["mu"].set_data(orb.multipliers.real, orb.multipliers.imag)
        for ax in (axs[0], a["w_ax"], axs[1]):
            ax.relim()
            ax.autoscale_view()
        # titles at a fixed height: placing them above the tick labels costs ~20 ms a draw
        axs[0].set_title(f"{where}: branch {k}, period {orb.period}", fontsize=10, y=1.0)
        axs[1].set_title(f"phase portrait ({orb.regime})", fontsize=10, y=1.0)
        axs[3].set_title("stable" if orb.stable else "unstable", y=1.0)
        r = max(1.1, 1.1 * float(np.max(np.abs(orb.multipliers))))
        axs[3].set_xlim(-r, r)
        axs[3].set_ylim(-r, r)
        self.orbit_image.value = _png(self._orbit_fig, **LIVE_PNG)

    def _build_orbit_figure(self):
        """Figure and artists of the orbit panel, created once and updated in place (a new
        figure per update would cost most of the update time)."""
        from matplotlib.figure import Figure
        from matplotlib.ticker import FixedLocator, LogFormatter, LogLocator, MaxNLocator, \
            NullLocator
        fig = Figure(figsize=(12.5, 3.1))
        axs = fig.subplots(1, 4, gridspec_kw=dict(width_ratios=[1.3, 1, 1, 0.8]))
        w_ax = axs[0].twinx()
        for ax, c in ((axs[0], "C0"), (w_ax, "C1")):  # the colours say which is which
            ax.tick_params(axis="y", colors=c, labelsize=8)
            ax.yaxis.label.set_color(c)
        art = {"u": axs[0].plot([], [], color="C0", label="DTE")[0],
               "w": w_ax.plot([], [], color="C1", lw=0.9, label="mesh force")[0],
               "w_ax": w_ax, "phase": axs[1].plot([], [])[0],
               "spec": axs[2].semilogy([1], [1])[0],
               "bounds": [axs[1].axvline(b, color="k", lw=0.6, ls="--") for b in (-1, 1)]}
        axs[2].set(xlim=(0, 5), xlabel="mesh order [-]")
        axs[2].set_title("spectrum", y=1.0)
        axs[2].yaxis.set_major_locator(LogLocator(numticks=4))
        axs[2].yaxis.set_minor_locator(NullLocator())  # minor log ticks cost drawing time
        axs[2].yaxis.set_major_formatter(LogFormatter())  # "1e-04": no mathtext to lay out
        th = np.linspace(0, 2 * np.pi, 200)
        axs[3].plot(np.cos(th), np.sin(th), "k-", lw=0.8)
        art["mu"] = axs[3].plot([], [], "x", ms=8)[0]
        axs[3].set_aspect("equal")
        axs[3].set(xlabel="Re μ", ylabel="Im μ")
        for axis in (axs[0].xaxis, axs[0].yaxis, w_ax.yaxis, axs[1].xaxis, axs[1].yaxis):
            axis.set_major_locator(MaxNLocator(4, steps=[1, 2, 5, 10]))  # ~1 ms per label
        for axis in (axs[3].xaxis, axs[3].yaxis):
            axis.set_major_locator(FixedLocator([-1, 0, 1]))
        fig.subplots_adjust(left=0.05, right=0.99, bottom=0.18, top=0.88, wspace=0.8)
        self._orbit_fig, self._orbit_axes, self._orbit_artists = fig, axs, art

    # -- sharing the view ------------------------------------------------------------------
    def as_code(self) -> str:
        """Python that reproduces the current view: the system, its response diagram and
        the orbit shown."""
        sysrepr = repr(self.system)
        for name in ("GearPair", "Model", "GearSystem", "Body", "Shaft", "Mesh", "Torque",
                     "ContactLaw"):
            sysrepr = re.sub(rf"\b{name}\(", f"hl.{name}(", sysrepr)
        lo, hi = self.controls["omega"].value
        opts = "".join(f", {k}={v!r}" for k, v in self._diagram_options().items())
        if self.settings is not None:
            opts += ", settings=" + repr(self.settings).replace("ContinuationSettings(",
                                                                "hl.ContinuationSettings(")
        of = "hl.SystemModel(system)" if isinstance(self.system, GearSystem) else "system"
        lines = ["import hypoidlib as hl", "", f"system = {sysrepr}",
                 f"diagram = hl.response_diagram({of}, omega=({lo!r}, {hi!r}){opts})"]
        if self.orbit is not None:
            o = self.orbit
            model = ("system.model()" if isinstance(self.system, GearPair) else
                     "hl.SystemModel(system)" if isinstance(self.system, GearSystem) else
                     "system")
            lines.append(f"orbit = hl.periodic_orbit({model}, {o.omega!r}, period={o.period}, "
                         f"guess={[float(v) for v in o.state0]!r})")
        return "\n".join(lines) + "\n"

    def export(self, directory=None):
        """Write the current view into ``directory`` (default: the "export to" box,
        ``~/hypoidlib_exports``): the diagram as CSV and JSON with the mesh force
        (engineering units with a gear pair, as the ``hypoid`` command writes them), the
        response and orbit figures as PNG, and ``as_code()`` as view.py.  Returns the
        paths."""
        out = Path(self.export_dir.value if directory is None else directory).expanduser()
        out.mkdir(parents=True, exist_ok=True)
        gp = _units_of(self.system)
        self.diagram.mesh_force_extremes()
        paths = [self.diagram.to_csv(out / "diagram.csv", gp),
                 self.diagram.to_json(out / "diagram.json", gp)]
        for name, img in (("response.png", self.response_png()),
                          ("orbit.png", self.orbit_image.value)):
            (out / name).write_bytes(img)
            paths.append(out / name)
        (out / "view.py").write_text(self.as_code())
        paths.append(out / "view.py")
        self.message.value = "<small>wrote " + ", ".join(html.escape(str(p)) for p in paths) \
            + "</small>"
        return paths

    def _export_clicked(self):
        try:
            self.export()
        except OSError as e:
            self._fail(f"cannot export to {self.export_dir.value}: {e.strerror or e}", True)

    def snapshot(self):
        """Static images of the current response and orbit panels (for a saved notebook,
        read without a kernel)."""
        from IPython.display import Image, display
        display(Image(data=self.response_png(), format="png"),
                Image(data=self.orbit_image.value, format="png"))

    def _ipython_display_(self):
        from IPython.display import display
        display(self.widget)


LEGEND = dict(loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=2, fontsize=7,
              frameon=False, borderaxespad=0.0)
KEY = "solid stable, dashed unstable;  ○ fold  □ period doubling  △ grazing  ☆ peak"
PARTIAL = "so far: before the attractor search"  # until the diagram is complete
_STAGES = (("period 1", "period 1"), ("orbit", "its orbit"),
           ("period doublings", "period doublings"), ("complete", "complete diagram"))


def _timing(diagram, seconds):
    """Timing-area HTML: when each stage was shown and what the diagram holds."""
    shown = ", ".join(f"{label} {1e3 * seconds[k]:.0f} ms" for k, label in _STAGES
                      if k in seconds)
    periods = ", ".join(str(b.period) for b in diagram.branches)
    return (f"<small>shown after {shown}; {len(diagram.branches)} branches (periods "
            f"{periods}), {sum(len(b) for b in diagram.branches)} points, "
            f"{len(diagram.special_points)} special points, {len(diagram.nonperiodic)} "
            f"non-periodic attractors</small>")


def _early_ends(diagram):
    """Message-area HTML: branches that ended before the frequency bound (and why) and the
    diagram's notes (failed branch switching); empty when there are none."""
    lines = [f"branch {i} (period {b.period}) ended before the Ω bound: {b.end_reason}"
             for i, b in enumerate(diagram.branches)
             if any(e is not Status.BOUND for e in b.ends)] + list(diagram.notes)
    return "<br>".join(f"<small>{html.escape(s)}</small>" for s in lines)


def explore(system, omega=(0.3, 2.5), settings=None) -> Explorer:
    """Interactive frequency-response explorer for a ``Model``, a ``GearPair`` or a
    ``GearSystem``;
    ``settings`` as ``response_diagram`` takes them (one ContinuationSettings, or one per
    period)."""
    return Explorer(system, omega=omega, settings=settings)
