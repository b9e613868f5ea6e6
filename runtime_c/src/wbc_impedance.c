/*
 * wbc_impedance.c - the tasks of a tick and their impedance torques: each task's own impedance
 * (3.4)-(3.6) and (4.31), the impedances acting through every level (3.7)-(3.9), (4.34b), and the
 * prioritized impedance Gamma (3.10).
 */
#include "wbc_tick_internal.h"

#include "wbc_linalg.h"

/* (4.31): ti += J_h' [k (h^d - h) + d (hdot^d - J_h v)], h = p~_G[z] = e_z' R_b'(p_G - p_b), its
 * Jacobian J_h = e_z' (R_b' J_G,lin - E_vb + [p~_G]x E_wb) (4.18a). */
static void height_impedance(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *v,
                             const wbc_reference *ref, const wbc_tick_model *md, wbc_task_ws *tk,
                             wbc_real *ti)
{
    const int n = c->nv;
    const wbc_real *Rb = md->Rb;
    wbc_real d[3], prel[3], hv = 0, e;
    int i, j;
    for (i = 0; i < 3; ++i) d[i] = K->com[i] - K->p_b[i];
    wbc_mat3_tvec(Rb, d, prel);
    for (j = 0; j < n; ++j) {
        wbc_real s = 0;
        for (i = 0; i < 3; ++i) s += Rb[3 * i + 2] * md->JG[i * n + j];
        if (j == 2) s -= WBC_R(1.0);
        if (j == 3) s += -prel[1];
        if (j == 4) s += prel[0];
        tk->Jh[j] = s;
        hv += s * v[j];
    }
    e = c->rel_height_kp * (ref->height - prel[2]) + c->rel_height_kd * (ref->height_vel - hv);
    for (j = 0; j < n; ++j) ti[j] += tk->Jh[j] * e;
}

/* ORIENTATION task: the base orientation in the base frame, J = [0 1 0] (omega_b = v[3..5]), Jdot v = 0,
 * e = K_p R_b' log(R_d R_b') + K_d (omega_d - omega_b) per base axis (the task form of (3.7a)). */
static void orientation_task(const wbc_config *c, const wbc_real *v, const wbc_reference *ref,
                             const wbc_tick_model *md, wbc_real *J, wbc_real *Jdv, wbc_real *xdd, wbc_real *ti)
{
    const int n = c->nv;
    wbc_real Re[9], er[3], eb[3];
    int i;
    memset(J, 0, sizeof(wbc_real) * (size_t)(3 * n));
    memset(ti, 0, sizeof(wbc_real) * (size_t)n);
    wbc_mat3_mul_nt(ref->base_rot, md->Rb, Re);
    wbc_so3_log(Re, er);
    wbc_mat3_tvec(md->Rb, er, eb);
    for (i = 0; i < 3; ++i) {
        J[i * n + 3 + i] = WBC_R(1.0);
        Jdv[i] = 0;
        xdd[i] = 0;
        ti[3 + i] = c->orientation_kp[i] * eb[i] + c->orientation_kd[i] * (ref->base_omega[i] - v[3 + i]);
    }
}

/* SWING task of contact ic: its point p_c, J_c rows and Jdot_c v (of every contact's kernel outputs,
 * Kall), e = K_p (p_d - p_c) + K_d (pdot_d - J_c v) per world axis, xdd = pddot_d (3.6). */
static void swing_task(const wbc_config *c, const wbc_task_ws *tk, int ic, const wbc_real *v,
                       const wbc_reference *ref, wbc_real *J, wbc_real *Jdv, wbc_real *xdd, wbc_real *ti)
{
    const int n = c->nv, k = 3 * tk->nc_all;
    const wbc_real *p = tk->Kall->p_c + 3 * ic;
    wbc_real e[3];
    int i, j;
    for (i = 0; i < 3; ++i) {
        wbc_real vel = 0;
        for (j = 0; j < n; ++j) {
            J[i * n + j] = tk->Kall->Jc[j * k + 3 * ic + i];
            vel += J[i * n + j] * v[j];
        }
        Jdv[i] = tk->Kall->Jc_dot_v[3 * ic + i];
        xdd[i] = ref->swing_acc != NULL ? ref->swing_acc[3 * ic + i] : WBC_R(0.0);
        e[i] = c->swing_kp[i] * ((ref->swing_pos != NULL ? ref->swing_pos[3 * ic + i] : p[i]) - p[i]) +
               c->swing_kd[i] * ((ref->swing_vel != NULL ? ref->swing_vel[3 * ic + i] : WBC_R(0.0)) - vel);
    }
    wbc_la_matvec_t(3, n, J, e, ti);
}

