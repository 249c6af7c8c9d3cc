#!/usr/bin/env python3
"""Set up a local virtual environment and run the workbook's main job or its tests.

    python3 tasks.py demo    # install into .venv (first time), run the seed example
    python3 tasks.py test    # install into .venv (first time), unit tests + strict nbval notebooks
    python3 tasks.py test-other-cpu  # the notebooks again as another CPU computes them (CI)
    python3 tasks.py bench   # timing ratios against plain SciPy -> benchmarks/results.json
    python3 tasks.py lab     # JupyterLab on the notebooks

Needs only Python >= 3.10 and access to PyPI.
"""
import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PY = BIN / "python"
STAMP = VENV / ".hypoidlib-installed"


def _requirements_hash() -> str:
    return hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()


def ensure_env() -> None:
    if STAMP.exists() and STAMP.read_text() == _requirements_hash():
        return
    if not PY.exists():
        print(f"creating virtual environment in {VENV}", flush=True)
        venv.create(VENV, with_pip=True)
    run([PY, "-m", "pip", "install", "--upgrade", "pip"])
    run([PY, "-m", "pip", "install", "-e", f"{ROOT}[test,lab,cluster,parquet]"])
    STAMP.write_text(_requirements_hash())


# Another CPU, as far as this one can play it: numba compiles for a generic x86-64 (no FMA,
# no AVX) and NumPy's SIMD dispatch above the x86-64-v2 baseline is switched off.  Stored
# outputs must carry only digits that survive this (and any other CPU).
OTHER_CPU = {"NUMBA_CPU_NAME": "generic",
             "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"}


def pytest_nbval(*paths, extra=()):
    """pytest on ``paths`` with strict nbval of the notebooks (timings, round-off sanitized)."""
    return [PY, "-m", "pytest", *paths, "--nbval", "notebooks", "--nbval-sanitize-with",
            ROOT / "notebooks" / "nbval_sanitize.cfg", "-q", *extra]


def run(cmd, env=None) -> None:
    cmd = [str(c) for c in cmd]
    print("+", " ".join(f"{k}={v!r}" for k, v in (env or {}).items()), " ".join(cmd),
          flush=True)
    r = subprocess.run(cmd, cwd=ROOT, env={**os.environ, **env} if env else None)
    if r.returncode:
        sys.exit(r.returncode)


def main(argv) -> None:
    what = argv[1] if len(argv) > 1 else "help"
    extra = argv[2:]
    if what == "demo":
        ensure_env()
        run([BIN / "hypoid", "example", "--out", "results", *extra])
    elif what == "test":
        ensure_env()
        # strict nbval: stored outputs must reproduce (timings and round-off sanitized)
        run(pytest_nbval("tests", extra=extra))
    elif what == "test-other-cpu":
        ensure_env()
        run(pytest_nbval(extra=extra), env=OTHER_CPU)
    elif what == "bench":
        ensure_env()
        run([PY, ROOT / "benchmarks" / "run.py", "--json",
             ROOT / "benchmarks" / "results.json", *extra])
    elif what == "lab":
        ensure_env()
        run([BIN / "jupyter", "lab", "notebooks", *extra])
    else:
        print(__doc__)
        sys.exit(0 if what == "help" else 2)


if __name__ == "__main__":
    main(sys.argv)
