/* Memory-safety driver of wbc_linalg (tests/runtime/test_linalg.py, clang -fsanitize=address,undefined): every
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
    int a, b, c, ta, tb, bad = 0;
    for (a = 0; a < 6; ++a) for (b = 0; b < 6; ++b) for (c = 0; c < 6; ++c) {
        int m = sz[a], k = sz[b], n = sz[c];
        for (ta = 0; ta < 2; ++ta) for (tb = 0; tb < 2; ++tb) {
            double *A = fill(m * k), *B = fill(k * n), *C = fill(m * n);
            bad |= wbc_la_gemm(ta, tb, m, k, n, 0.5, A, B, 0.3, C);
            free(A); free(B); free(C);
        }
        { double *A = fill(m * n), *x = fill(n), *xt = fill(m), *y = fill(m), *yt = fill(n);
          bad |= wbc_la_matvec_acc(m, n, A, x, y) | wbc_la_matvec_t_acc(m, n, A, xt, yt);
          free(A); free(x); free(xt); free(y); free(yt); }
        if (n >= k) {  /* LQ of k x n and its null-space rows ((n - k) x n) */
            double *Q = fill(k * n), *tau = fill(k), *P = fill((n - k) * n);
            bad |= wbc_la_lq(k, n, Q, tau) | wbc_la_lq_null_rows(k, n, Q, tau, P);
            free(Q); free(tau); free(P);
        }
        if (m <= n) {  /* pinv of m x n */
            double *A = fill(m * n), *P = fill(n * m), *W = fill(m * m);
            bad |= wbc_la_pinv(m, n, A, 0.1, P, W, (size_t)(m * m));
            free(A); free(P); free(W);
        }
        {   /* SPD n x n: chol, solves with n x k and k x n, inverses */
            double *G = fill(n * n), *L = fill(n * n), *Bn = fill(n * k), *I = fill(n * n);
            int p, q;
            for (p = 0; p < n; ++p) for (q = 0; q < n; ++q) {
                double t = 0.0; int r;
                for (r = 0; r < n; ++r) t += G[p * n + r] * G[q * n + r];
                L[p * n + q] = t + (p == q ? 1.0 : 0.0);
            }
            bad |= wbc_la_damped_inv(n, L, 0.5, I);
            bad |= wbc_la_chol(n, L) | wbc_la_chol_solve(n, k, L, Bn) | wbc_la_trsm_ln(n, k, L, Bn);
            bad |= wbc_la_chol_inverse(n, L, I) | wbc_la_chol_inverse(n, L, L);
            bad |= !wbc_la_all_finite(I, n * n);
            free(G); free(L); free(Bn); free(I);
        }
    }
    return bad != 0;
}
