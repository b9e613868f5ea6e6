/* Memory-safety driver of wbc_linalg (tests/test_linalg.py, clang -fsanitize=address,undefined): every
   function on exact-size heap arrays, so ASan catches any access one element outside. */
#include <stdlib.h>
#include "wbc_linalg.h"
static unsigned long s = 12345u;
static double rnd(void) { s = s * 6364136223846793005ul + 1442695040888963407ul;
                          return (double)((s >> 11) & 0xFFFFF) / 524288.0 - 1.0; }
static double *fill(int cnt) { int i; double *p = malloc(sizeof(double) * (size_t)(cnt > 0 ? cnt : 1));
                               for (i = 0; i < cnt; ++i) p[i] = rnd(); return p; }
int main(void) {
    int sz[] = {1, 2, 3, 5, 8, 13};
    int a, b, c, ta, tb, i, bad = 0;
    for (a = 0; a < 6; ++a) for (b = 0; b < 6; ++b) for (c = 0; c < 6; ++c) {
        int m = sz[a], k = sz[b], n = sz[c];
        for (ta = 0; ta < 2; ++ta) for (tb = 0; tb < 2; ++tb) {
            double *A = fill(m * k), *B = fill(k * n), *C = fill(m * n);
            bad |= wbc_gemm(ta, tb, m, k, n, 0.5, A, B, 0.3, C);
            free(A); free(B); free(C);
        }
        { double *A = fill(m * n), *x = fill(n), *xt = fill(m), *y = fill(m), *yt = fill(n);
          bad |= wbc_matvec_acc(m, n, A, x, y) | wbc_matvec_t_acc(m, n, A, xt, yt);
          free(A); free(x); free(xt); free(y); free(yt); }
        if (n >= k) {  /* QR of n x k, apply to n x m and m x n */
            double *Q = fill(n * k), *tau = fill(k), *R = fill(k * k), *QQ = fill(n * n);
            double *B1 = fill(n * m), *B2 = fill(m * n);
            bad |= wbc_qr(n, k, Q, tau) | wbc_qr_r(n, k, Q, R) | wbc_qr_q(n, k, Q, tau, QQ);
            bad |= wbc_qr_apply_qt(n, k, Q, tau, m, B1) | wbc_qr_apply_q(n, k, Q, tau, m, B1);
            bad |= wbc_qr_apply_q_right(n, k, Q, tau, m, B2);
            free(Q); free(tau); free(R); free(QQ); free(B1); free(B2);
        }
        if (m <= n) {  /* pinv of m x n */
            double *A = fill(m * n), *P = fill(n * m), *W = fill(m * m);
            bad |= wbc_pinv(m, n, A, 0.1, P, W, (size_t)(m * m));
            free(A); free(P); free(W);
        }
        {   /* SPD n x n: chol, solves with n x k and k x n, inverses */
            double *G = fill(n * n), *L = fill(n * n), *Bn = fill(n * k), *Bk = fill(k * n), *I = fill(n * n);
            int p, q;
            for (p = 0; p < n; ++p) for (q = 0; q < n; ++q) {
                double t = 0.0; int r;
                for (r = 0; r < n; ++r) t += G[p * n + r] * G[q * n + r];
                L[p * n + q] = t + (p == q ? 1.0 : 0.0);
            }
            bad |= wbc_symmetrize(n, L, WBC_AVERAGE);
            bad |= wbc_damped_inv(n, L, 0.5, I);
            bad |= wbc_chol(n, L) | wbc_chol_solve(n, k, L, Bn) | wbc_trsm_ln(n, k, L, Bn);
            bad |= wbc_trsm_lt(n, k, L, Bn) | wbc_trsm_rn(n, k, L, Bk) | wbc_trsm_rt(n, k, L, Bk);
            bad |= wbc_chol_inverse(n, L, I) | wbc_chol_inverse(n, L, L);
            bad |= !wbc_all_finite(I, n * n);
            free(G); free(L); free(Bn); free(Bk); free(I);
        }
    }
    for (i = -8; i <= 1; ++i) bad |= wbc_linalg_status_message(i) == NULL;
    return bad != 0;
}
