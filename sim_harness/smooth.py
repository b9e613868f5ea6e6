"""The quintic smoothstep the references are built from (C2: position, speed, acceleration consistent)."""
from __future__ import annotations


def quintic_ramp(tau: float) -> tuple[float, float, float]:
    """s, s', s'' of the quintic smoothstep 10 t^3 - 15 t^4 + 6 t^5 on [0, 1] (clamped outside)."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2, t3 = tau * tau, tau * tau * tau
    return (10 * t3 - 15 * t3 * tau + 6 * t3 * t2,
            30 * t2 - 60 * t3 + 30 * t2 * t2,
            60 * tau - 180 * t2 + 120 * t3)


def ramp_integral(tau: float) -> float:
    """int_0^tau s(u) du for the quintic smoothstep = 2.5 t^4 - 3 t^5 + t^6."""
    tau = min(max(tau, 0.0), 1.0)
    return 2.5 * tau ** 4 - 3 * tau ** 5 + tau ** 6