/* LEG task of contact ic (5.83)-(5.84): its leg CoM p~ relative to the base (base axes), J_p = [0 S_d J^p]
 * and Jdot_p v (of every contact's kernel outputs, Kall), e = K_sw (p~_d - p~) + K_sw,d (p~dot_d - J_p v)
 * per base axis, plus the tendon (5.84) on base x, y: K_p (P~_rest - p~) + D_p (0 - p~dot); xdd = p~ddot_d. */
static void leg_task(const wbc_config *c, const wbc_task_ws *tk, int ic, const wbc_real *v,
                     const wbc_reference *ref, wbc_real *J, wbc_real *Jdv, wbc_real *xdd, wbc_real *ti)
{
    const int n = c->nv, k = 3 * tk->nc_all;
    const wbc_real *p = tk->Kall->leg_p + 3 * ic, *rest = c->leg_rest + 3 * ic;
    wbc_real e[3];
    int i, j;
    for (i = 0; i < 3; ++i) {
        wbc_real vel = 0;
        for (j = 0; j < n; ++j) {
            J[i * n + j] = tk->Kall->leg_J[j * k + 3 * ic + i];
            vel += J[i * n + j] * v[j];
        }
        Jdv[i] = tk->Kall->leg_Jdot_v[3 * ic + i];
        xdd[i] = ref->leg_acc != NULL ? ref->leg_acc[3 * ic + i] : WBC_R(0.0);
        e[i] = c->leg_com_kp[i] * ((ref->leg_pos != NULL ? ref->leg_pos[3 * ic + i] : p[i]) - p[i]) +
               c->leg_com_kd[i] * ((ref->leg_vel != NULL ? ref->leg_vel[3 * ic + i] : WBC_R(0.0)) - vel);
        if (i < 2) {
            e[i] += c->tendon_kp[i] * (rest[i] - p[i]) - c->tendon_kd[i] * vel;
        }
    }
    wbc_la_matvec_t(3, n, J, e, ti);
}

/* (3.4) CENTROIDAL: the 6 rows of J_G (quadruped bodies), e = [K_p (p_G^d - p_G) + K_d (v_G^d - v_G);
 * D_w (0 - k_G)], xdd = [com_acc; com_ang_acc]; COM its rows 0-2, ANGMOM its rows 3-5 (the two sub-tasks
 * of the P-HWQP split, thesis Fig. 3.6). The altitude impedance (4.31) goes with the CoM rows. */
static void centroidal_rows(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *v,
                            const wbc_reference *ref, const wbc_tick_model *md, wbc_task_ws *tk, int type,
                            wbc_real *J, wbc_real *Jdv, wbc_real *xdd, wbc_real *ti)
{
    const int n = c->nv, r0 = type == WBC_TASK_ANGMOM ? 3 : 0, m = type == WBC_TASK_CENTROIDAL ? 6 : 3;
    wbc_real e[6];
    int i;
    for (i = 0; i < 3; ++i) {
        e[i] = c->com_kp[i] * (ref->com_pos[i] - K->com[i]) + c->com_kd[i] * (ref->com_vel[i] - K->com_vel_k[i]);
        e[3 + i] = c->angmom_kd[i] * (WBC_R(0.0) - K->com_vel_k[3 + i]);
    }
    memcpy(J, md->JG + r0 * n, sizeof(wbc_real) * (size_t)(m * n));
    for (i = 0; i < m; ++i) {
        Jdv[i] = K->JG_dot_v[r0 + i];
        xdd[i] = r0 + i < 3 ? ref->com_acc[r0 + i] : ref->com_ang_acc[r0 + i - 3];
    }
    wbc_la_matvec_t(m, n, J, e + r0, ti);
    if (type != WBC_TASK_ANGMOM && ref->has_height) height_impedance(c, K, v, ref, md, tk, ti);
}

/* reference.build_tasks: J, Jdot_v, xdd_ref and the own impedance tau_im of each task: (3.4) centroidal,
 * (3.5) wheels, (3.6) frames and swing feet, (3.7a) as a task: the base orientation, (5.83) swing legs. */
