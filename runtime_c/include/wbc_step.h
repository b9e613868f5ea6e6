/*
 * wbc_step.h - the driver of a generated robot's control entry points: its kernel, then the numeric
 * half of the runtime.
 *
 *   wbc_step_tick:   NAME_wbc_kernels(q, v) -> wbc_tick_from_kernels      (thesis ch. 2-3 controllers)
 *   wbc_step_motion: NAME_motion(q, v, r_vel, r_acc) -> wbc_motion_solve  (thesis ch. 4 generators)
 *
 * The generated NAME_wbc_step.c holds only the robot's data and a call of its CasADi kernel with work
 * carved here; everything else (state checks, work layout, zero torque on failure) is this file's.
 *
 * Work layout of a tick:   [kernel outputs | kernel work | tick work]
 * Work layout of a motion: [kernel outputs | r_vel, r_acc | kernel work | solver work]
 * each block 8-byte aligned. No malloc, no stdio, no global mutable state.
 */
#ifndef WBC_STEP_H
#define WBC_STEP_H

#include <stddef.h>

#include "wbc_motion.h"
#include "wbc_tick.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The generated tick kernel: fills res[0..WBC_N_KERNEL_OUTPUTS-1] (wbc_kernel_outputs order, sizes
 * out_size) from q (nq) and v (nv), using kernel_work (kernel_work_bytes). Returns 0 on success. */
typedef int (*wbc_step_kernel_fn)(const wbc_real *q, const wbc_real *v, wbc_real *const *res,
                                  void *kernel_work);

typedef struct {
    const wbc_config *config;      /* the compiled config: a caller's config must have its sizes */
    wbc_step_kernel_fn kernel;
    size_t kernel_work_bytes;      /* bytes of the kernel's own work (its w and iw, each 8-byte aligned) */
    const size_t *out_size;        /* (WBC_N_KERNEL_OUTPUTS) numbers of each kernel output */
} wbc_step_desc;

/* The generated motion kernel (codegen/motion.py): fills its 11 outputs res[0..10], of sizes
 * [n_omega N, n_omega, n_omega, m_C N, m_C, m_C, m_A N, m_A, m_A, 3, 3] (Omega, its two right-hand
 * sides, C, d (2), A, b (2), p~_G, its rate). Returns 0 on success. */
typedef int (*wbc_motion_kernel_fn)(const wbc_real *q, const wbc_real *v, const wbc_real *r_vel, const wbc_real *r_acc,
                                    wbc_real *const *res, void *kernel_work);

#define WBC_MOTION_N_KERNEL_OUTPUTS 11

typedef struct {
    const wbc_config *config;      /* nv, nw, wheel_v and period of the robot */
    wbc_motion_kernel_fn kernel;
    size_t kernel_work_bytes;
    int N;                         /* unknowns Y = [pdot_G, omega_G, v]: nv + 6 */
    int n_omega;                   /* rows of Omega (whole-body generator) */
    int m_C;                       /* exact rows of the wheel generator */
    int m_A;                       /* least-squares (contact) rows of the wheel generator */
} wbc_motion_desc;

/* Bytes of work of wbc_step_tick for desc (with its own config). */
size_t wbc_step_work_size(const wbc_step_desc *desc);
/* Bytes of work of wbc_step_tick for desc run with config (of desc's sizes; its tasks may differ): 0 when
 * config is NULL or invalid. */
size_t wbc_step_work_size_for(const wbc_step_desc *desc, const wbc_config *config);

/* One control tick with config (desc->config or a caller's copy with the same sizes): see
 * NAME_wbc_step_with in the generated NAME_wbc.h. tau_out (na) is zeroed and info cleared before any
 * return. Returns a wbc_tick_status. */
int wbc_step_tick(const wbc_step_desc *desc, const wbc_config *config, const wbc_real *q, const wbc_real *v,
                  const wbc_reference *ref, const wbc_tick_settings *settings, void *work, size_t work_size,
                  wbc_real *tau_out, wbc_tick_info *info);

/* Bytes of work of wbc_step_motion for desc. */
size_t wbc_step_motion_work_size(const wbc_motion_desc *desc);

/* The desired whole-body motion of one tick (NAME_wbc_motion of NAME_wbc.h). Returns and sets
 * out->status, a wbc_motion_status; out is zeroed on failure. */
int wbc_step_motion(const wbc_motion_desc *desc, const wbc_real *q, const wbc_real *v,
                    const wbc_motion_reference *ref, int generator, void *work, size_t work_size,
                    wbc_motion_output *out);

#ifdef __cplusplus
}
#endif

#endif /* WBC_STEP_H */
