"""Comparisons the test modules share."""


def assert_same_special_points(ref, got, omega_tol=1e-10, peak_omega_tol=1e-7):
    """The branches ``ref`` and ``got`` have the same special points: the same kinds in
    order, each Ω within ``omega_tol``; a peak (a flat maximum: its value is sharp, its Ω
    is not) within 1e-10 in u_max and ``peak_omega_tol`` in Ω."""
    assert [p.kind for p in ref.special_points] == [p.kind for p in got.special_points]
    for p, q in zip(ref.special_points, got.special_points):
        if p.kind == "peak":
            assert abs(p.u_max - q.u_max) < 1e-10 and abs(p.omega - q.omega) < peak_omega_tol
        else:
            assert abs(p.omega - q.omega) < omega_tol, (p.kind, p.omega, q.omega)
