"""One generated C file per kernel: CasADi's public API around the rewritten body (codegen/trig.py).

The file keeps CasADi's external API of the public function (``NAME(arg, res, iw, w, mem)``,
``NAME_work``, ``NAME_sparsity_in`` …: what C callers and ``casadi.external`` use) and its header,
what CasADi writes for a function of that signature, and replaces only its body::

    /* NAME:(q[..],…)->(…) */
    static int casadi_f0(arg, res, iw, w, mem) {
      a[i] = arg[i] ? arg[i] : zero;                  -- a NULL input reads as zeros (CasADi's rule)
      x[k] = a[0][angle_k] (0 in the padding, straight-line); NAME_sincos(x, c, s, n);
      return casadi_f1({a[0], …, cs}, res, iw, w, mem);   -- the rewritten body, CasADi's code
    }

Both bodies come from one CasADi CodeGenerator run (the public signature with a placeholder body,
and the rewritten function ``NAME_trigbody``); this module cuts the placeholder body and the second
function's exported API out of that text, and drops the body's per-entry NULL tests of its inputs
(``arg[i]? arg[i][k] : 0`` → ``arg[i][k]``), which the wrapper makes unnecessary. The call needs no
work memory — x, cs and the argument vector live on the stack and CasADi's SX body uses none (checked)
— so ``NAME_work`` is the placeholder's.
"""
from __future__ import annotations

import os
import re

import casadi as ca

from . import trig

INNER_SUFFIX = "_trigbody"
_INPUT_READ = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")


def _blocks(text: str) -> list[str]:
    return text.split("\n\n")


def _static_body_name(text: str, fname: str) -> str:
    m = re.search(r"^/\* " + re.escape(fname) + r":\(.*\*/\nstatic int (casadi_f\d+)\(", text, re.M)
    if not m:
        raise RuntimeError(f"CasADi output: no body of {fname}")
    return m.group(1)


def wrapper_body(public: str, inner_body: str, angles, f: ca.Function) -> str:
    """The public body: gather the angles, their (cos, sin), then the rewritten body with every
    input pointer non-null (a caller's NULL input reads as zeros, CasADi's convention), so the body
    reads its inputs without a test per entry."""
    n_in = f.n_in()
    n = len(angles)
    npad = trig.padded(n)
    width = max([f.nnz_in(i) for i in range(n_in)] + [1])
    lines = [f"  a[{i}] = arg[{i}] ? arg[{i}] : zero;\n" for i in range(n_in)]
    trig_lines = ""
    if n:
        gather = "".join(f"  x[{i}] = a[0][{a}];\n" for i, a in enumerate(angles))
        gather += "".join(f"  x[{i}] = 0;\n" for i in range(n, npad))
        trig_lines = (f"  casadi_real x[{npad}], cs[{2 * npad}];\n{gather}"
                      f"  {public}_sincos(x, cs, cs + {npad}, {npad});\n")
    cs = "cs" if n else "zero"
    return f"""static int {inner_body}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);

static int {_placeholder}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {{
  static const casadi_real zero[{width}] = {{0}};
  const casadi_real* a[{n_in + 1}];
{"".join(lines)}  /* the entries of q whose (cos, sin) the body reads, once per call (codegen/trig.py) */
{trig_lines}  a[{n_in}] = {cs};
  return {inner_body}(a, res, iw, w, mem);
}}"""


_placeholder = "PLACEHOLDER"


_CASADI_REAL = "#ifndef casadi_real\n#define casadi_real double\n#endif\n"
# libm calls of the CasADi bodies (not the typed sincos routine): C99 has no type-generic sqrt without
# <tgmath.h>, so each becomes a macro of casadi_real's precision (sqrtf in a float build)
_LIBM_NAMES = ("sqrt", "fabs", "sin", "cos", "tan", "asin", "acos", "atan", "exp", "log", "floor", "ceil")
_LIBM = re.compile(r"(?<![\w.])(" + "|".join(_LIBM_NAMES) + r")\(")


