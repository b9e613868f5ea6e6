"""Large functions: split into parts and compiled at a cheaper level, chosen at generation time.

CasADi emits each function as one straight-line C function, and gcc's cost on it grows faster than
linearly with its length. On a 150-link chain (AMD EPYC, gcc 12) the 520 k-operation mass matrix
takes 108 s of CPU and 7.2 GB at -O0 and does not finish in twenty minutes at -O2; a 47 k-operation
file takes minutes at -O2. So a function above ``LARGE_OPERATIONS`` CasADi operations is

- split (``split_body``) into static parts of ``PART_STATEMENTS`` statements, which gcc compiles one
  at a time in bounded memory (the mass matrix above: ~400 MB at -O0);
- compiled with ``LARGE_OPT`` instead of ``DEFAULT_OPT``.

A function above ``STACK_OPERATIONS`` that is not large is split too (``split_for_stack``), at
``DEFAULT_OPT``, for its stack frame rather than its compile time: its values live across parts are in
the caller's work ``w`` (NAME_work asks for them), so no part's frame holds them (Cortex-M7: TowrISIR's
motion kernel 5.8 KB → 2.5 KB).

The choice is recorded in manifest.json (key ``optimization``) and in the generated Makefile and
CMakeLists.txt, where it can be overridden (``make OPT_LARGE=-O2``, ``make LARGE=``,
``cmake -DWBCGEN_OPT_LARGE=-O2``). ``WBCGEN_LARGE_OPERATIONS`` in the environment of
``wbcgen generate`` sets another threshold.
"""
from __future__ import annotations

import heapq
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
# a function above STACK_OPERATIONS (and not large) is split into parts of STACK_PART_STATEMENTS, its
# values live across parts in the work w (split_for_stack): Cortex-M7 frames under 4 KB
STACK_OPERATIONS = 5000
STACK_PART_STATEMENTS = 3500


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


def split_body(code: str, part_statements: int | None = None, in_work: bool = False) -> str:
    """CasADi's straight-line body (``casadi_f0``, or ``casadi_f1`` behind the (cos, sin) wrapper of
    codegen/wrap.py) → a sequence of static functions of at most ``part_statements`` statements each,
    called in order.

    gcc optimizes each part on its own, so compile time and memory grow with the part size instead
    of with the whole function (7 GB and 9 min at -O0 for one 500 k-statement function). Inside a
    part CasADi's locals stay locals (registers); only the values live across a part boundary pass
    through one array ``a[]`` on the caller's stack, values never live across the same boundary
    sharing a slot; the parts are never inlined into the caller (GCC: noinline). Code whose shape is not the plain one CasADi
    emits for an SX function is returned unchanged. ``in_work``: ``a[]`` is the first values of the
    caller's work ``w`` instead (its size then comes from :func:`work_slots`)."""
    part_statements = part_statements or PART_STATEMENTS
    lines = code.split("\n")
    for start, line in enumerate(lines):
        m = _FN.match(line)
        split = m and _split_at(lines, start, m.group(1), part_statements, in_work)
        if split:
            return split
    return code


def _split_at(lines: list, start: int, fn: str, part_statements: int, in_work: bool = False) -> str | None:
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
    slot, n_slots = _slots(live_in, by_part=in_work)
    parts, calls = [], []
    for p, chunk in enumerate(chunks):
        fname = f"CASADI_PREFIX(f{fn}_part{p})"
        names = sorted(info[p][1] if in_work else info[p][2])
        live_out = live_in[p + 1] if p + 1 < len(chunks) else set()
        sig = f"static void {fname}(const casadi_real** arg, casadi_real** res, casadi_real* a)"
        parts += [f"{sig} WBCGEN_NOINLINE;", f"{sig} {{"]
        parts.append("  (void)arg; (void)res; (void)a;")
        parts += [f"  casadi_real {', '.join(f'a{n}' for n in names[k:k + 12])};" for k in range(0, len(names), 12)]
        if in_work:
            parts += _part_in_work(chunk, info[p][0], live_out & info[p][1], slot)
        else:
            parts += [f"  a{n}=a[{slot[n]}];" for n in sorted(info[p][0])]
            parts += [_LOCAL.sub(lambda m: f"a{int(m.group(1))}", s) for s in chunk]
            parts += [f"  a[{slot[n]}]=a{n};" for n in sorted(live_out & info[p][1])]
        parts += ["}", ""]
        calls.append(f"  {fname}(arg, res, a);")
    store = (f"  casadi_real* a = w; /* {n_slots} values: WBCGEN_WORK_SLOTS */" if in_work
             else f"  casadi_real a[{max(n_slots, 1)}];")
    main = [lines[start]] + head + [store] + calls + ["  return 0;", "}"]
    return "\n".join(lines[:start] + NOINLINE + parts + main + lines[i + 2:])


