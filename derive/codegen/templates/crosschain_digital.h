/* The digital controller of crosschain in C: a state struct, init / reset / step.
 *
 * The step is crosschain_digital_step_<g0|gpi>_c of crosschain_digital.c, printed from the
 * same SymPy program as the Python DigitalController (derive/digital.py) and as the CasADi
 * function crosschain_digital_step_<g0|gpi> of crosschain.c; the struct holds its memory and
 * parameters. Needs only <math.h>. Protocol: call crosschain_digital_step (or _step_at with the
 * measurement's time stamp) exactly once per sample with the measured state; the input is applied
 * `delay` samples later and held for one sample. All-zero memory = not started. A loop
 * `while (!crosschain_digital_done(&c))` always ends: with the state within tol
 * (crosschain_digital_reached), or with a status that says why not (crosschain_digital_status).
 * Each struct is independent: any number of them, in any number of threads.
 */
#ifndef CROSSCHAIN_DIGITAL_H
#define CROSSCHAIN_DIGITAL_H

#define CROSSCHAIN_DIGITAL_NM @NM@
#define CROSSCHAIN_DIGITAL_NPAR @NPAR@
@ENUM@
@STATUS@
typedef struct {
    int gamma_pi;                       /* 0: gamma = 0, 1: gamma = pi (43) */
    double par[CROSSCHAIN_DIGITAL_NPAR];  /* @PARNAMES@ */
    double m[CROSSCHAIN_DIGITAL_NM];    /* memory, fields CROSSCHAIN_MEM_* */
} crosschain_digital;

/* Returns 0, or 1 for an invalid argument (dt not in (0, 0.2], alpha, tol <= 0, u_max < 0,
 * gamma_pi not 0/1, direction or d2_point not in {-1, 0, 1}). theta_fixed = 0: theta by (34) at
 * the first sample. The machine options start at u_min = 0, delay = 0, lag = 0. */
int crosschain_digital_init(crosschain_digital *c, double dt, double alpha, int gamma_pi, double tol,
                            double u_max, double theta, int theta_fixed, int direction, int d2_point);
/* What is known of the machine: u_min, the smallest |u_i| the actuator expresses (0: none); delay,
 * samples between a measurement and the start of its input (0, 1, 2); lag, the time constant of a
 * first-order actuator lag in s (0: none). Returns 0, or 1 for an invalid argument (u_min < 0,
 * u_min >= u_max > 0, delay not in 0..2, lag < 0). Call it after init, before the first step. */
int crosschain_digital_set_machine(crosschain_digital *c, double u_min, int delay, double lag);
/* The law: 0 (init's), the paper's switched feedback; 1, the unit-input law u = K/||K|| (the same phases,
 * samples planned on the unit clock, ||u|| <= 1). Returns 0, or 1 if unit_input is not 0/1. Call it
 * after init, before the first step. */
int crosschain_digital_set_unit_input(crosschain_digital *c, int unit_input);
void crosschain_digital_reset(crosschain_digital *c);
/* u for the measured state x, time stamp the previous one + dt; returns 0, or 1 for a non-finite x. */
int crosschain_digital_step(crosschain_digital *c, const double x[5], double u[2]);
/* the same with the measurement's time stamp t (s): returns 2 if t is not after the previous one. */
int crosschain_digital_step_at(crosschain_digital *c, const double x[5], double t, double u[2]);
int crosschain_digital_mode(const crosschain_digital *c);     /* index into the mode table */
int crosschain_digital_status(const crosschain_digital *c);   /* CROSSCHAIN_STATUS_* */
int crosschain_digital_done(const crosschain_digital *c);     /* 1 once ended: reached, or the status says why not */
int crosschain_digital_reached(const crosschain_digital *c);  /* 1 once max|x_i| <= tol was measured */

#endif
