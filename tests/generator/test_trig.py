"""codegen/trig.py: the generated (cos, sin) routine against libm, compiled as the generated code is.

Properties: ≤ 2 ulp against glibc's cos/sin (double) and cosf/sinf (float build) over the joint
range and near the multiples of π/2 — measured ≤ 1, asserted with the issue's margin of 2; outside the reduction's range (|x| > LIMIT, NaN, ±inf) the
routine's answer is libm's, bit for bit; the stored coefficients are what fit_coefficients derives;
the rewrite of a kernel onto (cos, sin) inputs computes the same function.
"""
from __future__ import annotations

import ctypes
import math
import os
import subprocess

import casadi as ca
import numpy as np
import pytest

from codegen import trig

HARNESS = r"""
#include <math.h>
%(routine)s
void run(const casadi_real *x, casadi_real *c, casadi_real *s, int n) { t_sincos(x, c, s, n); }
void ref(const casadi_real *x, casadi_real *c, casadi_real *s, int n)
{
  int i;
  for (i = 0; i < n; ++i) {
    c[i] = (casadi_real)(sizeof(casadi_real) == 4 ? cosf((float)x[i]) : cos(x[i]));
    s[i] = (casadi_real)(sizeof(casadi_real) == 4 ? sinf((float)x[i]) : sin(x[i]));
  }
}
"""


def _build(tmp_path, real: str, extra=()):
    src = tmp_path / f"trig_{real}.c"
    src.write_text(f"#define casadi_real {real}\n" + HARNESS % {"routine": trig.routine_c("t")})
    lib = tmp_path / f"libtrig_{real}.so"
    subprocess.run(["cc", "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-fPIC", "-shared", *extra,
                    str(src), "-o", str(lib), "-lm"], check=True)
    return ctypes.CDLL(str(lib))


def _call(lib, fn, x, dtype):
    x = np.ascontiguousarray(x, dtype=dtype)
    n = len(x) - len(x) % 4
    c, s = np.zeros(n, dtype), np.zeros(n, dtype)
    p = lambda a: a.ctypes.data_as(ctypes.c_void_p)  # noqa: E731
    getattr(lib, fn)(p(x), p(c), p(s), ctypes.c_int(n))
    return c, s


def _ulps(a, b, dtype):
    """|a − b| in units of the last place of b (the reference)."""
    b = b.astype(dtype)
    ulp = np.spacing(np.abs(b).astype(dtype)).astype(np.float64)
    return np.abs(a.astype(np.float64) - b.astype(np.float64)) / ulp


def _angles(limit: float, rng) -> np.ndarray:
    k = np.arange(-64, 65, dtype=np.float64)
    near = (k * (np.pi / 2))[:, None] + np.array([-3e-16, -1e-12, -1e-7, -1e-4, 0, 1e-4, 1e-7, 1e-12, 3e-16])
    return np.concatenate([rng.uniform(-4 * np.pi, 4 * np.pi, 200000), rng.uniform(-limit, limit, 50000),
                           near.ravel(), np.array([0.0, -0.0, 1e-300, 5e-324, 1e-8, np.pi / 4, -np.pi / 4]),
                           rng.uniform(-1e-3, 1e-3, 10000)])


@pytest.mark.parametrize("flags", [(), ("-ffp-contract=fast", "-march=native")], ids=["shipped", "fma"])
def test_double_within_two_ulp_of_libm(tmp_path, flags):
    lib = _build(tmp_path, "double", flags)
    x = _angles(trig.LIMIT_D, np.random.default_rng(1))
    x = x[: len(x) - len(x) % 4]
    c, s = _call(lib, "run", x, np.float64)
    cr, sr = _call(lib, "ref", x, np.float64)
    assert np.max(_ulps(c, cr, np.float64)) <= 2.0
    assert np.max(_ulps(s, sr, np.float64)) <= 2.0


