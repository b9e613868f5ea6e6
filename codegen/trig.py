"""(cos, sin) of the joint angles once per call: a dependency-free, vectorizable C routine and the
rewrite that makes a kernel read them (docs/design.md §2, "trigonometry once per call").

Thesis of the routine (the classic argument reduction + kernel polynomials, written here from the
equations, coefficients derived by :func:`fit_coefficients`):

    x = k·π/2 + r,   k = round(x·2/π),   |r| ≤ π/4 (up to rounding),
    r = ((x − k·P1) − k·P2) − k·P3        (Cody–Waite: P1 + P2 + P3 = π/2, P1 and P2 with few enough
                                           significant bits that k·P1 and k·P2 are exact for |k| < 2^K),
    sin r = r + r·z·S(z),  cos r = 1 − (z/2 − z²·C(z)),  z = r²   (S, C minimax polynomials),
    (sin x, cos x) = (sin r, cos r), (cos r, −sin r), (−sin r, −cos r), (−cos r, sin r) for k mod 4 = 0..3,
    selected by bit operations, not branches: the shift trick below leaves k mod 4 in the low bits of
    x·2/π + 1.5·2^52, whose bit 0 picks (sin r, cos r) or (cos r, sin r) and bit 1 of k and of k + 1
    flip the signs of sin and cos. The range test is integer arithmetic on the bits too (for
    non-negative a, b below 2^63 the top bit of a − b says a < b), so the loop has no comparison.

k is rounded by the shift trick (x·2/π + 1.5·2^52) − 1.5·2^52, which is exact in round-to-nearest and
needs no libm. The main loop has no branches, so gcc -O2 vectorizes it; a second, scalar pass hands
to libm every angle outside |x| ≤ LIMIT (also NaN and ±inf) and every angle whose reduced argument
falls within TINY of a non-zero multiple of π/2. Why those bounds: the reduction's absolute error is
that of rounding r1 − k·P2 (r1 = x − k·P1 is exact), ≤ ulp(|r| + |k|·P2)/2, and the last term k·P3
adds ~1 ulp of r once |k|·P3 reaches it; LIMIT = 2^10 (1024 rad, |k| ≤ 652) keeps both below
0.5 ulp of r for |r| ≥ TINY = 2^-22 (|k|·P2 ≤ 2^-24), and the polynomials add ≤ 0.5 ulp: measured
≤ 1 ulp against glibc over |x| ≤ LIMIT, where 2^19 would allow 2 (tests/generator/test_trig.py
compiles the routine and compares). A joint that turns past 1024 rad (a wheel after ~160 turns) gets
libm's value, as before; in the kernels a wheel's angle is usually pruned (codegen/symmetry.py).

A float build (casadi_real = float) gets the float routine: the same equations with float constants
(P1, P2 of 11 bits), shorter polynomials and LIMIT = 64 (|k| ≤ 41: |k|·P2 ≤ 2^-5.6, so for
|r| ≥ TINY = 2^-4 the reduction stays within 0.5 float ulp); ≤ 1 float ulp against glibc's sinf/cosf.

The rewrite (:func:`split_trig`): a kernel's CasADi graph is replayed instruction by instruction and
every cos(q_i) / sin(q_i) of an input entry q_i becomes a read of an extra input ``cs`` =
[cos q_i…; sin q_i…]; the emitted public function (codegen/emit.py) computes ``cs`` with the routine
and calls the rewritten body, so the public signature is unchanged.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from decimal import Decimal, getcontext
from fractions import Fraction

import casadi as ca
import numpy as np

# ---- the coefficients ---------------------------------------------------------------------------

PIO2 = Fraction("1.570796326794896619231321691639751442098584699687552910487472")   # π/2, 60 digits

# Written down from fit_coefficients() (a test re-derives them and checks these are its values): the
# generated code must not depend on the BLAS or the numpy of the machine that generates it.
SIN_D = (-0.16666666666666666, 0.00833333333333095, -0.00019841269836759205, 2.755731610272264e-06, -2.5051131855098963e-08, 1.591812855656811e-10)
COS_D = (0.041666666666666664, -0.0013888888888887398, 2.4801587298765913e-05, -2.755731727175927e-07, 2.0876146260457033e-09, -1.1382631039074255e-11)
SIN_F = (-0.166666641831398, 0.008332748897373676, -0.00019587983842939138)
COS_F = (0.0416666641831398, -0.001388830365613103, 2.45480150624644e-05)


def _series(z: Decimal, kind: str, terms: int = 16) -> Decimal:
    """S(z) = (sin r − r)/r³ = Σ_{k≥1} (−1)^k z^(k−1)/(2k+1)!  or
    C(z) = (cos r − 1 + z/2)/z² = Σ_{k≥2} (−1)^k z^(k−2)/(2k)!,  z = r², to 50 digits."""
    n = 3 if kind == "sin" else 4
    fact = Decimal(math.factorial(n))
    out, zp, sign = Decimal(0), Decimal(1), -1 if kind == "sin" else 1
    for _ in range(terms):
        out += sign * zp / fact
        zp *= z
        fact *= (n + 1) * (n + 2)
        n += 2
        sign = -sign
    return out


def _solve(A: list[list[Decimal]], b: list[Decimal]) -> list[Decimal]:
    """Gaussian elimination with partial pivoting (exact enough at 50 digits)."""
    n = len(b)
    A = [row[:] for row in A]
    b = b[:]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(A[r][c]))
        A[c], A[p], b[c], b[p] = A[p], A[c], b[p], b[c]
        for r in range(c + 1, n):
            f = A[r][c] / A[c][c]
            A[r] = [x - f * y for x, y in zip(A[r], A[c])]
            b[r] -= f * b[c]
    out = [Decimal(0)] * n
    for r in range(n - 1, -1, -1):
        out[r] = (b[r] - sum(A[r][j] * out[j] for j in range(r + 1, n))) / A[r][r]
    return out


def _powers(x: Decimal, degree: int) -> list[Decimal]:
    out = [Decimal(1)]
    for _ in range(degree):
        out.append(out[-1] * x)
    return out


def _remez(kind: str, zmax: Decimal, degree: int, iterations: int = 12, grid: int = 1500) -> list[Decimal]:
    """Coefficients (ascending) of the degree-``degree`` polynomial p minimising max |p − g| on
    [0, zmax], g = S or C (Remez exchange at 50 digits, starting from the Chebyshev points)."""
    m = degree + 2
    xs = [zmax * Decimal((1 - math.cos(math.pi * i / (m - 1))) / 2) for i in range(m)]
    pts = [zmax * i / grid for i in range(grid + 1)]
    gp = [_series(z, kind) for z in pts]
    coef: list[Decimal] = []
    for _ in range(iterations):
        A = [_powers(x, degree) + [Decimal(-1 if i % 2 else 1)] for i, x in enumerate(xs)]
        sol = _solve(A, [_series(x, kind) for x in xs])
        coef = sol[:-1]
        err = []
        for z, g in zip(pts, gp):
            p = Decimal(0)
            for c in reversed(coef):
                p = p * z + c
            err.append(p - g)
        ext, start = [], 0
        for i in range(1, len(pts) + 1):
            if i == len(pts) or (err[i] > 0) != (err[start] > 0):
                ext.append(max(range(start, i), key=lambda j: abs(err[j])))
                start = i
        if len(ext) < m:
            break
        while len(ext) > m:
            ext = ext[1:] if abs(err[ext[0]]) < abs(err[ext[-1]]) else ext[:-1]
        xs = [pts[j] for j in ext]
    return coef


def fit_coefficients() -> dict[str, tuple[float, ...]]:
    """Minimax S and C on z ∈ [0, (π/4)²·1.0001] (absolute error; what reaches the result is
    z·(S_fit − S) relative to sin r and z²·(C_fit − C) absolute on cos r, both smaller). Double:
    degree 5 in z (sin to r^13, cos to r^14); float: degree 2 (r^7, r^8)."""
    getcontext().prec = 50
    zmax = (PIO2 / 2) ** 2 * Fraction(10001, 10000)
    zmax = Decimal(zmax.numerator) / Decimal(zmax.denominator)
    out = {}
    for key, kind, deg, typ in (("SIN_D", "sin", 5, np.float64), ("COS_D", "cos", 5, np.float64),
                                ("SIN_F", "sin", 2, np.float32), ("COS_F", "cos", 2, np.float32)):
        out[key] = tuple(float(typ(float(c))) for c in _remez(kind, zmax, deg))
    return out


# ---- the C routine ------------------------------------------------------------------------------

# Cody–Waite split of π/2: P1 = π/2 truncated to `bits` significant bits, P2 the next `bits`, P3 the
# rest rounded; exact rational arithmetic on π/2 to 60 digits. k·P1 and k·P2 are exact products for
# |k| < 2^(53 − bits) (double) — far more than LIMIT needs.


def _truncate(x: Fraction, bits: int) -> Fraction:
    e = math.floor(math.log2(x))
    scale = Fraction(2) ** (bits - 1 - e)
    return Fraction(math.floor(x * scale)) / scale


def cody_waite(bits: int, rounding=float) -> tuple[float, ...]:
    p1 = _truncate(PIO2, bits)
    p2 = _truncate(PIO2 - p1, bits)
    return (float(p1), float(p2), float(rounding(float(PIO2 - p1 - p2))))


P_D = cody_waite(33)
P_F = cody_waite(11, np.float32)
LIMIT_D = 2.0 ** 10          # |k| ≤ 652: k·P1, k·P2 exact (33 + 10 bits), |k|·P2 ≤ 2^-24 (module docstring)
LIMIT_F = 2.0 ** 6           # |k| ≤ 41: k·P1, k·P2 exact (11 + 6 bits of float's 24), |k|·P2 ≤ 2^-5.6
TINY_D = 2.0 ** -22          # |r| below which a k ≠ 0 angle goes to libm
TINY_F = 2.0 ** -4


def _bits(x: float, typ: str) -> int:
    """The IEEE bits of ``x`` as a ``typ`` (double or float)."""
    return int(np.array(x, dtype=np.float64 if typ == "double" else np.float32).view(
        np.uint64 if typ == "double" else np.uint32))


def _lit(x: float, suffix: str = "") -> str:
    return f"{x:.17e}{suffix}" if not suffix else f"{np.float32(x):.9e}{suffix}"


def _poly(coefs, var: str, suffix: str) -> str:
    s = _lit(coefs[-1], suffix)
    for c in reversed(coefs[:-1]):
        s = f"{_lit(c, suffix)} + {var} * ({s})"
    return s


def routine_c(prefix: str) -> str:
    """The C text of ``static void PREFIX_sincos(const casadi_real *x, casadi_real *c, casadi_real *s, int n)``
    (double and float bodies, chosen by sizeof(casadi_real)); ``n`` is a multiple of 4 at every call
    the generator emits, so gcc's very-cheap vectorizer takes the main loop without an epilogue."""
    parts = []
    for typ, sfx, P, S, C, lim, tiny, shift, fs, fc, fabs, bits, top in (
            ("double", "", P_D, SIN_D, COS_D, LIMIT_D, TINY_D, "6755399441055744.0", "sin", "cos", "fabs",
             "unsigned long long", 63),
            ("float", "f", P_F, SIN_F, COS_F, LIMIT_F, TINY_F, "12582912.0f", "sinf", "cosf", "fabsf",
             "unsigned int", 31)):
        half = "0.5" + sfx
        one = "1.0" + sfx
        u = "ULL" if sfx == "" else "U"
        mag = f"0x{(1 << top) - 1:X}{u}"
        lim_bits, tiny_bits = f"0x{_bits(lim, typ):X}{u}", f"0x{_bits(tiny, typ):X}{u}"
        parts.append(f"""static void {prefix}_sincos_{typ[0]}(const {typ} *restrict x, {typ} *restrict c, {typ} *restrict s, int n)
{{
  int i;
  {bits} bad = 0;
  for (i = 0; i < n; ++i) {{
    union {{ {typ} f; {bits} u; }} t, xb, rb, sr, cr, so, co;
    {typ} k, r, z;
    {bits} odd, ax, ar;
    t.f = x[i] * {_lit(2 / np.pi, sfx)} + {shift};
    k = t.f - {shift};
    r = ((x[i] - k * {_lit(P[0], sfx)}) - k * {_lit(P[1], sfx)}) - k * {_lit(P[2], sfx)};
    z = r * r;
    sr.f = r + r * z * ({_poly(S, 'z', sfx)});
    cr.f = {one} - ({half} * z - z * z * ({_poly(C, 'z', sfx)}));
    odd = 0{u} - (t.u & 1{u});
    so.u = ((sr.u & ~odd) | (cr.u & odd)) ^ ((t.u & 2{u}) << {top - 1});
    co.u = ((cr.u & ~odd) | (sr.u & odd)) ^ (((t.u + 1{u}) & 2{u}) << {top - 1});
    s[i] = so.f;
    c[i] = co.f;
    xb.f = x[i];
    rb.f = r;
    ax = xb.u & {mag};
    ar = rb.u & {mag};
    bad |= ({lim_bits} - ax) | ((ar - {tiny_bits}) & ~(ax - {tiny_bits}));
  }}
  if (bad >> {top}) {{
    for (i = 0; i < n; ++i) {{
      {typ} k = (x[i] * {_lit(2 / np.pi, sfx)} + {shift}) - {shift};
      {typ} r = ((x[i] - k * {_lit(P[0], sfx)}) - k * {_lit(P[1], sfx)}) - k * {_lit(P[2], sfx)};
      if (!({fabs}(x[i]) <= {_lit(lim, sfx)}) || (k != 0 && {fabs}(r) < {_lit(tiny, sfx)})) {{
        s[i] = {fs}(x[i]);
        c[i] = {fc}(x[i]);
      }}
    }}
  }}
}}
""")
    parts.append(f"""/* (cos x_i, sin x_i), i < n: codegen/trig.py (Cody-Waite reduction, minimax polynomials, libm for
   |x| beyond the reduction's exact range); the float routine in a casadi_real = float build. */
static void {prefix}_sincos(const casadi_real *x, casadi_real *c, casadi_real *s, int n)
{{
  if (sizeof(casadi_real) == sizeof(float)) {prefix}_sincos_f((const float *)x, (float *)c, (float *)s, n);
  else {prefix}_sincos_d((const double *)x, (double *)c, (double *)s, n);
}}
""")
    return "\n".join(parts)


