/*
 * wbc_v2d.h - private to runtime_c/src: two-lane wbc_real vectors (GCC / clang vector extension) where
 * the target has them (SSE2, AArch64). WBC_V2D is defined when they are; every user keeps a portable
 * scalar path with the same sums (each lane is one chain of the scalar code).
 */
#ifndef WBC_V2D_H
#define WBC_V2D_H

#include <string.h>

#include "wbc_real.h"

#if defined(__GNUC__) && (defined(__SSE2__) || defined(__aarch64__))
#define WBC_V2D 1
/* two lanes of the real type (16 bytes of double, 8 of float); wbc_v2i: the lane masks of a comparison */
typedef wbc_real wbc_v2d __attribute__((vector_size(2 * sizeof(wbc_real))));
#if WBC_REAL_IS_FLOAT
typedef int wbc_v2i __attribute__((vector_size(2 * sizeof(int))));
#else
typedef long long wbc_v2i __attribute__((vector_size(2 * sizeof(long long))));
#endif
static inline wbc_v2d v2_load(const wbc_real *p)
{
    wbc_v2d v;
    memcpy(&v, p, sizeof v);
    return v;
}
static inline void v2_store(wbc_real *p, wbc_v2d v) { memcpy(p, &v, sizeof v); }
static inline wbc_real v2_lane(wbc_v2d v, int l)
{
    wbc_real d[2];
    memcpy(d, &v, sizeof d);
    return d[l];
}
#endif

#endif /* WBC_V2D_H */
