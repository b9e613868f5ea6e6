/*
 * wbc_active.c - the problem of one tick: the contacts in stance (wbc_reference.contact_active) and the
 * tasks that are on (wbc_reference.task_active). The generated kernel computes every contact; here the
 * rows of the contacts in stance are gathered, so that J_c, Lambda_c, Jbar_c, N_c, the friction rows and
 * the contact forces of every later step see only them (a config with nc = contacts in stance), and a
 * task that is off is dropped from the task list (it has no rows, no Lambda, no QP level).
 *
 * Defaults: contact_active NULL = every contact in stance; task_active NULL = every task on except the
 * SWING or LEG task of a contact in stance (its point is held by the contact constraint).
 */
#include "wbc_tick_internal.h"

/* Column-major (rows x n) src: the rows of the stance contacts (3 per contact) into dst (3 ns x n). */
static void gather_rows(int nc, int ns, int n, const int *contact, const wbc_real *src, wbc_real *dst)
{
    int i, j, r;
    for (j = 0; j < n; ++j) {
        for (i = 0; i < ns; ++i) {
            for (r = 0; r < 3; ++r) {
                dst[j * 3 * ns + 3 * i + r] = src[j * 3 * nc + 3 * contact[i] + r];
            }
        }
    }
}

/* Column-major (3 x 3 nc) or (3 x nc) src, per contact `width` columns: those of the stance contacts. */
static void gather_columns(int ns, int width, const int *contact, const wbc_real *src, wbc_real *dst)
{
    int i;
    for (i = 0; i < ns; ++i) {
        memcpy(dst + 3 * width * i, src + 3 * width * contact[i], sizeof(wbc_real) * (size_t)(3 * width));
    }
}

/* The stance contacts and the tasks on from the reference's masks; WBC_TICK_BAD_CONTACT_SET when a mask
 * entry is not 0 or 1 or no contact is in stance. */
static int select_sets(const wbc_config *c, const wbc_reference *ref, wbc_active *a)
{
    int i, t;
    a->ns = 0;
    a->signature = 0u;
    for (i = 0; i < c->nc; ++i) {
        const int on = ref->contact_active != NULL ? ref->contact_active[i] : 1;
        if (on != 0 && on != 1) {
            return WBC_TICK_BAD_CONTACT_SET;
        }
        if (on) {
            a->contact[a->ns++] = i;
            a->signature |= 1ul << i;
        }
    }
    if (a->ns == 0) {
        return WBC_TICK_BAD_CONTACT_SET;
    }
    a->ntask = 0;
    for (t = 0; t < c->ntask; ++t) {
        int on;
        if (ref->task_active != NULL) {
            on = ref->task_active[t];
            if (on != 0 && on != 1) {
                return WBC_TICK_BAD_CONTACT_SET;
            }
        } else {
            on = (c->task_type[t] != WBC_TASK_SWING && c->task_type[t] != WBC_TASK_LEG) ||
                 !((a->signature >> c->task_contact[t]) & 1ul);
        }
        if (on) {
            a->task[a->ntask++] = t;
            a->signature |= 1ul << (WBC_MAX_CONTACTS + t);
        }
    }
    return a->ntask > 0 ? WBC_TICK_OK : WBC_TICK_BAD_CONTACT_SET;
}

int wbc_active_select(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_reference *ref,
                      const wbc_active_buffers *buf, wbc_active *a)
{
    const int n = c->nv, ns0 = c->nc;
    int i, t, rc = select_sets(c, ref, a);
    if (rc != WBC_TICK_OK) {
        return rc;
    }
    a->c = *c;
    a->K = *K;
    a->ref = *ref;
    a->full = a->ns == c->nc && a->ntask == c->ntask;
    if (a->full) {
        return WBC_TICK_OK;   /* nothing to gather: the config and the kernel outputs as they are */
    }
    a->c.nc = a->ns;
    a->c.ntask = a->ntask;
    for (t = 0; t < a->ntask; ++t) {
        const int s = a->task[t];
        a->task_type[t] = c->task_type[s];
        a->task_level[t] = c->task_level[s];
        a->task_weight[t] = c->task_weight[s];
        a->task_frame[t] = c->task_frame != NULL ? c->task_frame[s] : -1;
        a->task_contact[t] = c->task_contact != NULL ? c->task_contact[s] : -1;
    }
    a->c.task_type = a->task_type;
    a->c.task_level = a->task_level;
    a->c.task_weight = a->task_weight;
    a->c.task_frame = a->task_frame;
    a->c.task_contact = a->task_contact;
    if (a->ns == ns0) {
        return WBC_TICK_OK;
    }
    for (i = 0; i < a->ns; ++i) {
        memcpy(a->wheel_rel_nominal + 3 * i, c->wheel_rel_nominal + 3 * a->contact[i], sizeof(wbc_real) * 3u);
    }
    a->c.wheel_rel_nominal = a->wheel_rel_nominal;
    gather_rows(ns0, a->ns, n, a->contact, K->Jc, buf->Jc);
    gather_rows(ns0, a->ns, n, a->contact, K->J_rel, buf->J_rel);
    gather_rows(ns0, a->ns, 1, a->contact, K->Jc_dot_v, buf->Jc_dot_v);
    gather_columns(a->ns, 3, a->contact, K->Rc, buf->Rc);
    gather_columns(a->ns, 1, a->contact, K->wheel_rel, buf->wheel_rel);
    a->K.Jc = buf->Jc;
    a->K.J_rel = buf->J_rel;
    a->K.Jc_dot_v = buf->Jc_dot_v;
    a->K.Rc = buf->Rc;
    a->K.wheel_rel = buf->wheel_rel;
    if (ref->wheel_rel != NULL) {
        gather_columns(a->ns, 1, a->contact, ref->wheel_rel, buf->ref_wheel_rel);
        a->ref.wheel_rel = buf->ref_wheel_rel;
    }
    return WBC_TICK_OK;
}

/* The stance contacts' forces (3 ns) into the contact order (3 nc), zero for the others. */
void wbc_active_scatter_forces(const wbc_active *a, int nc, const wbc_real *Fs, wbc_real *Fc)
{
    int i;
    wbc_real tmp[3 * WBC_MAX_CONTACTS];
    memcpy(tmp, Fs, sizeof(wbc_real) * (size_t)(3 * a->ns));
    memset(Fc, 0, sizeof(wbc_real) * (size_t)(3 * nc));
    for (i = 0; i < a->ns; ++i) {
        memcpy(Fc + 3 * a->contact[i], tmp + 3 * i, sizeof(wbc_real) * 3u);
    }
}
