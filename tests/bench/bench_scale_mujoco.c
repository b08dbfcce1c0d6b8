/* bench_scale_mujoco: ns per mj_forward of an MJCF model, timed from C (bench_scale.py).
 *
 *   ./bench_scale_mujoco MODEL.xml CALLS QACC_STATE_OUT
 *
 * The state is qpos = 0.3 sin(i+1), qvel = 0.5 cos(i+1) (moved a little at every call, so
 * nothing is hoisted); prints one JSON line with the best of 7 rounds and writes qacc at the
 * unmoved state to QACC_STATE_OUT (one number a line) for the comparison with kanefmu. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include <mujoco/mujoco.h>

int main(int argc, char** argv) {
  if (argc < 4) return 2;
  char err[1000];
  mjModel* m = mj_loadXML(argv[1], NULL, err, sizeof err);
  if (!m) {
    fprintf(stderr, "%s\n", err);
    return 1;
  }
  mjData* d = mj_makeData(m);
  long calls = atol(argv[2]);
  for (int i = 0; i < m->nq; i++) d->qpos[i] = 0.3 * sin(i + 1.0);
  for (int i = 0; i < m->nv; i++) d->qvel[i] = 0.5 * cos(i + 1.0);
  mj_forward(m, d);
  FILE* f = fopen(argv[3], "w");
  if (!f) return 1;
  for (int i = 0; i < m->nv; i++) fprintf(f, "%.17g\n", d->qacc[i]);
  fclose(f);
  double best = 1e300, sink = 0.0;
  for (int r = 0; r < 7; r++) {
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (long k = 0; k < calls; k++) {
      d->qpos[k % m->nq] += 1e-9;
      mj_forward(m, d);
      sink += d->qacc[m->nv - 1];
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    double ns = ((double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec)) / (double)calls;
    if (ns < best) best = ns;
  }
  printf("{\"ns_per_forward\": %.2f, \"sink\": %g}\n", best, sink);
  mj_deleteData(d);
  mj_deleteModel(m);
  return 0;
}