# A part inlined back into its caller would bring back the one large stack frame the split removes.
NOINLINE = ["#ifndef WBCGEN_NOINLINE", "#if defined(__GNUC__)", "#define WBCGEN_NOINLINE __attribute__((noinline))",
            "#else", "#define WBCGEN_NOINLINE", "#endif", "#endif", ""]


def _part_in_work(chunk: list, exposed: set, out: set, slot: dict) -> list:
    """A part's statements when ``a[]`` is the work: a value from an earlier part is read as
    ``a[slot]`` where it is used (until the part redefines that name), a value for a later part
    stored right after its last definition in the part — no local holds either across the part,
    so neither takes a spill slot of the part's frame."""
    last = {}
    for k, stmt in enumerate(chunk):
        if stmt.startswith("  a"):
            last[int(stmt.split("=", 1)[0].strip()[1:])] = k
    out_lines, fresh = [], set(exposed)
    for k, stmt in enumerate(chunk):
        lhs, rhs = (stmt.split("=", 1) if stmt.startswith("  a") else ("", stmt))
        rhs = _LOCAL.sub(lambda m: f"a[{slot[int(m.group(1))]}]" if int(m.group(1)) in fresh
                         else f"a{int(m.group(1))}", rhs)
        if lhs:
            n = int(lhs.strip()[1:])
            fresh.discard(n)
            out_lines.append(f"  a{n}={rhs}")
            if n in out and last[n] == k:
                out_lines.append(f"  a[{slot[n]}]=a{n};")
        else:
            out_lines.append(rhs)
    return out_lines


def _slots(live_in: list, by_part: bool = False) -> tuple[dict, int]:
    """A slot of ``a[]`` per name live across a part boundary, names whose spans of boundaries (first
    to last, a name CasADi reuses may skip some) do not meet sharing a slot (interval colouring, in
    order of first boundary, O(n log n)): ``a[]`` holds about the values live across one boundary,
    not every value that ever crosses one. ``by_part``: a name live across boundary b takes its slot
    in the parts b − 1 and b whole (a part of :func:`_part_in_work` stores a value for the next part
    before its last read of another)."""
    span: dict[int, list] = {}
    for b, live in enumerate(live_in[1:], start=1):
        lo, hi = (b - 1, b) if by_part else (b, b)
        for n in live:
            s = span.setdefault(n, [lo, hi])
            s[1] = hi
    ending: list = []                           # (last boundary, slot) of the slots in use
    free: list = []
    slot = {}
    n_slots = 0
    for n in sorted(span, key=lambda n: (span[n][0], n)):
        lo, hi = span[n]
        while ending and ending[0][0] < lo:
            heapq.heappush(free, heapq.heappop(ending)[1])
        if free:
            k = heapq.heappop(free)
        else:
            k, n_slots = n_slots, n_slots + 1
        slot[n] = k
        heapq.heappush(ending, (hi, k))
    return slot, n_slots


_SLOTS = re.compile(r"casadi_real\* a = w; /\* (\d+) values: WBCGEN_WORK_SLOTS \*/")


def split_for_stack(code: str, public: str, operations: int, large_threshold: int | None = None) -> str:
    """The C of the public function ``public`` with its body split (``split_body``, ``a[]`` in the
    work ``w``) when it has more than ``STACK_OPERATIONS`` operations and is not a large function
    (those are split by :func:`large_functions`); its NAME_work and NAME_work_bytes then ask for
    those values. Why: CasADi's order keeps hundreds of values live at once, and gcc gives one
    straight-line function one stack frame for all its spills — 5.8 KB for TowrISIR's motion kernel
    on a Cortex-M7 (the target: no frame over 4 KB); parts of ``STACK_PART_STATEMENTS`` statements
    keep each frame under 4 KB and the values live across parts are in the caller's work."""
    threshold = optimization({public: {"operations": operations}}, large_threshold)["large_above_operations"]
    if operations <= STACK_OPERATIONS or operations > threshold:
        return code
    split = split_body(code, STACK_PART_STATEMENTS, in_work=True)
    m = _SLOTS.search(split)
    if split == code or not m:
        return code
    n = int(m.group(1))
    fn = re.escape(public)
    for pattern, repl in ((r"(int " + fn + r"_work\(.*?if \(sz_w\) \*sz_w = )0;", rf"\g<1>{n};"),
                          (r"(int " + fn + r"_work_bytes\(.*?if \(sz_w\) \*sz_w = )0\*", rf"\g<1>{n}*")):
        split, count = re.subn(pattern, repl, split, count=1, flags=re.S)
        if count != 1:
            raise RuntimeError(f"{public}: no NAME_work in CasADi's output to give the split body its work")
    return split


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
