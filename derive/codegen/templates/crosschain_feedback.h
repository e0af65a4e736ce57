/* The switched feedback of Section III-D in branching C (@EMITTER@);
 * needs only the C99 library. Call <name>_prepare once per parameter set, then <name> per state. */
#ifndef CROSSCHAIN_FEEDBACK_H
#define CROSSCHAIN_FEEDBACK_H

@DECLARATIONS@
/* fn on n states: state i at x + i * x_stride, its outputs at out + i * out_stride; returns 0. */
int crosschain_fast_batch(int (*fn)(const double *, const double *, double *), long n, const double *x,
                          long x_stride, const double *k, double *out, long out_stride);

#endif