# ---- the rewrite --------------------------------------------------------------------------------

PAD = 4      # the routine's n: a multiple of 4 (2 double lanes of SSE2, 4 of AVX; no epilogue)


def padded(n: int) -> int:
    return -(-n // PAD) * PAD


@dataclass(frozen=True)
class TrigSplit:
    """``function`` = the kernel with inputs (…, cs): cs = [cos q_a, 0…; sin q_a, 0…] for a in
    ``angles`` (entries of input 0, ascending), each half padded to ``padded(n)``; ``libm`` = cos/sin left to libm (arguments that are
    not an input entry, e.g. a coupled joint's q_full)."""
    function: ca.Function
    angles: tuple[int, ...]
    libm: int


def split_trig(f: ca.Function, name: str | None = None) -> TrigSplit:
    """Replay the SX algorithm of ``f``; cos/sin of an entry of input 0 become reads of cs."""
    n_in = f.n_in()
    ins = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(n_in)]
    # first pass: which entries of input 0 reach a cos or sin
    holder: dict[int, int] = {}
    angles: list[int] = []
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        o = f.instruction_output(k)
        if op == ca.OP_INPUT:
            i, nz = f.instruction_input(k)
            holder[o[0]] = nz if i == 0 else -1
        elif op == ca.OP_OUTPUT:
            continue
        else:
            if op in (ca.OP_COS, ca.OP_SIN):
                a = holder.get(f.instruction_input(k)[0], -1)
                if a >= 0 and a not in angles:
                    angles.append(a)
            holder[o[0]] = -1
    angles.sort()
    n = len(angles)
    npad = padded(n)
    cs = ca.SX.sym("cs", 2 * npad)
    slot = {a: j for j, a in enumerate(angles)}
    work: dict[int, ca.SX] = {}
    holder = {}
    outs = [ca.SX(f.sparsity_out(i)) for i in range(f.n_out())]
    nz_in = [ins[i].nonzeros() for i in range(n_in)]
    libm = 0
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        o = f.instruction_output(k)
        a = f.instruction_input(k)
        if op == ca.OP_INPUT:
            work[o[0]] = nz_in[a[0]][a[1]]
            holder[o[0]] = a[1] if a[0] == 0 else -1
            continue
        if op == ca.OP_OUTPUT:
            outs[o[0]].nz[o[1]] = work[a[0]]
            continue
        if op == ca.OP_CONST:
            val = ca.SX(f.instruction_constant(k))
        elif op in (ca.OP_COS, ca.OP_SIN) and holder.get(a[0], -1) >= 0:
            j = slot[holder[a[0]]]
            val = cs[j] if op == ca.OP_COS else cs[npad + j]
        elif len(a) == 1:
            libm += op in (ca.OP_COS, ca.OP_SIN)
            val = ca.SX.unary(op, work[a[0]])
        else:
            val = ca.SX.binary(op, work[a[0]], work[a[1]])
        work[o[0]] = val
        holder[o[0]] = -1
    g = ca.Function(name or f"{f.name()}_cs", ins + [cs], outs,
                    [f.name_in(i) for i in range(n_in)] + ["cs"], [f.name_out(i) for i in range(f.n_out())])
    return TrigSplit(g, tuple(angles), libm)
