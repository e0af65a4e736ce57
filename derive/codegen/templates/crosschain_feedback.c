#include "@HELPERS@"
#include "crosschain_feedback.h"

@FUNCTIONS@
int crosschain_fast_batch(int (*fn)(const double *, const double *, double *), long n, const double *x,
                          long x_stride, const double *k, double *out, long out_stride) {
    long i;
    for (i = 0; i < n; ++i)
        if (fn(x + i * x_stride, k, out + i * out_stride)) return 1;
    return 0;
}
