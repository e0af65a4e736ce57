/* The digital controller in a closed loop, from the generated C alone (no Python, no CasADi
 * runtime): the exact zero-order-hold plant of (1) driven from the state (51) of Section IV.
 *
 *   gcc -O2 -Igenerated/c docs/examples/digital_main.c generated/c/crosschain.c \
 *       generated/c/crosschain_digital.c -lm -o digital
 *   ./digital [dt [gamma_pi [alpha [x1 x2 x3 x4 x5]]]]      closed loop, prints one line per sample
 *   ./digital --bench N                                      N controller steps, prints ns per step
 *
 * Each line of the closed loop is "k u1 u2 mode x1 ... x5" (x: the state measured at sample k)
 * with 17 significant digits: tests/test_digital.py feeds the same states to the Python
 * controller and compares the u sequences; the last line is
 * "done t max|x_i| mode_changes". Exit status 0 when the controller reached max|x_i| <= 1e-6
 * (crosschain_digital_reached) and the state is there; 1 when it ended otherwise (its status says why).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "crosschain_digital.h"

/* exact flow of (1) under the held u for dt: x(t) is affine in t for constant u */
static void zoh_flow(double x[5], const double u[2], double dt) {
    double a = u[0], b = u[1], x1 = x[0], x2 = x[1], x3 = x[2];
    x[0] = x1 + dt * a;
    x[1] = x2 + dt * b;
    x[2] = x3 + dt * (b * x1 - a * x2);
    x[3] += dt * (b * x1 * x1 - a * (x3 + x1 * x2));
    x[4] += dt * (b * (x1 * x2 - x3) - a * x2 * x2);
}

static double max_abs(const double x[5]) {
    double m = 0.0;
    for (int i = 0; i < 5; ++i) m = fabs(x[i]) > m ? fabs(x[i]) : m;
    return m;
}

int main(int argc, char **argv) {
    double x[5] = {-1.5, -0.1, -2.55, -1.58, 3.12}, u[2];
    crosschain_digital c;
    if (argc == 3 && strcmp(argv[1], "--bench") == 0) {
        long n = strtol(argv[2], NULL, 10);
        if (n <= 0 || crosschain_digital_init(&c, 1e-2, 1.0, 1, 1e-6, 0.0, 0.0, 0, 0, 0)) return 2;
        struct timespec t0, t1;
        double sink = 0.0;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (long k = 0; k < n; ++k) {  /* the closed loop itself: what a robot's sample costs */
            if (crosschain_digital_step(&c, x, u)) return 1;
            sink += u[0];
            if (crosschain_digital_done(&c)) {  /* start again from (51) */
                double x0[5] = {-1.5, -0.1, -2.55, -1.58, 3.12};
                memcpy(x, x0, sizeof x);
                crosschain_digital_reset(&c);
            } else {
                zoh_flow(x, u, 1e-2);
            }
        }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        double ns = ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / (double)n;
        printf("%.3f ns/step (incl. the plant) %g\n", ns, sink * 0.0);
        return 0;
    }
    double dt = argc > 1 ? strtod(argv[1], NULL) : 1e-2;
    int gamma_pi = argc > 2 ? atoi(argv[2]) : 1;
    double alpha = argc > 3 ? strtod(argv[3], NULL) : 1.0;
    if (argc == 9)
        for (int i = 0; i < 5; ++i) x[i] = strtod(argv[4 + i], NULL);
    else if (argc > 4) {
        fprintf(stderr, "usage: %s [dt [gamma_pi [alpha [x1 x2 x3 x4 x5]]]] | --bench N\n", argv[0]);
        return 2;
    }
    if (crosschain_digital_init(&c, dt, alpha, gamma_pi, 1e-6, 0.0, 0.0, 0, 0, 0)) {
        fprintf(stderr, "invalid dt, gamma_pi or alpha\n");
        return 2;
    }
    long k_max = (long)ceil(1000.0 / dt);
    for (long k = 0; k <= k_max; ++k) {
        if (crosschain_digital_step(&c, x, u)) return 1;
        if (crosschain_digital_done(&c)) {
            printf("done %.17g %.17g %d\n", k * dt, max_abs(x), (int)c.m[CROSSCHAIN_MEM_N_CHANGES]);
            return crosschain_digital_reached(&c) && max_abs(x) <= 1e-6 ? 0 : 1;
        }
        printf("%ld %.17g %.17g %d %.17g %.17g %.17g %.17g %.17g\n", k, u[0], u[1], crosschain_digital_mode(&c),
               x[0], x[1], x[2], x[3], x[4]);
        zoh_flow(x, u, dt);
    }
    printf("not done %.17g\n", max_abs(x));
    return 1;
}
