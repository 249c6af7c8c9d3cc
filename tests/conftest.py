import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))


def fourier_galerkin(alpha, load, te, omega, zeta, n=30):
    """Independent oracle (docs/validation.md §6.5): periodic solution of
    y'' + 2ζy' + (1 + α cos Ωτ) y = F + ε Ω² cos Ωτ by Fourier–Galerkin; x = 1 + y.
    Returns the complex coefficients c_{-n..n} of y."""
    idx = np.arange(-n, n + 1)
    A = np.zeros((2 * n + 1, 2 * n + 1), complex)
    for i, k in enumerate(idx):
        A[i, i] = 1 - (k * omega) ** 2 + 2j * zeta * k * omega
        if i > 0:
            A[i, i - 1] = alpha / 2
        if i < 2 * n:
            A[i, i + 1] = alpha / 2
    b = np.zeros(2 * n + 1, complex)
    b[n] = load
    b[n - 1] = b[n + 1] = te * omega**2 / 2
    return idx, np.linalg.solve(A, b)


@pytest.fixture
def fg():
    return fourier_galerkin
