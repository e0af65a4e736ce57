/* The digital controller of crosschain in C: a state struct, init / reset / step.
 *
 * The step is crosschain_digital_step_<g0|gpi>_c of crosschain_digital.c, printed from the
 * same SymPy program as the Python DigitalController (derive/digital.py) and as the CasADi
 * function crosschain_digital_step_<g0|gpi> of crosschain.c; the struct holds its memory and
 * parameters. Needs only <math.h>. Protocol: call crosschain_digital_step exactly once per
 * sample with the measured state and hold u for dt. All-zero memory = not started.
 */
#ifndef CROSSCHAIN_DIGITAL_H
#define CROSSCHAIN_DIGITAL_H

#define CROSSCHAIN_DIGITAL_NM @NM@
@ENUM@
typedef struct {
    int gamma_pi;                     /* 0: gamma = 0, 1: gamma = pi (43) */
    double par[8];                    /* alpha, dt, tol, u_max (0: none), theta, theta_fixed, direction, d2_point */
    double m[CROSSCHAIN_DIGITAL_NM];  /* memory, fields CROSSCHAIN_MEM_* */
} crosschain_digital;

/* Returns 0, or 1 for an invalid argument (dt, alpha, tol <= 0, u_max < 0, gamma_pi not 0/1,
 * direction or d2_point not in {-1, 0, 1}). theta_fixed = 0: theta by (34) at the first sample. */
int crosschain_digital_init(crosschain_digital *c, double dt, double alpha, int gamma_pi, double tol,
                            double u_max, double theta, int theta_fixed, int direction, int d2_point);
void crosschain_digital_reset(crosschain_digital *c);
/* u for the measured state x; returns 0 on success. */
int crosschain_digital_step(crosschain_digital *c, const double x[5], double u[2]);
int crosschain_digital_mode(const crosschain_digital *c);  /* index into the mode table */
int crosschain_digital_done(const crosschain_digital *c);  /* 1 once max|x_i| <= tol */

#endif