def test_float_within_two_ulp_of_libm(tmp_path):
    lib = _build(tmp_path, "float")
    rng = np.random.default_rng(2)
    x = np.concatenate([rng.uniform(-4 * np.pi, 4 * np.pi, 200000), rng.uniform(-trig.LIMIT_F, trig.LIMIT_F, 50000),
                        np.arange(-64, 64) * np.float32(np.pi / 2), np.array([0.0, 1e-30, 1e-6, 0.785])])
    x = x.astype(np.float32)
    x = x[: len(x) - len(x) % 4]
    c, s = _call(lib, "run", x, np.float32)
    cr, sr = _call(lib, "ref", x, np.float32)
    assert np.max(_ulps(c, cr, np.float32)) <= 2.0
    assert np.max(_ulps(s, sr, np.float32)) <= 2.0


def test_outside_the_range_is_libm_bit_for_bit(tmp_path):
    lib = _build(tmp_path, "double")
    x = np.array([trig.LIMIT_D * 1.0001, -3e6, 1e22, np.inf, -np.inf, np.nan, 1e300, 2.0 ** 19 + 0.5,
                  -trig.LIMIT_D * 1.5, 3 * np.pi / 2 + 1e-9, 5 * np.pi, np.pi])
    c, s = _call(lib, "run", x, np.float64)
    cr, sr = _call(lib, "ref", x, np.float64)
    assert np.array_equal(c, cr, equal_nan=True) and np.array_equal(s, sr, equal_nan=True)
    # one bad lane does not disturb the others
    x = np.array([0.3, np.inf, -1.2, 5.0])
    c, s = _call(lib, "run", x, np.float64)
    assert c[0] == pytest.approx(math.cos(0.3), rel=3e-16) and np.isnan(c[1]) and s[2] == pytest.approx(math.sin(-1.2), rel=3e-16)


def test_stored_coefficients_are_the_fit():
    fit = trig.fit_coefficients()
    for key in ("SIN_D", "COS_D"):
        assert np.allclose(getattr(trig, key), fit[key], rtol=1e-15, atol=0), key
    for key in ("SIN_F", "COS_F"):
        assert np.allclose(getattr(trig, key), fit[key], rtol=1e-6, atol=0), key
    assert trig.SIN_D[0] == pytest.approx(-1 / 6, rel=1e-15) and trig.COS_D[0] == pytest.approx(1 / 24, rel=1e-15)


def test_cody_waite_parts_sum_to_half_pi_and_products_are_exact():
    from fractions import Fraction
    p1, p2, p3 = trig.P_D
    assert abs(Fraction(p1) + Fraction(p2) + Fraction(p3) - trig.PIO2) < Fraction(1, 2 ** 118)
    kmax = int(trig.LIMIT_D * 2 / math.pi) + 1
    for p in (p1, p2):      # k·P exact: P has 33 significant bits, k < 2^20
        m, e = math.frexp(p)
        assert int(m * 2 ** 33) == m * 2 ** 33 and kmax < 2 ** 20
    assert kmax * p2 <= 2.0 ** -24 and trig.TINY_D >= 2.0 ** -22    # the docstring's error budget
    kf = int(trig.LIMIT_F * 2 / math.pi) + 1
    assert kf * trig.P_F[1] <= 2.0 ** -5.5 and trig.TINY_F >= 2.0 ** -4


def test_split_trig_is_the_same_function():
    q = ca.SX.sym("q", 4)
    v = ca.SX.sym("v", 2)
    e = ca.vertcat(ca.cos(q[1]) * v[0] + ca.sin(q[1]) * ca.sin(q[3]), ca.cos(q[0] + q[2]), q[2] * ca.cos(q[3]))
    f = ca.Function("f", [q, v], [e], ["q", "v"], ["o"])
    sp = trig.split_trig(f)
    assert sp.angles == (1, 3) and sp.libm == 1       # cos(q0 + q2) is not an input entry
    rng = np.random.default_rng(3)
    for _ in range(5):
        qq, vv = rng.normal(size=4), rng.normal(size=2)
        a = np.array(sp.angles)
        cs = np.concatenate([np.cos(qq[a]), [0, 0], np.sin(qq[a]), [0, 0]])
        assert np.array_equal(np.array(f(qq, vv)), np.array(sp.function(qq, vv, cs)))
