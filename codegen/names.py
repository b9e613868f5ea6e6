"""URDF names → safe C identifiers: the one path by which text of a robot description reaches generated C,
headers, Makefile, CMake and their comments (a hostile name must not inject code).

Only [A-Za-z0-9_] survive; everything else (quotes, ``*/``, newlines, non-ASCII) becomes ``_``. An
identifier starts with a letter, has no doubled, leading or trailing underscore (CasADi's rule for
function names, which are ``<robot>_<identifier>_<quantity>``), is never a C keyword and is at most 48
characters.
"""
from __future__ import annotations

import re

C_KEYWORDS = frozenset("""auto break case char const continue default do double else enum extern float for
goto if inline int long register restrict return short signed sizeof static struct switch typedef union
unsigned void volatile while _Bool _Complex _Imaginary""".split())
MAX_LEN = 48


def c_identifier(name: str, fallback: str = "x") -> str:
    ident = re.sub(r"[^A-Za-z0-9_]", "_", str(name))
    ident = re.sub(r"_+", "_", ident).strip("_") or fallback
    if not ident[0].isalpha():
        ident = "x" + ident
    if ident in C_KEYWORDS:
        ident += "_x"
    return ident[:MAX_LEN].rstrip("_")


def unique_identifiers(names: list[str]) -> dict[str, str]:
    """Map each name to a distinct identifier (``_2``, ``_3`` … appended on collision)."""
    out: dict[str, str] = {}
    used: set[str] = set()
    for name in names:
        base = c_identifier(name)
        ident, k = base, 2
        while ident in used:
            ident, k = f"{base}_{k}", k + 1
        used.add(ident)
        out[name] = ident
    return out


def frame_identifiers(names: list[str], reserved: set[str], quantities: tuple[str, ...]) -> dict[str, str]:
    """Map each frame name to a distinct identifier F whose functions ``F_<quantity>`` are none of the
    ``reserved`` function names (the built-in kernels): a frame called ``centroidal`` would otherwise
    define ``centroidal_jacobian`` a second time. A clash gets ``_frame`` appended (then ``_2``, ...)."""
    out: dict[str, str] = {}
    used: set[str] = set()
    for name in names:
        base = c_identifier(name)
        if any(f"{base}_{qty}" in reserved for qty in quantities):
            base = f"{base[:MAX_LEN - 6]}_frame"
        ident, k = base, 2
        while ident in used or any(f"{ident}_{qty}" in reserved for qty in quantities):
            ident, k = f"{base}_{k}", k + 1
        used.add(ident)
        out[name] = ident
    return out
