/* The digital controller's state struct around the generated step (see crosschain_digital.h). */
#include <string.h>

#include "@HELPERS@"
#include "crosschain_digital.h"

@STEPS@

int crosschain_digital_init(crosschain_digital *c, double dt, double alpha, int gamma_pi, double tol,
                            double u_max, double theta, int theta_fixed, int direction, int d2_point) {
    if (!(dt > 0) || !(dt <= @DT_MAX@) || !(alpha > 0) || !(tol > 0) || !(u_max >= 0)
        || (gamma_pi != 0 && gamma_pi != 1) || direction < -1 || direction > 1 || d2_point < -1 || d2_point > 1)
        return 1;
    memset(c->par, 0, sizeof c->par);
    c->gamma_pi = gamma_pi;
    @INIT@
    crosschain_digital_reset(c);
    return 0;
}

int crosschain_digital_set_machine(crosschain_digital *c, double u_min, int delay, double lag) {
    if (!(u_min >= 0) || (c->@U_MAX@ > 0 && u_min >= c->@U_MAX@) || delay < 0 || delay > 2 || !(lag >= 0)) return 1;
    @MACHINE@
    return 0;
}

int crosschain_digital_set_unit_input(crosschain_digital *c, int unit_input) {
    if (unit_input != 0 && unit_input != 1) return 1;
    @LAW@
    return 0;
}

void crosschain_digital_reset(crosschain_digital *c) { memset(c->m, 0, sizeof c->m); }

int crosschain_digital_step_at(crosschain_digital *c, const double x[5], double t, double u[2]) {
    double out[2 + CROSSCHAIN_DIGITAL_NM];
    for (int i = 0; i < 5; ++i)
        if (!isfinite(x[i])) return 1;
    if (!isfinite(t) || (c->m[CROSSCHAIN_MEM_STARTED] > 0.5 && !(t > c->m[CROSSCHAIN_MEM_T_PREV]))) return 2;
    c->@T@ = t;
    int status = c->gamma_pi ? crosschain_digital_step_gpi_c(x, c->m, c->par, out)
                             : crosschain_digital_step_g0_c(x, c->m, c->par, out);
    if (status) return status;
    u[0] = out[0];
    u[1] = out[1];
    memcpy(c->m, out + 2, sizeof c->m);
    return 0;
}

int crosschain_digital_step(crosschain_digital *c, const double x[5], double u[2]) {
    return crosschain_digital_step_at(c, x, c->m[CROSSCHAIN_MEM_T_PREV] + c->@DT@, u);
}

int crosschain_digital_mode(const crosschain_digital *c) { return (int)(c->m[CROSSCHAIN_MEM_MODE] + 0.5); }

int crosschain_digital_status(const crosschain_digital *c) { return (int)(c->m[CROSSCHAIN_MEM_STATUS] + 0.5); }

int crosschain_digital_done(const crosschain_digital *c) { return c->m[CROSSCHAIN_MEM_STATUS] > 0.5; }

int crosschain_digital_reached(const crosschain_digital *c) {
    return crosschain_digital_status(c) == CROSSCHAIN_STATUS_REACHED;
}
