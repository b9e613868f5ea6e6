/*
 * wbc_v2d.h - private to runtime_c/src: two-lane double vectors (GCC / clang vector extension) where
 * the target has them (SSE2, AArch64). WBC_V2D is defined when they are; every user keeps a portable
 * scalar path with the same sums (each lane is one chain of the scalar code).
 */
#ifndef WBC_V2D_H
#define WBC_V2D_H

#include <string.h>

#if defined(__GNUC__) && (defined(__SSE2__) || defined(__aarch64__))
#define WBC_V2D 1
typedef double wbc_v2d __attribute__((vector_size(16)));
static inline wbc_v2d v2_load(const double *p)
{
    wbc_v2d v;
    memcpy(&v, p, sizeof v);
    return v;
}
static inline void v2_store(double *p, wbc_v2d v) { memcpy(p, &v, sizeof v); }
static inline double v2_lane(wbc_v2d v, int l)
{
    double d[2];
    memcpy(d, &v, sizeof d);
    return d[l];
}
#endif

#endif /* WBC_V2D_H */
