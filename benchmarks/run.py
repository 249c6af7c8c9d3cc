"""Timing ratios of hypoidlib against the plain-SciPy reference, in one process.

    python3 tasks.py bench                        # installs .venv if needed, runs this
    .venv/bin/python benchmarks/run.py [--json F] # the same, with the project's interpreter

Every hypoidlib figure is after compilation (numba caches to disk; the first run of a new
install compiles for a minute or so).  Reported: best of several repeats, and for the
explorer the median.  ``--json`` writes the figures with the machine they ran on (the
README's speed table is that file).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

try:
    import numba
    import numpy as np

    import hypoidlib as hl
except ModuleNotFoundError as e:  # not the project's interpreter
    sys.exit(f"benchmarks/run.py: {e}; run it as `python3 tasks.py bench` (or with "
             f".venv/bin/python after `python3 tasks.py test`)")

sys.path.insert(0, str(Path(__file__).resolve().parent))
import scipy_reference as ref  # noqa: E402


def best(fn, repeat=5):
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return min(t)


def one_period_with_monodromy():
    m = hl.Model(zeta=0.05, load=0.1, stiffness=[0.3], te=[0.1])
    s0 = [1.1, 0.0]
    hl.flow(m, 1.0, s0, variational=True)
    ours = best(lambda: [hl.flow(m, 1.0, s0, variational=True) for _ in range(100)]) / 100
    theirs = best(lambda: ref.flow(m, 1.0, s0, variational=True), repeat=3)
    return ours, theirs


SEED_GRID = np.linspace(0.3, 2.5, 221)


def _scipy_sweep_time(m):
    """SciPy: 4 frequencies × 200 periods, scaled to 2 × 221 frequencies."""
    sub = SEED_GRID[::55][:4]

    def scipy_sub():
        s = np.array([1 + m.load, 0.0])
        for w in sub:
            s = ref.flow(m, w, s, periods=200, rtol=1e-10, atol=1e-12)
    return best(scipy_sub, repeat=1) * (2 * len(SEED_GRID)) / len(sub)


def seed_sweeps():
    """221 frequencies 0.3–2.5, up and down, 200 periods each (seed example): serial (up,
    then down) and in parallel ("both", one sweep per core)."""
    m = hl.presets.seed_hypoid().model()
    hl.sweep(m, SEED_GRID[:3], "both", periods=20, record=5)
    serial = best(lambda: (hl.sweep(m, SEED_GRID, "up", periods=200, record=20),
                           hl.sweep(m, SEED_GRID, "down", periods=200, record=20)), repeat=3)
    both = best(lambda: hl.sweep(m, SEED_GRID, "both", periods=200, record=20), repeat=3)
    return serial, both, _scipy_sweep_time(m)


def seed_branch():
    """Period-1 branch of Model(zeta=0.05, load=0.1, stiffness=[0.3], te=[0.1]), Ω 0.3–2.5,
    with stability and special points."""
    m = hl.Model(zeta=0.05, load=0.1, stiffness=[0.3], te=[0.1])
    br = hl.frequency_response(m, omega=(0.3, 2.5))
    ours = best(lambda: hl.frequency_response(m, omega=(0.3, 2.5)), repeat=7)
    t0 = time.perf_counter()
    pts = ref.frequency_response(m, omega=(0.3, 2.5))
    theirs = time.perf_counter() - t0
    return ours, theirs, len(br), len(pts)


def driveline_branch():
    """The seed driveline (4 bodies, 6 states): its period-1 branch over Ω 1.0–1.6 from
    the orbit at Ω = 1 (the contact-loss folds, grazings and the Neimark–Sacker points
    located, n multipliers at every point) against the plain-SciPy shooting + arclength of
    the same reduced equations (solve_ivp with events, 6×6 variational equations, the
    Ω-derivative by central differences; special points not located)."""
    dl = hl.SystemModel(hl.presets.seed_driveline())
    orb = hl.periodic_orbit(dl, 1.0)
    br = hl.frequency_response(dl, (1.0, 1.6), guess=orb.state0)
    ours = best(lambda: hl.frequency_response(dl, (1.0, 1.6), guess=orb.state0), repeat=5)
    t0 = time.perf_counter()
    pts = ref.system_frequency_response(dl, (1.0, 1.6), orb.state0)
    theirs = time.perf_counter() - t0
    return ours, theirs, len(br), len(pts), len(br.special_points)


def seed_operating_map():
    """The seed pair's operating map over 5–200 N·m (fold, period-doubling and grazing
    curves continued to the continuation tolerance, about 1e-8 in Ω) against the brute-force
    regime_map on the same axes at a grid of 0.001 in Ω (boundaries to ±5e-4) at 30 loads."""
    gp = hl.presets.seed_hypoid()
    m = gp.model()
    om = hl.operating_map(gp, torque=(5, 200))
    ours = best(lambda: hl.operating_map(gp, torque=(5, 200)), repeat=3)
    grid = np.linspace(0.3, 2.5, 2201)
    loads = gp.load_from_torque(np.geomspace(5.5, 195, 30))
    hl.regime_map(m, grid[:5], loads[:2], progress=False)
    brute = best(lambda: hl.regime_map(m, grid, loads, progress=False), repeat=1)
    return ours, brute, len(om.curves)


EXPLORER_STAGES = ("period 1", "orbit", "period doublings", "complete")


def explorer_updates(repeat=7):
    """The explorer on the seed pair: seconds from a pinion-torque change (50 -> 20 and
    20 -> 50 N·m, ``repeat`` times each) until each stage is shown
    (``Explorer.last_update_seconds``), median; the response canvas as a browser shows it
    (it has sent ipympl's "initialized": every stage is rendered and sent at once)."""
    ex = hl.explore(hl.presets.seed_hypoid())
    if ex._canvas is not None:
        ex._canvas._handle_message(ex._canvas, {"type": "initialized"}, [])
    seen = {20.0: [], 50.0: []}
    for _ in range(repeat):
        for torque in (20.0, 50.0):
            ex.controls["torque"].value = torque
            seen[torque].append(dict(ex.last_update_seconds))
    rows = []
    for torque, runs in seen.items():
        ex.controls["torque"].value = torque
        d = ex.diagram
        rows.append(dict(torque_n_m=torque, repeats=repeat,
                         periods=[b.period for b in d.branches],
                         seconds={k: statistics.median(r[k] for r in runs)
                                  for k in EXPLORER_STAGES}))
    return rows


POPULATION_SCATTER = {"te": ("normal", 1.0e-6, 0.15e-6),
                      "backlash": ("uniform", 1.6e-5, 2.4e-5),
                      "stiffness_variation": ("normal", 0.30, 0.02),
                      "torque_pinion": ("uniform", 20.0, 80.0),
                      "damping_ratio": ("uniform", 0.04, 0.06)}


def seed_population(samples=100, workers=None):
    """Seconds for a tolerance study of the seed pair: TE, backlash, α₁, torque and ζ
    scattered (notebook 10), periods 1 and 2, readings at 200 speeds; in this process, or
    in ``workers`` local processes (their start included)."""
    kw = dict(omega=(0.3, 2.5), vary=POPULATION_SCATTER, seed=2026, progress=False)
    hl.tolerance_study(hl.presets.seed_hypoid(), samples=2, **kw)
    t0 = time.perf_counter()
    hl.tolerance_study(hl.presets.seed_hypoid(), samples=samples, workers=workers, **kw)
    return time.perf_counter() - t0


def population_lines(samples=100):
    cores = os.cpu_count() or 1
    runs = [("  in this process (one core)", seed_population(samples))]
    if cores > 1:
        runs.append((f"  in {cores} local processes (workers={cores})",
                     seed_population(samples, workers=cores)))
    lines = [f"{'tolerance study, seed population (periods 1, 2; 200 speeds)':<62}"
             f"{'samples':>8}{'time':>10}{'per sample':>12}"]
    for label, seconds in runs:
        lines.append(f"{label:<62}{samples:>8}{seconds:>9.1f}s{seconds / samples * 1e3:>10.0f}ms")
    best = min(s for _, s in runs) / samples
    lines.append(f"{'  10^4 samples at the faster rate (target: <= 120 s)':<62}{10_000:>8}"
                 f"{10_000 * best:>9.0f}s")
    return lines


def machine():
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return dict(cpu=cpu, cores=os.cpu_count(), python=platform.python_version(),
                numpy=np.__version__, numba=numba.__version__, hypoidlib=hl.__version__,
                system=f"{platform.system()} {platform.release()}",
                date=time.strftime("%Y-%m-%d"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="write the figures and the machine here")
    ap.add_argument("--only", choices=("population", "driveline"),
                    help="run only this benchmark (the tolerance study of the seed "
                         "population, or the driveline branch) and print its lines with "
                         "the machine")
    a = ap.parse_args(argv)
    if a.only == "population":
        mach = machine()
        print("\n".join(population_lines() + [_machine_line(mach)]))
        return
    if a.only == "driveline":
        ours, theirs, n_ours, n_ref, n_sp = driveline_branch()
        print(f"driveline branch Ω 1–1.6 ({n_ours} pts, {n_sp} located; SciPy {n_ref})"
              f"{ours * 1e3:>10.2f}ms{theirs * 1e3:>10.0f}ms{theirs / ours:>8.0f}x")
        print(_machine_line(machine()))
        return
    rows = []
    ours, theirs = one_period_with_monodromy()
    rows.append(dict(name="one period + monodromy (Ω = 1, impacting)", hypoidlib_s=ours,
                     scipy_s=theirs))
    serial, both, theirs = seed_sweeps()
    rows.append(dict(name="seed sweeps 221 Ω × 200 periods, up then down (serial)",
                     hypoidlib_s=serial, scipy_s=theirs))
    rows.append(dict(name="the same, up and down in parallel (2 cores)", hypoidlib_s=both,
                     scipy_s=theirs))
    ours, theirs, n_ours, n_ref = seed_branch()
    rows.append(dict(name=f"branch Ω 0.3–2.5 ({n_ours} points; SciPy {n_ref})",
                     hypoidlib_s=ours, scipy_s=theirs))
    ours, theirs, n_ours, n_ref, n_sp = driveline_branch()
    rows.append(dict(name=f"driveline branch Ω 1–1.6 ({n_ours} pts, {n_sp} located; "
                          f"SciPy {n_ref})", hypoidlib_s=ours, scipy_s=theirs))
    for r in rows:
        r["ratio"] = r["scipy_s"] / r["hypoidlib_s"]
    ours, brute, n_curves = seed_operating_map()
    maps = [dict(name=f"seed operating map 5–200 N·m ({n_curves} curves, Ω to ~1e-8)",
                 hypoidlib_s=ours, reference_s=brute,
                 reference="regime_map 2201 Ω × 30 loads (Ω to ±5e-4)",
                 ratio=brute / ours)]
    explorer = explorer_updates()
    mach = machine()
    lines = [f"{'benchmark':<56}{'hypoidlib':>12}{'SciPy':>12}{'ratio':>9}"]
    for r in rows:
        lines.append(f"{r['name']:<56}{r['hypoidlib_s'] * 1e3:>10.2f}ms"
                     f"{r['scipy_s'] * 1e3:>10.0f}ms{r['ratio']:>8.0f}x")
    for r in maps:
        lines.append(f"{r['name']:<56}{r['hypoidlib_s'] * 1e3:>10.0f}ms"
                     f"{r['reference_s'] * 1e3:>10.0f}ms{r['ratio']:>8.1f}x  "
                     f"(against {r['reference']}, same process)")
    lines.append(f"{'explorer, seed pair: shown after a torque change':<56}{'period 1':>10}"
                 f"{'its orbit':>10}{'doublings':>10}{'complete':>10}")
    for r in explorer:
        what = (f"  to {r['torque_n_m']:.0f} N·m (median of {r['repeats']}; complete: "
                f"{len(r['periods'])} branches)")
        lines.append(f"{what:<56}" + "".join(f"{1e3 * r['seconds'][k]:>8.0f}ms"
                                            for k in EXPLORER_STAGES))
    lines += population_lines()
    lines.append(_machine_line(mach))
    print("\n".join(lines))
    if a.json:
        a.json.write_text(json.dumps(dict(machine=mach, benchmarks=rows, maps=maps,
                                          explorer=explorer, table=lines),
                                     indent=1, ensure_ascii=False) + "\n")
        print(f"wrote {a.json}")


def _machine_line(mach):
    return (f"machine: {mach['cpu']}, {mach['cores']} cores, Python {mach['python']}, "
            f"numba {mach['numba']}, {mach['date']}")


if __name__ == "__main__":
    main()
