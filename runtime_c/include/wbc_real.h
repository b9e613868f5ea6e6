/*
 * wbc_real.h - the one real type of the runtime, the generated kernels and the generated step.
 *
 * wbc_real is double unless the build defines WBC_REAL=float (`make ... wbc REAL=float` in a
 * generated folder passes -DWBC_REAL=float). The generated kernels define casadi_real from the same
 * macro, so one flag switches the whole controller. Only double and float are accepted.
 *
 *   WBC_R(1.5)         a literal of the type (1.5 or 1.5f): no float-to-double promotion
 *   WBC_PICK(d, f)     the double value d or the float value f. The numerical tolerances use it with
 *                      one rule: a double tolerance d = eps_d^p (eps_d = DBL_EPSILON = 2.2e-16) keeps
 *                      the same fraction of the digits in float, f = eps_f^p (eps_f = FLT_EPSILON =
 *                      1.2e-7), 2 digits: 1e-14 -> 6.4e-7, 1e-12 -> 4.9e-6, 1e-11 -> 1.4e-5,
 *                      1e-10 -> 3.8e-5, 1e-9 -> 1e-4, 1e-6 -> 2.2e-3, 1e-5 -> 6.1e-3. The double
 *                      values are the literals the runtime always had (bit-identical build).
 *   wbc_sqrt(x) ...    libm in the precision of the type (sqrt or sqrtf, ...; C99 <math.h>)
 *   WBC_EPSILON        DBL_EPSILON or FLT_EPSILON
 *   wbc_real_bits      uint64_t or uint32_t: the bits of a wbc_real (memcpy)
 *   WBC_TINY           a floor for a positive divisor: 1e-300 in double (as the runtime always used),
 *                      1e-30 in float; both are ~1e8 above the type's smallest normal (DBL_MIN 2.2e-308,
 *                      FLT_MIN 1.2e-38), so 1/WBC_TINY and products with it stay finite and normal
 *
 * The double build is bit-identical to the runtime before this header existed: every macro is the
 * plain double spelling there. wbc_real_size (wbc_tick.c) tells a loader which one it has.
 */
#ifndef WBC_REAL_H
#define WBC_REAL_H

#include <float.h>
#include <math.h>
#include <stdint.h>

#ifndef WBC_REAL
#define WBC_REAL double
#endif

#define WBC_REAL_KIND_double 1
#define WBC_REAL_KIND_float 2
#define WBC_REAL_PASTE_(a, b) a##b
#define WBC_REAL_PASTE(a, b) WBC_REAL_PASTE_(a, b)
#if WBC_REAL_PASTE(WBC_REAL_KIND_, WBC_REAL) == 2
#define WBC_REAL_IS_FLOAT 1
#elif WBC_REAL_PASTE(WBC_REAL_KIND_, WBC_REAL) == 1
#define WBC_REAL_IS_FLOAT 0
#else
#error "WBC_REAL must be double or float"
#endif

#if WBC_REAL_IS_FLOAT
typedef float wbc_real;
typedef uint32_t wbc_real_bits; /* an unsigned integer of the same size */
#define WBC_R(x) x##f
#define WBC_PICK(d, f) (f)
#define WBC_EPSILON FLT_EPSILON
#define WBC_TINY 1e-30f
#define wbc_sqrt sqrtf
#define wbc_fabs fabsf
#define wbc_sin sinf
#define wbc_cos cosf
#define wbc_acos acosf
#define wbc_atan2 atan2f
#define wbc_fmax fmaxf
#define wbc_fmin fminf
#define wbc_exp expf
#define wbc_log logf
#define wbc_round roundf
#else
typedef double wbc_real;
typedef uint64_t wbc_real_bits;
#define WBC_R(x) x
#define WBC_PICK(d, f) (d)
#define WBC_EPSILON DBL_EPSILON
#define WBC_TINY 1e-300
#define wbc_sqrt sqrt
#define wbc_fabs fabs
#define wbc_sin sin
#define wbc_cos cos
#define wbc_acos acos
#define wbc_atan2 atan2
#define wbc_fmax fmax
#define wbc_fmin fmin
#define wbc_exp exp
#define wbc_log log
#define wbc_round round
#endif

#endif /* WBC_REAL_H */