void wbc_task_build(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *q, const wbc_real *v,
                    const wbc_reference *ref, const wbc_tick_model *md, wbc_task_ws *tk)
{
    const int n = c->nv;
    int t, i, j;
    for (t = 0; t < c->ntask; ++t) {
        const int r0 = tk->row0[t], m = tk->row0[t + 1] - r0;
        wbc_real *J = tk->J + r0 * n, *Jdv = tk->Jdv + r0, *xdd = tk->xdd + r0, *ti = tk->tauim + t * n;
        wbc_real e[6];
        if (c->task_type[t] == WBC_TASK_CENTROIDAL || c->task_type[t] == WBC_TASK_COM ||
            c->task_type[t] == WBC_TASK_ANGMOM) {
            centroidal_rows(c, K, v, ref, md, tk, c->task_type[t], J, Jdv, xdd, ti);
        } else if (c->task_type[t] == WBC_TASK_ORIENTATION) {
            orientation_task(c, v, ref, md, J, Jdv, xdd, ti);
        } else if (c->task_type[t] == WBC_TASK_SWING) {
            swing_task(c, tk, c->task_contact[t], v, ref, J, Jdv, xdd, ti);
        } else if (c->task_type[t] == WBC_TASK_LEG) {
            leg_task(c, tk, c->task_contact[t], v, ref, J, Jdv, xdd, ti);
        } else if (c->task_type[t] == WBC_TASK_WHEELS) {
            for (i = 0; i < m * n; ++i) {
                J[i] = 0;
            }
            for (i = 0; i < n; ++i) {
                ti[i] = 0;
            }
            for (i = 0; i < m; ++i) {
                const int iv = c->wheel_v[i];
                J[i * n + iv] = WBC_R(1.0);
                Jdv[i] = 0;
                xdd[i] = ref->wheel_acc[i];
                ti[iv] += c->wheel_kp * (ref->wheel_pos[i] - q[iv + 1]) +
                          c->wheel_kd * (ref->wheel_vel[i] - v[iv]);
            }
        } else {
            const int f = c->task_frame[t];
            wbc_real p[3], R[9], Rd[9], Re[9], er[3], vel[6];
            const wbc_real *pd = p, *Rdp = R;
            for (i = 0; i < 3; ++i) {
                p[i] = K->frame_p[3 * f + i];
                for (j = 0; j < 3; ++j) {
                    R[3 * i + j] = K->frame_R[(3 * f + j) * 3 + i];
                }
            }
            for (i = 0; i < 6; ++i) {
                for (j = 0; j < n; ++j) {
                    J[i * n + j] = md->fJ[(6 * f + i) * n + j];
                }
                Jdv[i] = K->frame_Jdot_v[6 * f + i];
                xdd[i] = ref->frame_acc != NULL ? ref->frame_acc[6 * f + i] : WBC_R(0.0);
            }
            if (ref->frame_has_pos != NULL && ref->frame_has_pos[f]) {
                pd = ref->frame_pos + 3 * f;
            }
            if (ref->frame_has_rot != NULL && ref->frame_has_rot[f]) {
                Rdp = ref->frame_rot + 9 * f;
            }
            memcpy(Rd, Rdp, sizeof(Rd));
            wbc_mat3_mul_nt(Rd, R, Re);
            wbc_so3_log(Re, er);
            wbc_la_matvec(6, n, J, v, vel);
            for (i = 0; i < 3; ++i) {
                e[i] = pd[i] - p[i];
                e[3 + i] = er[i];
            }
            for (i = 0; i < 6; ++i) {
                const wbc_real vr = ref->frame_vel != NULL ? ref->frame_vel[6 * f + i] : WBC_R(0.0);
                e[i] = c->frame_kp[i] * e[i] + c->frame_kd[i] * (vr - vel[i]);
            }
            wbc_la_matvec_t(6, n, J, e, ti);
        }
    }
}

/* The leg roles of a trot (thesis 5.3.9) from the stance mask: two diagonal legs swinging. role = swing
 * front, swing hind, stance front, stance hind (front: leg_rest x > 0, left: y > 0); 0 without a LEG task
 * on, without four legs, or when the swing set is not a diagonal pair. */
