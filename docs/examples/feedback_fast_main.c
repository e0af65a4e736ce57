/* u = K(x) from the branching C alone (generated/c/crosschain_feedback.c, what CFeedback calls):
 * the switched feedback of Section III-D (corrected), gamma = pi, plain doubles in and out.
 * No Python, no CasADi runtime, no work vectors: what a robot's control loop links.
 *
 *   gcc -O2 -Igenerated/c docs/examples/feedback_fast_main.c generated/c/crosschain_feedback.c -lm -o feedback_fast
 *   ./feedback_fast x1 x2 x3 x4 x5 [alpha theta tol direction d2_point]
 *
 * prints "u1 u2" with 17 significant digits. The tolerances follow SwitchedFeedback with
 * scale = 1: eps_phi = eps_r = eps_z = tol. tests/test_c_feedback.py compiles and runs this
 * file against the NumPy kernel.
 */
#include <stdio.h>
#include <stdlib.h>

#include "crosschain_feedback.h"

int main(int argc, char **argv) {
    if (argc != 6 && argc != 11) {
        fprintf(stderr, "usage: %s x1 x2 x3 x4 x5 [alpha theta tol direction d2_point]\n", argv[0]);
        return 2;
    }
    double x[5], par[7] = {1.0, 0.0, 1e-9, 1e-9, 1e-9, 0.0, 0.0}, u[2];
    double k[CROSSCHAIN_FEEDBACK_GPI_FAST_NK];
    for (int i = 0; i < 5; ++i) x[i] = strtod(argv[1 + i], NULL);
    if (argc == 11) {
        par[0] = strtod(argv[6], NULL);                   /* alpha */
        par[1] = strtod(argv[7], NULL);                   /* theta */
        par[2] = par[3] = par[4] = strtod(argv[8], NULL); /* eps_phi, eps_r, eps_z */
        par[5] = strtod(argv[9], NULL);                   /* direction */
        par[6] = strtod(argv[10], NULL);                  /* d2_point */
    }
    /* once per parameter set (at start-up on a robot), then one call per sample */
    if (crosschain_feedback_gpi_fast_prepare(par, k)) return 1;
    if (crosschain_feedback_gpi_fast(x, k, u)) return 1;
    printf("%.17g %.17g\n", u[0], u[1]);
    return 0;
}
