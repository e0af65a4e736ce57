/* Evaluate any function of crosschain.c on a batch of n states in one call.
 * Input i of state k starts at base[i] + k * stride[i] (stride 0: shared by the
 * whole batch); the output of state k is written at out + k * out_stride.
 * arg, res, iw, w are the work vectors sized by <name>_work. Returns 0 on success. */
#include "crosschain.h"

typedef int (*crosschain_fn)(const casadi_real** arg, casadi_real** res, casadi_int* iw,
                             casadi_real* w, int mem);

int crosschain_batch(crosschain_fn fn, casadi_int n_in, const casadi_real** base,
                     const casadi_int* stride, casadi_int n, casadi_real* out, casadi_int out_stride,
                     const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w) {
  casadi_int k, i;
  for (k = 0; k < n; ++k) {
    for (i = 0; i < n_in; ++i) arg[i] = base[i] + k * stride[i];
    res[0] = out + k * out_stride;
    if (fn(arg, res, iw, w, 0)) return 1;
  }
  return 0;
}