def real_follows_wbc(text: str) -> str:
    """CasADi's casadi_real default (double) becomes WBC_REAL when defined (one -DWBC_REAL=float switches
    kernels and runtime, runtime_c/include/wbc_real.h); the wbcgen_NAME macros of the libm calls used
    are defined after it."""
    if _CASADI_REAL not in text:
        raise RuntimeError("the CasADi code has no casadi_real default")
    used = [n for n in _LIBM_NAMES if f"wbcgen_{n}(" in text]
    libm = "".join(f"#define wbcgen_{n}(x) (sizeof(casadi_real) == sizeof(float) ? (casadi_real){n}f((float)(x)) "
                   f": (casadi_real){n}((double)(x)))\n" for n in used)
    return text.replace(_CASADI_REAL, "#ifndef casadi_real\n#ifdef WBC_REAL\n#define casadi_real WBC_REAL\n#else\n"
                        "#define casadi_real double\n#endif\n#endif\n" + libm, 1)


def generate(f: ca.Function, split: trig.TrigSplit, src_dir: str) -> None:
    """Write ``src_dir/NAME.c`` and ``NAME.h`` for ``f`` (public) with body ``split.function``."""
    public = f.name()
    inner = public + INNER_SUFFIX
    body_fn = split.function if split.function.name() == inner else _renamed(split.function, inner)
    ins = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    stub = ca.Function(public, ins, [ca.SX(f.sparsity_out(i)) for i in range(f.n_out())],
                       [f.name_in(i) for i in range(f.n_in())], [f.name_out(i) for i in range(f.n_out())])
    cg = ca.CodeGenerator(f"{public}.c", {"with_header": True, "casadi_real": "double", "verbose": False})
    cg.add(stub)
    cg.add(body_fn)
    cg.generate(src_dir + os.sep)
    c_path, h_path = os.path.join(src_dir, f"{public}.c"), os.path.join(src_dir, f"{public}.h")
    with open(c_path) as fh:
        text = fh.read()
    work = re.search(r"^CASADI_SYMBOL_EXPORT int " + re.escape(inner) + r"_work\(.*?\n\}", text, re.M | re.S)
    if not work or re.findall(r"\*sz_(iw|w) = (\d+);", work.group(0)) != [("iw", "0"), ("w", "0")]:
        raise RuntimeError(f"{public}: the CasADi body needs work memory, which the wrapper does not pass on")
    stub_body = _static_body_name(text, public)
    inner_body = _static_body_name(text, inner)
    own = re.compile(r"\b" + re.escape(inner) + r"(\(|_)")
    out = []
    for block in _blocks(text):
        first = block.lstrip("\n").split("\n", 1)[0]
        if first.startswith("CASADI_SYMBOL_EXPORT") and own.search(first):
            continue                                   # the rewritten body's own API: not exported
        if block.lstrip("\n").startswith(f"/* {public}:("):
            head = block.lstrip("\n").split("\n", 1)[0]
            block = head + "\n" + wrapper_body(public, inner_body, split.angles, f).replace(
                _placeholder, stub_body)
            if split.angles:
                block = trig.routine_c(public) + "\n" + block
        elif block.lstrip("\n").startswith(f"/* {inner}:("):
            block = _INPUT_READ.sub(r"arg[\1][\2]", block)      # the wrapper passes no NULL input
            block = _LIBM.sub(r"wbcgen_\1(", block)
            block = block.replace("=(2.*", "=(2*")   # CasADi's 2.*x: a double literal would promote a float x
        out.append(block)
    text = "\n\n".join(out)
    text = real_follows_wbc(text)
    for m in re.finditer(r"^static const casadi_int (casadi_s\d+)\[.*$\n", text, re.M):
        if len(re.findall(r"\b" + m.group(1) + r"\b", text)) <= 2:     # the #define and the definition
            text = text.replace(m.group(0), "")
    with open(c_path, "w") as fh:
        fh.write(text)
    with open(h_path) as fh:
        header = fh.read()
    with open(h_path, "w") as fh:
        fh.write(real_follows_wbc("".join(line for line in header.splitlines(keepends=True) if not own.search(line))))


def _renamed(f: ca.Function, name: str) -> ca.Function:
    ins = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    return ca.Function(name, ins, f.call(ins), [f.name_in(i) for i in range(f.n_in())],
                       [f.name_out(i) for i in range(f.n_out())])
