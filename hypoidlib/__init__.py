"""hypoidlib: nonlinear dynamics of hypoid (and other) gear pairs with backlash.

Single-DOF torsional mesh model with time-varying mesh stiffness, static transmission
error and backlash (notebook 01); event-located integration (02); periodic orbits by
shooting with Floquet stability (03); pseudo-arclength continuation with folds and
period doubling (04); two-parameter curves of folds, period doublings and grazing, operating
maps over speed and torque, tolerance studies, optionally on a Dask cluster (10); where the
response has no bound, the unbounded band of the engaged mesh (05 §7); gear systems from
parts by Lagrange's equations, drivelines, contact laws and time-varying directional radii
(11), their operating maps and populations (12).

    import hypoidlib as hl
    m  = hl.Model(zeta=0.05, load=0.1, stiffness=[0.3], te=[0.1])
    br = hl.frequency_response(m, omega=(0.3, 2.5))
    orb = hl.periodic_orbit(m, omega=0.75, period=1)
    sw = hl.sweep(m, omega=grid, direction="up")
    om = hl.operating_map(hl.presets.seed_hypoid(), torque=(5, 200))
"""
from .engine import _runtime  # noqa: F401  (first: numba cache per source version, threading)
from .analysis import plotting
from .model import presets
from .ui import widgets
from .analysis.branch import Branch, Divergence, PointKind, SpecialPoint
from .analysis.branch import orbit_mesh_force as mesh_force_of_orbit
from .solvers.continuation import (DEFAULT_SETTINGS, FINE_SETTINGS, ContinuationError,
                           ContinuationPoint, ContinuationResult, ContinuationSettings,
                           Evaluation, Status, natural_continuation, pseudo_arclength)
from .engine.integrator import (Flow, FlowBatch, PeriodMap, PeriodMapBatch, default_steps, flow,
                     flow_many, period_map_many)
from .model.mesh import GearPair, Model, regime_of
from .model.system import Body, Campbell, GearSystem, Mesh, Modes, Shaft, Torque
from .model.contact import ContactLaw
from .model.kinematics import RadiusFit, directional_radii, fit_radii
from .engine.uncoupled import UncoupledMeshes
from .engine.coupled import SystemModel
from .model.validation import ImplausibleInputWarning
from .analysis.response import (continue_orbit, frequency_response, load_response,
                       period_doubling_branch, rattle_response, switch)
from .solvers.shooting import Orbit, ShootingError, ShootingProblem, multipliers_of, periodic_orbit
from .analysis.basins import Basins, basins_of_attraction
from .model.fourier import FourierFit, fit_mesh_series, read_mesh_curve
from .analysis.harmonic_balance import (HarmonicBalanceResponse, describing_functions,
                               harmonic_balance_response)
from .analysis.lyapunov import LyapunovExponents, lyapunov_exponents, lyapunov_spectrum
from .analysis.sweep import (RegimeMap, Sweep, SweepPair, bifurcation_diagram, detect_period,
                    regime_map, sweep)
from .analysis.timeresponse import TimeResponse, time_response
from .analysis.diagram import Diagram, Envelope, Escape, NonPeriodic, response_diagram
from .analysis.attractors import Attractor, AttractorEnd
from .model.axes import OMEGA, Axis, PairAxis, axis, pair_axis
from .analysis.curves import (Curve, CurvePoint, fold_curve, grazing_curve,
                     period_doubling_curve)
from .studies.maps import OperatingMap, operating_map
from .analysis.unbounded import LimitGrowth, UnboundedBand, limit_growth, unbounded_band
from .studies.tolerance import ToleranceStudy, tolerance_study
from .studies.units import SystemUnits
from .studies.population import Exceedance, Sensitivity
from .analysis.readings import Readings, speed_readings
from .ui.widgets import Explorer, explore

__all__ = [
    "Model", "GearPair", "GearSystem", "Body", "Shaft", "Mesh", "Torque", "Modes", "Campbell",
    "ContactLaw",
    "directional_radii",
    "fit_radii",
    "RadiusFit",
    "UncoupledMeshes", "SystemModel", "ImplausibleInputWarning", "presets", "plotting", "widgets",
    "flow", "flow_many", "Flow", "FlowBatch", "PeriodMap", "PeriodMapBatch", "period_map_many",
    "default_steps",
    "periodic_orbit", "Orbit", "ShootingError", "ShootingProblem", "multipliers_of",
    "regime_of",
    "pseudo_arclength", "natural_continuation", "ContinuationError", "ContinuationSettings",
    "ContinuationResult", "ContinuationPoint", "Evaluation", "Status", "DEFAULT_SETTINGS",
    "FINE_SETTINGS",
    "frequency_response", "load_response", "period_doubling_branch", "switch",
    "continue_orbit", "rattle_response", "response_diagram", "Diagram", "Envelope",
    "NonPeriodic",
    "fold_curve", "period_doubling_curve", "grazing_curve", "Curve", "CurvePoint",
    "Axis", "PairAxis", "axis", "pair_axis", "OMEGA",
    "unbounded_band", "UnboundedBand", "limit_growth", "LimitGrowth",
    "operating_map", "OperatingMap", "tolerance_study", "ToleranceStudy", "SystemUnits",
    "Exceedance",
    "Sensitivity", "speed_readings", "Readings",
    "Branch", "SpecialPoint", "PointKind", "Divergence", "Escape", "Attractor", "AttractorEnd",
    "mesh_force_of_orbit",
    "sweep", "Sweep", "SweepPair", "detect_period", "time_response", "TimeResponse",
    "bifurcation_diagram", "regime_map", "RegimeMap",
    "lyapunov_exponents", "lyapunov_spectrum", "LyapunovExponents",
    "basins_of_attraction", "Basins",
    "fit_mesh_series", "FourierFit", "read_mesh_curve", "explore", "Explorer",
    "harmonic_balance_response", "HarmonicBalanceResponse", "describing_functions",
]
__version__ = "0.1.0"