static int trot_roles(const wbc_config *c, int nc, const wbc_reference *ref, int role[4])
{
    int sw[4], st[4], nsw = 0, nst = 0, i, legs = 0;
    for (i = 0; i < c->ntask; ++i) {
        legs |= c->task_type[i] == WBC_TASK_LEG;
    }
    if (!legs || nc != 4 || ref->contact_active == NULL) {
        return 0;
    }
    for (i = 0; i < 4; ++i) {
        if (ref->contact_active[i]) {
            st[nst++] = i;
        } else {
            sw[nsw++] = i;
        }
    }
    if (nsw != 2 || (c->leg_rest[3 * sw[0]] > WBC_R(0.0)) == (c->leg_rest[3 * sw[1]] > WBC_R(0.0)) ||
        (c->leg_rest[3 * sw[0] + 1] > WBC_R(0.0)) == (c->leg_rest[3 * sw[1] + 1] > WBC_R(0.0))) {
        return 0;
    }
    role[0] = c->leg_rest[3 * sw[0]] > WBC_R(0.0) ? sw[0] : sw[1];
    role[1] = role[0] == sw[0] ? sw[1] : sw[0];
    role[2] = c->leg_rest[3 * st[0]] > WBC_R(0.0) ? st[0] : st[1];
    role[3] = role[2] == st[0] ? st[1] : st[0];
    return 1;
}

/*
 * (5.85)-(5.86): Gamma_f = J_f' [K e_f + D e_f'], Gamma_h likewise, while two diagonal legs swing. Rows
 * (axis, leg a, leg b, s) of roles (0 swf, 1 swh, 2 stf, 3 sth): J = S_axis (J_p,a + s J_p,b) and
 * e = -S_axis[(p~_a - P~_a) + s (p~_b - P~_b)], with P~ = leg_rest on x, y and 0 on z (the z rows hold the
 * swing legs level; (5.86c,d) print p~_swf + p~_swh^d there, the Jacobian's sign is kept: erratum), so
 * e' = -J v. The x rows pair a swing leg with the stance leg of its side, the y rows with that of its end.
 */
static void leg_pair_impedance(const wbc_config *c, const wbc_task_ws *tk, const wbc_reference *ref,
                               const wbc_real *v, wbc_real *tau)
{
    static const int rows[6][4] = {{0, 0, 3, 1}, {1, 0, 2, 1}, {2, 0, 1, -1},
                                   {0, 1, 2, 1}, {1, 1, 3, 1}, {2, 1, 0, -1}};
    const int n = c->nv, nc = tk->nc_all, k = 3 * nc;
    int role[4], r, j;
    if (!trot_roles(c, nc, ref, role)) {
        return;
    }
    for (r = 0; r < 6; ++r) {
        const int ax = rows[r][0], a = role[rows[r][1]], b = role[rows[r][2]];
        const wbc_real sg = (wbc_real)rows[r][3];
        const wbc_real *Ja = tk->Kall->leg_J + 3 * a + ax, *Jb = tk->Kall->leg_J + 3 * b + ax;
        const wbc_real ra = ax < 2 ? c->leg_rest[3 * a + ax] : WBC_R(0.0);
        const wbc_real rb = ax < 2 ? c->leg_rest[3 * b + ax] : WBC_R(0.0);
        const wbc_real e = -((tk->Kall->leg_p[3 * a + ax] - ra) + sg * (tk->Kall->leg_p[3 * b + ax] - rb));
        wbc_real row[WBC_MAX_NV], ev = 0, f;
        for (j = 0; j < n; ++j) {
            row[j] = Ja[j * k] + sg * Jb[j * k];
            ev -= row[j] * v[j];
        }
        f = c->leg_pair_kp[ax] * e + c->leg_pair_kd[ax] * ev;
        for (j = 0; j < n; ++j) {
            tau[j] += row[j] * f;
        }
    }
}

