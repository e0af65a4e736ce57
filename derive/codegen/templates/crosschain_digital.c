/* The digital controller's state struct around the generated step (see crosschain_digital.h). */
#include <string.h>

#include "@HELPERS@"
#include "crosschain_digital.h"

@STEPS@

int crosschain_digital_init(crosschain_digital *c, double dt, double alpha, int gamma_pi, double tol,
                            double u_max, double theta, int theta_fixed, int direction, int d2_point) {
    if (!(dt > 0) || !(alpha > 0) || !(tol > 0) || !(u_max >= 0) || (gamma_pi != 0 && gamma_pi != 1)
        || direction < -1 || direction > 1 || d2_point < -1 || d2_point > 1) return 1;
    c->gamma_pi = gamma_pi;
    c->par[0] = alpha; c->par[1] = dt; c->par[2] = tol; c->par[3] = u_max;
    c->par[4] = theta_fixed ? theta : 0.0; c->par[5] = theta_fixed ? 1.0 : 0.0;
    c->par[6] = direction; c->par[7] = d2_point;
    crosschain_digital_reset(c);
    return 0;
}

void crosschain_digital_reset(crosschain_digital *c) { memset(c->m, 0, sizeof c->m); }

int crosschain_digital_step(crosschain_digital *c, const double x[5], double u[2]) {
    double out[2 + CROSSCHAIN_DIGITAL_NM];
    int status = c->gamma_pi ? crosschain_digital_step_gpi_c(x, c->m, c->par, out)
                             : crosschain_digital_step_g0_c(x, c->m, c->par, out);
    if (status) return status;
    u[0] = out[0];
    u[1] = out[1];
    memcpy(c->m, out + 2, sizeof c->m);
    return 0;
}

int crosschain_digital_mode(const crosschain_digital *c) { return (int)(c->m[CROSSCHAIN_MEM_MODE] + 0.5); }

int crosschain_digital_done(const crosschain_digital *c) { return c->m[CROSSCHAIN_MEM_DONE] > 0.5; }
