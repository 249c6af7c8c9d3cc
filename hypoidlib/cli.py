"""The ``hypoid`` command: the seed example's frequency response, or any model's.

    hypoid example [--out DIR] [--torque N_m]   seed hypoid final drive (presets.seed_hypoid)
    hypoid response --zeta 0.05 --load 0.1 --stiffness 0.3 --te 0.1 [--omega 0.3 2.5]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np


def _write_outputs(gp, model, br, sweeps, out: Path, name: str):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .plotting import plot_branch, plot_excitation, plot_sweep
    out.mkdir(parents=True, exist_ok=True)
    csv = br.to_csv(out / f"{name}_frequency_response.csv", gp)
    js = br.to_json(out / f"{name}_frequency_response.json", gp)
    fig, axes = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    x = "rpm" if gp is not None else "omega"
    qty = "dte_pp_um" if gp is not None else "half_peak_to_peak"
    plot_branch(br, ax=axes[0], quantity="u_max", x=x, gear_pair=gp, label="max u (branch)")
    plot_branch(br, ax=axes[0], quantity="u_min", x=x, gear_pair=gp, label="min u (branch)")
    for sw in sweeps:
        plot_sweep(sw, ax=axes[0], quantity="u_max", x=x, gear_pair=gp, color="0.4")
    axes[0].axhline(1.0, color="k", lw=0.5)
    axes[0].axhline(-1.0, color="k", lw=0.5)
    axes[0].set_ylabel("DTE u = δ/b [-] (contact for |u| > 1)")
    axes[0].legend(fontsize=8, loc="upper right")
    plot_branch(br, ax=axes[1], quantity=qty, x=x, gear_pair=gp)
    axes[0].set_title("frequency response: solid stable, dashed unstable, "
                      "○ fold, □ period doubling; ▲▼ swept integration", fontsize=9)
    fig.tight_layout()
    fig_path = out / f"{name}_frequency_response.png"
    fig.savefig(fig_path, dpi=120)
    plt.close(fig)
    axes = plot_excitation(model, omega=1.0)
    axes[0].figure.tight_layout()
    exc_path = out / f"{name}_excitation.png"
    axes[0].figure.savefig(exc_path, dpi=100)
    plt.close(axes[0].figure)
    return [csv, js, fig_path, exc_path]


def _run(gp, model, omega, out, name, do_sweep):
    from .response import frequency_response
    from .sweep import sweep
    t0 = time.perf_counter()
    br = frequency_response(model, omega=omega)
    t1 = time.perf_counter()
    sweeps = sweep(model, np.linspace(omega[0], omega[1], 111), "both") if do_sweep else ()
    t2 = time.perf_counter()
    if gp is not None:
        print(gp.summary())
        print()
    print(br.summary(gp))
    for sw in sweeps:
        js = ", ".join(f"{a:.3f}→{b:.3f}" for a, b, _ in sw.jumps())
        print(f"sweep {sw.direction}: jumps between Ω = {js or 'none'}")
    paths = _write_outputs(gp, model, br, sweeps, Path(out), name)
    print(f"\ncontinuation {1e3*(t1-t0):.0f} ms, sweeps {1e3*(t2-t1):.0f} ms; wrote:")
    for p in paths:
        print(f"  {p}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="hypoid", description="hypoid gear-pair dynamics")
    sub = ap.add_subparsers(dest="cmd", required=True)
    ex = sub.add_parser("example", help="frequency response of the seed hypoid example")
    ex.add_argument("--out", default="results")
    ex.add_argument("--torque", type=float, default=50.0, help="pinion torque [N m]")
    ex.add_argument("--omega", type=float, nargs=2, default=(0.3, 2.5))
    ex.add_argument("--no-sweep", action="store_true")
    rs = sub.add_parser("response", help="frequency response of a nondimensional model")
    rs.add_argument("--zeta", type=float, default=0.05)
    rs.add_argument("--load", type=float, default=0.1)
    rs.add_argument("--stiffness", type=float, nargs="*", default=[0.3])
    rs.add_argument("--te", type=float, nargs="*", default=[0.1])
    rs.add_argument("--coast-ratio", type=float, default=1.0)
    rs.add_argument("--omega", type=float, nargs=2, default=(0.3, 2.5))
    rs.add_argument("--out", default="results")
    rs.add_argument("--no-sweep", action="store_true")
    a = ap.parse_args(argv)
    from .model import Model
    from .presets import seed_hypoid
    try:
        if a.cmd == "example":
            gp = seed_hypoid(torque_pinion=a.torque)
            _run(gp, gp.model(), tuple(a.omega), a.out, "seed_hypoid", not a.no_sweep)
        else:
            m = Model(zeta=a.zeta, load=a.load, stiffness=a.stiffness, te=a.te,
                      coast_ratio=a.coast_ratio)
            _run(None, m, tuple(a.omega), a.out, "model", not a.no_sweep)
    except (ValueError, RuntimeError) as e:
        print(f"hypoid: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