/* (3.7)-(3.9), (4.34b), (5.85): the impedances acting through every level. */
void wbc_task_indirect_impedance(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *q,
                                 const wbc_real *v, const wbc_reference *ref, const wbc_tick_model *md,
                                 wbc_task_ws *tk)
{
    const int n = c->nv;
    wbc_real *tau = tk->tauind;
    const wbc_real *Rb = md->Rb;
    wbc_real Re[9], er[3], eb[3], a[3], b[3];
    int i, kk;
    for (i = 0; i < n; ++i) {
        tau[i] = 0;
    }
    /* (3.7a) base orientation, gains per base axis */
    wbc_mat3_mul_nt(ref->base_rot, Rb, Re);
    wbc_so3_log(Re, er);
    wbc_mat3_tvec(Rb, er, eb);
    for (i = 0; i < 3; ++i) {
        a[i] = c->base_rot_kp[i] * eb[i] + c->base_rot_kd[i] * (ref->base_omega[i] - v[3 + i]);
    }
    wbc_mat3_vec(Rb, a, b);
    wbc_mat3_tvec(Rb, b, a);
    for (i = 0; i < 3; ++i) {
        tau[3 + i] += a[i];
    }
    /* (3.7b) base position */
    if (ref->has_base_pos) {
        wbc_real vw[3];
        wbc_mat3_vec(Rb, v, vw);
        for (i = 0; i < 3; ++i) {
            a[i] = c->base_pos_kp[i] * (ref->base_pos[i] - K->p_b[i]) +
                   c->base_pos_kd[i] * (ref->base_vel[i] - vw[i]);
        }
        wbc_mat3_tvec(Rb, a, b);
        for (i = 0; i < 3; ++i) {
            tau[i] += b[i];
        }
    }
    /* (3.8) wheel centres relative to the base */
    for (kk = 0; kk < c->nc; ++kk) {
        const wbc_real *pdes = ref->wheel_rel != NULL ? ref->wheel_rel + 3 * kk : c->wheel_rel_nominal + 3 * kk;
        const wbc_real *Jr = md->Jrel + 3 * kk * n;
        wbc_real jv[3];
        wbc_la_matvec(3, n, Jr, v, jv);
        for (i = 0; i < 3; ++i) {
            a[i] = c->wheel_rel_kp[i] * (pdes[i] - K->wheel_rel[3 * kk + i]) - c->wheel_rel_kd[i] * jv[i];
        }
        wbc_la_matvec_t_acc(3, n, Jr, a, tau);
    }
    /* (4.34b) wheel centres level along z_b: contacts 2..nc against the first */
    if (c->level_z_kp != WBC_R(0.0) || c->level_z_kd != WBC_R(0.0)) {
        const wbc_real *J0 = md->Jrel + 2 * n;
        for (kk = 1; kk < c->nc; ++kk) {
            const wbc_real *Jk = md->Jrel + (3 * kk + 2) * n;
            wbc_real dz = K->wheel_rel[2] - K->wheel_rel[3 * kk + 2], dzv = 0, f;
            for (i = 0; i < n; ++i) dzv += (J0[i] - Jk[i]) * v[i];
            f = -c->level_z_kp * dz - c->level_z_kd * dzv;
            for (i = 0; i < n; ++i) tau[i] += (J0[i] - Jk[i]) * f;
        }
    }
    leg_pair_impedance(c, tk, ref, v, tau);
    /* (3.9) joint-limit potential */
    if (c->limit_kp != WBC_R(0.0)) {
        for (i = 0; i < c->na; ++i) {
            const int iv = c->act_v[i];
            const wbc_real qa = q[iv + 1], va = v[iv];
            const wbc_real lo = c->q_lower[i] + c->limit_margin, hi = c->q_upper[i] - c->limit_margin;
            if (qa < lo) {
                tau[iv] += c->limit_kp * (lo - qa) - c->limit_kd * va;
            } else if (qa > hi) {
                tau[iv] += c->limit_kp * (hi - qa) - c->limit_kd * va;
            }
        }
    }
}

/* (3.10): Gamma = sum_t J_pre' Jbar' (tau_im,t + tau_ind); u (n) scratch. */
void wbc_task_gamma(const wbc_config *c, const wbc_priority_ws *pr, wbc_task_ws *tk, wbc_real *u)
{
    const int n = c->nv;
    int t, i;
    for (i = 0; i < n; ++i) {
        tk->Gamma[i] = 0;
    }
    for (t = 0; t < c->ntask; ++t) {
        const int r0 = tk->row0[t], m = tk->row0[t + 1] - r0;
        wbc_real y[WBC_MAX_NV];
        for (i = 0; i < n; ++i) {
            u[i] = tk->tauim[t * n + i] + tk->tauind[i];
        }
        wbc_la_matvec(m, n, pr->JbarT + r0 * n, u, y);
        wbc_la_matvec_t_acc(m, n, pr->Jp + r0 * n, y, tk->Gamma);
    }
}
