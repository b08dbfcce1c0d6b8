/* bench_scale_deriv: ns per call of a generated kf_derivatives, timed from C.
 *
 *   cc -std=c11 -O2 -fno-math-errno -I templates model.c bench_scale_deriv.c -lm -o b
 *   ./b CALLS [UDOT_OUT]
 *
 * The state is q_i = 0.3 sin(i+1), u_i = 0.5 cos(i+1) (the state bench_scale_mujoco.c and
 * bench_scale_pinocchio.cpp use), moved a little at every call so nothing is hoisted out of the
 * loop; the best of 7 rounds of CALLS calls is printed as one JSON line, and u' at the unmoved
 * state is written to UDOT_OUT (one number a line) when given. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "kf_model.h"

int main(int argc, char** argv) {
  long calls = argc > 1 ? atol(argv[1]) : 10000;
  double* c = calloc((size_t)kf_nc + 1, sizeof *c);
  double* x = calloc((size_t)kf_nx + 1, sizeof *x);
  double* dx = calloc((size_t)kf_nx + 1, sizeof *dx);
  if (!c || !x || !dx || kf_constants(kf_p_start, c) != 0) return 1;
  int n = kf_nx / 2;
  for (int i = 0; i < n; i++) {
    x[i] = 0.3 * sin(i + 1.0);
    x[n + i] = 0.5 * cos(i + 1.0);
  }
  if (argc > 2) {
    kf_derivatives(0.0, x, kf_p_start, c, kf_in_start, dx);
    FILE* f = fopen(argv[2], "w");
    if (!f) return 1;
    for (int i = 0; i < n; i++) fprintf(f, "%.17g\n", dx[n + i]);
    fclose(f);
  }
  double best = 1e300, sink = 0.0;
  for (int r = 0; r < 7; r++) {
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (long k = 0; k < calls; k++) {
      x[k % (kf_nx ? kf_nx : 1)] += 1e-9;
      kf_derivatives(0.0, x, kf_p_start, c, kf_in_start, dx);
      sink += dx[kf_nx ? kf_nx - 1 : 0];
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    double ns = ((double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec)) / (double)calls;
    if (ns < best) best = ns;
  }
  printf("{\"ns_per_derivative\": %.2f, \"sink\": %g}\n", best, sink);
  free(c);
  free(x);
  free(dx);
  return 0;
}
