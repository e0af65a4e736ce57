/* u = K(x) from the generated C alone: the switched feedback of Section III-D (corrected),
 * gamma = pi, in CasADi's calling convention. No Python, no CasADi runtime.
 *
 *   gcc -O2 -Igenerated/c docs/examples/feedback_main.c generated/c/crosschain.c -lm -o feedback
 *   ./feedback x1 x2 x3 x4 x5 [alpha theta tol direction d2_point]
 *
 * prints "u1 u2" with 17 significant digits. The tolerances follow SwitchedFeedback with
 * scale = 1: eps_phi = eps_r = eps_z = tol. tests/test_generated.py compiles and runs this
 * file against the NumPy kernel.
 */
#include <stdio.h>
#include <stdlib.h>

#include "crosschain.h"

int main(int argc, char **argv) {
    if (argc != 6 && argc != 11) {
        fprintf(stderr, "usage: %s x1 x2 x3 x4 x5 [alpha theta tol direction d2_point]\n", argv[0]);
        return 2;
    }
    casadi_real x[5], par[7] = {1.0, 0.0, 1e-9, 1e-9, 1e-9, 0.0, 0.0}, u[2];
    for (int i = 0; i < 5; ++i) x[i] = strtod(argv[1 + i], NULL);
    if (argc == 11) {
        par[0] = strtod(argv[6], NULL);             /* alpha */
        par[1] = strtod(argv[7], NULL);             /* theta */
        par[2] = par[3] = par[4] = strtod(argv[8], NULL); /* eps_phi, eps_r, eps_z */
        par[5] = strtod(argv[9], NULL);             /* direction */
        par[6] = strtod(argv[10], NULL);            /* d2_point */
    }
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    if (crosschain_feedback_gpi_work(&sz_arg, &sz_res, &sz_iw, &sz_w)) return 1;
    if (crosschain_feedback_gpi_n_in() != 8) return 1; /* x, alpha, theta, eps (3), plan (2) */
    const casadi_real **arg = malloc((size_t)sz_arg * sizeof *arg);
    casadi_real **res = malloc((size_t)sz_res * sizeof *res);
    casadi_int *iw = malloc((size_t)(sz_iw > 0 ? sz_iw : 1) * sizeof *iw);
    casadi_real *w = malloc((size_t)(sz_w > 0 ? sz_w : 1) * sizeof *w);
    if (!arg || !res || !iw || !w) return 1;
    arg[0] = x;
    for (int i = 0; i < 7; ++i) arg[1 + i] = &par[i];
    res[0] = u;
    int status = crosschain_feedback_gpi(arg, res, iw, w, 0);
    if (status == 0) printf("%.17g %.17g\n", u[0], u[1]);
    free(arg); free(res); free(iw); free(w);
    return status;
}
