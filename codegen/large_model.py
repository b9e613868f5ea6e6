"""Large functions: split into parts and compiled at a cheaper level, chosen at generation time.

CasADi emits each function as one straight-line C function, and gcc's cost on it grows faster than
linearly with its length. On a 150-link chain (AMD EPYC, gcc 12) the 520 k-operation mass matrix
takes 108 s of CPU and 7.2 GB at -O0 and does not finish in twenty minutes at -O2; a 47 k-operation
file takes minutes at -O2. So a function above ``LARGE_OPERATIONS`` CasADi operations is

- split (``split_body``) into static parts of ``PART_STATEMENTS`` statements, which gcc compiles one
  at a time in bounded memory (the mass matrix above: ~400 MB at -O0);
- compiled with ``LARGE_OPT`` instead of ``DEFAULT_OPT``.

The choice is recorded in manifest.json (key ``optimization``) and in the generated Makefile and
CMakeLists.txt, where it can be overridden (``make OPT_LARGE=-O2``, ``make LARGE=``,
``cmake -DWBCGEN_OPT_LARGE=-O2``). ``WBCGEN_LARGE_OPERATIONS`` in the environment of
``wbcgen generate`` sets another threshold.
"""
from __future__ import annotations

import os
import re

from .errors import WbcgenError

DEFAULT_OPT = "-O2"
LARGE_OPT = "-O0"
# The largest function of the three committed robots has ~12 k operations (seconds at -O2);
# gcc -O2 needs ~15 s of CPU for 17 k operations and minutes for 47 k.
LARGE_OPERATIONS = 20000
# statements per part when a large function is split (split_body)
PART_STATEMENTS = 5000


def optimization(signatures: dict, threshold: int | None = None) -> dict:
    """The ``optimization`` entry of manifest.json: which functions get the cheaper level and why.
    The threshold is ``LARGE_OPERATIONS`` unless the environment sets ``WBCGEN_LARGE_OPERATIONS``."""
    if threshold is None:
        text = os.environ.get("WBCGEN_LARGE_OPERATIONS", str(LARGE_OPERATIONS))
        if not text.strip().isdigit():
            raise WbcgenError("environment", "WBCGEN_LARGE_OPERATIONS", f"{text!r} is not a whole number")
        threshold = int(text)
    ops = {fn: int(sig["operations"]) for fn, sig in signatures.items()}
    large = sorted((fn for fn in ops if ops[fn] > threshold), key=lambda fn: (-ops[fn], fn))  # make starts them first
    return {"default": DEFAULT_OPT, "large": LARGE_OPT, "large_above_operations": int(threshold),
            "large_functions": large}


_FN = re.compile(r"^static int casadi_f(\d+)\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, "
                 r"casadi_real\* w, int mem\) \{$")
_DECL = re.compile(r"^  casadi_real (a\d+(?:, a\d+)*);$")
_STMT = re.compile(r"^  (?:a\d+=[^;{}]*;|if \(res\[\d+\]!=0\) res\[\d+\]\[\d+\]=[^;{}]*;)$")
_LOCAL = re.compile(r"\ba(\d+)\b")


def split_body(code: str, part_statements: int | None = None) -> str:
    """CasADi's straight-line body (``casadi_f0``, or ``casadi_f1`` behind the (cos, sin) wrapper of
    codegen/wrap.py) → a sequence of static functions of at most ``part_statements`` statements each,
    called in order.

    gcc optimizes each part on its own, so compile time and memory grow with the part size instead
    of with the whole function (7 GB and 9 min at -O0 for one 500 k-statement function). Inside a
    part CasADi's locals stay locals (registers); only the values live across a part boundary pass
    through one array ``a[]`` on the caller's stack. Code whose shape is not the plain one CasADi
    emits for an SX function is returned unchanged."""
    part_statements = part_statements or PART_STATEMENTS
    lines = code.split("\n")
    for start, line in enumerate(lines):
        m = _FN.match(line)
        split = m and _split_at(lines, start, m.group(1), part_statements)
        if split:
            return split
    return code


def _split_at(lines: list, start: int, fn: str, part_statements: int) -> str | None:
    """split_body of the function casadi_f<fn> defined at line ``start``; None when its body is not
    the plain straight-line shape or is short."""
    i = start + 1
    head = []
    while i < len(lines) and lines[i].startswith("  (void)"):
        head.append(lines[i])
        i += 1
    while i < len(lines) and _DECL.match(lines[i]):
        i += 1
    body_start = i
    while i < len(lines) and _STMT.match(lines[i]):
        i += 1
    body = lines[body_start:i]
    if lines[i:i + 2] != ["  return 0;", "}"] or len(body) <= part_statements:
        return None
    chunks = [body[k:k + part_statements] for k in range(0, len(body), part_statements)]
    info = []                                   # per part: (upward-exposed reads, writes, all names)
    for chunk in chunks:
        reads, writes, names = set(), set(), set()
        for stmt in chunk:
            lhs, _, rhs = stmt.partition("=") if stmt.startswith("  a") else ("", "", stmt)
            used = {int(n) for n in _LOCAL.findall(rhs)}
            reads |= used - writes
            names |= used
            if lhs:
                writes.add(int(lhs.strip()[1:]))
        info.append((reads, writes, names | writes))
    live_in, live = [None] * len(chunks), set()
    for p in range(len(chunks) - 1, -1, -1):   # backward liveness over the parts
        reads, writes, _ = info[p]
        live_in[p] = reads | (live - writes)
        live = live_in[p]
    if live_in[0]:
        return None                             # reads a local before any write: not CasADi's shape
    shared = sorted(set().union(*live_in[1:]))
    slot = {n: k for k, n in enumerate(shared)}
    parts, calls = [], []
    for p, chunk in enumerate(chunks):
        fname = f"CASADI_PREFIX(f{fn}_part{p})"
        names = sorted(info[p][2])
        live_out = live_in[p + 1] if p + 1 < len(chunks) else set()
        parts.append(f"static void {fname}(const casadi_real** arg, casadi_real** res, casadi_real* a) {{")
        parts.append("  (void)arg; (void)res; (void)a;")
        parts += [f"  casadi_real {', '.join(f'a{n}' for n in names[k:k + 12])};" for k in range(0, len(names), 12)]
        parts += [f"  a{n}=a[{slot[n]}];" for n in sorted(info[p][0])]
        parts += [_LOCAL.sub(lambda m: f"a{int(m.group(1))}", s) for s in chunk]
        parts += [f"  a[{slot[n]}]=a{n};" for n in sorted(live_out & info[p][1])]
        parts += ["}", ""]
        calls.append(f"  {fname}(arg, res, a);")
    main = [lines[start]] + head + [f"  casadi_real a[{max(len(shared), 1)}];"] + calls + ["  return 0;", "}"]
    return "\n".join(lines[:start] + parts + main + lines[i + 2:])


def large_functions(signatures: dict, src_dir: str) -> dict:
    """emit.py's hook, called once the C files are written: split the body of every function above
    the threshold (``split_body``) in ``src_dir`` and return the manifest's ``optimization`` entry."""
    entry = optimization(signatures)
    for fn in entry["large_functions"]:
        path = os.path.join(src_dir, f"{fn}.c")
        with open(path) as fh:
            code = fh.read()
        split = split_body(code)
        if split != code:
            with open(path, "w") as fh:
                fh.write(split)
    return entry
