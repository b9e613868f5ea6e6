"""Controller factory for the harness: ``make(name, robot, period, impl)``.

``impl="c"`` (default): the generated C tick (sim_harness/wbc_library.py); ``impl="python"``: the
reference implementation (sim_harness/oracle.py), the oracle of the tests. ``real``: the C tick's precision,
"double" or "float" (default: WBCGEN_REAL of the environment, else double; sim_harness/wbc_library.py).
"""
from __future__ import annotations

from .oracle import CONTROLLERS, OracleController


def make(name: str, robot: str, period: float | None = None, impl: str = "c", real: str | None = None):
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r} (expected one of {', '.join(CONTROLLERS)})")
    if impl == "python":
        return OracleController(robot, name)
    from .wbc_library import GeneratedTick
    return GeneratedTick(robot, name, real=real)
