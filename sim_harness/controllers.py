"""Controller factory for the harness: ``make(name, robot, period)``.

Today every thesis controller runs as the Python reference (sim_harness/reference.py); the generated-C
tick (issue 4, runtime_c) will be returned here once it exists, with the reference kept as the oracle.
"""
from __future__ import annotations

from .reference import CONTROLLERS, ReferenceController


def make(name: str, robot: str, period: float | None = None):
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r} (expected one of {', '.join(CONTROLLERS)})")
    return ReferenceController(robot, name)
