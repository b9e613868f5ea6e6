/*
 * wbc_gait.c - Algorithm 2 of thesis section 5.3.5, the state machine of the continuous trot (5.53),
 * in the repository's leg order fl, fr, hl, hr (see wbc_legged.h).
 */
#include "wbc_legged.h"

#include <math.h>
#include <stddef.h>

/* Fraction of T_sw after which a touch-down is believed (both the 3- and the 4-contact rule). */
#define EARLIEST_LANDING WBC_R(0.6)

/* S_control of step i: odd steps swing FL-HR (thesis [0 1 0 1] in FL, FR, HR, HL order), even steps
 * FR-HL. */
static void parity_control(int step, int *s)
{
    int odd = step % 2 == 1;
    s[WBC_LEG_FL] = odd ? 0 : 1;
    s[WBC_LEG_FR] = odd ? 1 : 0;
    s[WBC_LEG_HL] = odd ? 1 : 0;
    s[WBC_LEG_HR] = odd ? 0 : 1;
}

static int params_check(const wbc_gait_params *p)
{
    if (!isfinite(p->T_b) || !isfinite(p->T_sw) || !isfinite(p->sigma) || !isfinite(p->H) ||
        !isfinite(p->H_Gb)) {
        return WBC_LEGGED_NONFINITE_INPUT;
    }
    return (p->T_sw > WBC_R(0.0) && p->sigma > WBC_R(0.0)) ? WBC_LEGGED_OK : WBC_LEGGED_INVALID_ARGUMENT;
}

int wbc_gait_init(const wbc_gait_params *params, wbc_gait_state *state)
{
    int k, st;
    if (params == NULL || state == NULL) return WBC_LEGGED_NULL_INPUT;
    st = params_check(params);
    if (st != WBC_LEGGED_OK) return st;
    state->step = 1;
    state->t_o = params->T_b;
    state->h_start = params->H;
    for (k = 0; k < 4; ++k) state->s_control[k] = 1;
    return WBC_LEGGED_OK;
}

static int mode_of(const int *s)
{
    int n = s[0] + s[1] + s[2] + s[3];
    return n == 4 ? WBC_LEGGED_STANCE : (n == 3 ? WBC_LEGGED_WALK : WBC_LEGGED_TROT);
}

static void output_clear(wbc_gait_output *out)
{
    int k;
    for (k = 0; k < 4; ++k) out->s_control[k] = 0;
    out->n_level = 0;
    out->mode = 0;
    out->step = 0;
    out->switched = 0;
    out->t_o = 0;
    out->phase = 0;
    out->h_start = 0;
}

static int inputs_check(const wbc_gait_params *params, const wbc_gait_state *state, wbc_real t,
                        const int *s_contact)
{
    int k, st = params_check(params);
    if (st != WBC_LEGGED_OK) return st;
    if (!isfinite(t) || !isfinite(state->t_o) || !isfinite(state->h_start)) return WBC_LEGGED_NONFINITE_INPUT;
    if (state->step < 1) return WBC_LEGGED_INVALID_ARGUMENT;
    for (k = 0; k < 4; ++k) {
        if ((s_contact[k] != 0 && s_contact[k] != 1) ||
            (state->s_control[k] != 0 && state->s_control[k] != 1)) {
            return WBC_LEGGED_INVALID_ARGUMENT;
        }
    }
    return WBC_LEGGED_OK;
}

/* Algorithm 2, executed every control tick. */
int wbc_gait_tick(const wbc_gait_params *params, wbc_gait_state *state, wbc_real t,
                  const int *s_contact, wbc_gait_output *out)
{
    int k, st, switched = 0, n_level = 1;
    if (out == NULL) return WBC_LEGGED_NULL_INPUT;
    output_clear(out);
    if (params == NULL || state == NULL || s_contact == NULL) return WBC_LEGGED_NULL_INPUT;
    st = inputs_check(params, state, t, s_contact);
    if (st != WBC_LEGGED_OK) return st;
    if (t < params->T_b) {
        for (k = 0; k < 4; ++k) state->s_control[k] = 1;
    } else {
        n_level = 2;
        if (t >= state->t_o) {
            int n_contact = s_contact[0] + s_contact[1] + s_contact[2] + s_contact[3];
            wbc_real elapsed = t - state->t_o;
            int settled = elapsed >= EARLIEST_LANDING * params->T_sw;
            parity_control(state->step, state->s_control);
            if (n_contact == 3 && settled) {
                for (k = 0; k < 4; ++k) state->s_control[k] = s_contact[k];
            }
            if ((n_contact == 4 && settled) || elapsed >= params->sigma * params->T_sw) {
                wbc_legged_bump bump;
                wbc_real pva[3];
                bump.H = params->H;
                bump.H_Gb = params->H_Gb;
                bump.h_start = state->h_start;
                bump.T_sw = params->T_sw;
                (void)wbc_legged_bump_eval(&bump, elapsed, pva);
                state->h_start = pva[0];
                state->t_o = t;
                state->step += 1;
                parity_control(state->step, state->s_control);
                switched = 1;
            }
        }
    }
    for (k = 0; k < 4; ++k) out->s_control[k] = state->s_control[k];
    out->n_level = n_level;
    out->mode = mode_of(state->s_control);
    out->step = state->step;
    out->switched = switched;
    out->t_o = state->t_o;
    out->phase = t - state->t_o;
    out->h_start = state->h_start;
    return WBC_LEGGED_OK;
}
