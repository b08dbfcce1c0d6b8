/* cs_master.c -- a native co-simulation master for the benchmarks (bench_cs_native.py): loads
 * an FMU's shared library, steps it with a fixed communication step, sets two inputs before each
 * step and reads the outputs after it, as a master in Simulink or OMSimulator would, and reports
 * the CPU and wall time of the loop. It also computes the exact zero-order-hold reference of the
 * same run: classical RK4 on the FMU's Model Exchange interface (fmi2GetDerivatives alone, none
 * of the Co-Simulation runtime), N fixed substeps per communication step, the inputs held over
 * each step exactly as the Co-Simulation master holds them.
 *
 *   cs_master [-s SOLVER] [-m MAXSTEP -M VR] [-p VR=VALUE]... SO GUID MODE T_END H PROFILE A1 A2
 *             VR_IN1 VR_IN2 OUT.bin VR_OUT...
 *
 * MODE: a relative tolerance (Co-Simulation, fmi2SetupExperiment's tolerance), "cs" (CS with no
 * tolerance defined: the FMU's default) or rk4:N (the reference). -s sets solver.method
 * (Integer vr 0), -m solver.maxStep (Real vr MAXSTEP_VR given as -M), both CS only; -p sets a
 * Real parameter before initialization (up to 16).
 * PROFILE, with s the sign/shape and A1, A2 the amplitudes of the two inputs:
 *   bangbang  s = +1 for t < T_END/2, -1 after (the inputs change once)
 *   sine      s = sin(2 pi t / T_END), a new value every step
 *   dither    bang-bang plus a random dither of +-10 % at every step (fixed seed)
 *   const     s = 1 at every step (the inputs held still; set every step with the same value)
 * OUT.bin receives the outputs after every step (doubles, row per step, first row t = 0).
 * stdout: "cpu_s wall_s" of the whole run (instantiate to free). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <string.h>
#include <time.h>

#define RT_DLOPEN
#include "rt_test.h"

static double clock_s(clockid_t id) {
  struct timespec ts;
  clock_gettime(id, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static rt_log log_;

/* the shape of the profile at step k of n (t = k h) */
static double shape(const char* profile, long k, long n, double t, double t_end,
                    unsigned long long* seed) {
  if (!strcmp(profile, "sine")) return sin(2.0 * 3.14159265358979323846 * t / t_end);
  if (!strcmp(profile, "const")) return 1.0;
  double s = k < n / 2 ? 1.0 : -1.0;
  if (!strcmp(profile, "dither")) {
    *seed = *seed * 6364136223846793005ull + 1442695040888963407ull;
    s += 0.2 * ((double)(*seed >> 11) / 9007199254740992.0 - 0.5);
  }
  return s;
}

static void fail(const char* what, long k) {
  fprintf(stderr, "cs_master: %s failed (step %ld)\n%s", what, k, log_.text);
  exit(1);
}

int main(int argc, char** argv) {
  (void)check_failures;
  int solver = -1;
  double max_step = -1.0;
  fmi2ValueReference max_step_vr = 0;
  int ai = 1, np = 0;
  fmi2ValueReference pvr[16];
  double pval[16];
  while (ai + 1 < argc && argv[ai][0] == '-') {
    if (!strcmp(argv[ai], "-s")) solver = atoi(argv[ai + 1]);
    else if (!strcmp(argv[ai], "-m")) max_step = atof(argv[ai + 1]);
    else if (!strcmp(argv[ai], "-M")) max_step_vr = (fmi2ValueReference)atoi(argv[ai + 1]);
    else if (!strcmp(argv[ai], "-p") && np < 16 && strchr(argv[ai + 1], '=')) {
      pvr[np] = (fmi2ValueReference)atoi(argv[ai + 1]);
      pval[np++] = atof(strchr(argv[ai + 1], '=') + 1);
    }
    else break;
    ai += 2;
  }
  argc -= ai - 1;
  argv += ai - 1;
  if (argc < 13) {
    fprintf(stderr, "usage: cs_master [-s SOLVER] [-m MAXSTEP -M VR] SO GUID MODE T_END H "
                    "PROFILE A1 A2 VR1 VR2 OUT VR...\n");
    return 2;
  }
  rt_api a;
  if (!rt_api_load(argv[1], &a)) return 1;
  const char* guid = argv[2];
  const char* mode = argv[3];
  const int rk4 = !strncmp(mode, "rk4:", 4);
  const int nsub = rk4 ? atoi(mode + 4) : 0;
  const int tol_defined = strcmp(mode, "cs") != 0 && !rk4;
  const double rtol = tol_defined ? atof(mode) : 0.0;
  const double t_end = atof(argv[4]), h = atof(argv[5]);
  const char* profile = argv[6];
  const double amp[2] = {atof(argv[7]), atof(argv[8])};
  const fmi2ValueReference vin[2] = {(fmi2ValueReference)atoi(argv[9]),
                                     (fmi2ValueReference)atoi(argv[10])};
  const char* out = argv[11];
  const int ny = argc - 12;
  fmi2ValueReference* vy = malloc(sizeof *vy * (size_t)ny);
  for (int i = 0; i < ny; i++) vy[i] = (fmi2ValueReference)atoi(argv[12 + i]);
  const long n = lround(t_end / h);
  double* rec = malloc(sizeof(double) * (size_t)(n + 1) * (size_t)ny);
  unsigned long long seed = 12345;
  fmi2CallbackFunctions cb = rt_callbacks(&log_);
  double c0 = clock_s(CLOCK_PROCESS_CPUTIME_ID), w0 = clock_s(CLOCK_MONOTONIC);
  fmi2Component c = a.Instantiate("master", rk4 ? fmi2ModelExchange : fmi2CoSimulation, guid, "",
                                  &cb, 0, 0);
  if (!c) fail("fmi2Instantiate", 0);
  const fmi2ValueReference svr = 0;
  if (solver >= 0 && a.SetInteger(c, &svr, 1, &solver) != fmi2OK) fail("solver.method", 0);
  if (max_step >= 0.0 && a.SetReal(c, &max_step_vr, 1, &max_step) != fmi2OK)
    fail("solver.maxStep", 0);
  if (np > 0 && a.SetReal(c, pvr, (size_t)np, pval) != fmi2OK) fail("parameters", 0);
  if (a.SetupExperiment(c, tol_defined, rtol, 0.0, fmi2False, 0.0) != fmi2OK ||
      a.EnterInitializationMode(c) != fmi2OK || a.ExitInitializationMode(c) != fmi2OK)
    fail("start", 0);
  a.GetReal(c, vy, (size_t)ny, rec);
  if (!rk4) {
    for (long k = 0; k < n; k++) {
      const double t = (double)k * h;
      const double s = shape(profile, k, n, t, t_end, &seed);
      const double u[2] = {s * amp[0], s * amp[1]};
      if (a.SetReal(c, vin, 2, u) != fmi2OK) fail("fmi2SetReal", k);
      if (a.DoStep(c, t, h, fmi2True) != fmi2OK) fail("fmi2DoStep", k);
      if (a.GetReal(c, vy, (size_t)ny, rec + (size_t)(k + 1) * (size_t)ny) != fmi2OK)
        fail("fmi2GetReal", k);
    }
  } else {
    /* Model Exchange: x' = f(t, x, u) with u held over each communication step */
    fmi2EventInfo ev;
    memset(&ev, 0, sizeof ev);
    do {
      if (a.NewDiscreteStates(c, &ev) != fmi2OK) fail("fmi2NewDiscreteStates", 0);
    } while (ev.newDiscreteStatesNeeded);
    if (a.EnterContinuousTimeMode(c) != fmi2OK) fail("fmi2EnterContinuousTimeMode", 0);
    double xs[256], k1[256], k2[256], k3[256], k4[256], tmp[256];
    /* the state count: the one size fmi2GetContinuousStates accepts */
    size_t nx = 1;
    while (nx < 256 && a.GetContinuousStates(c, xs, nx) != fmi2OK) nx++;
    if (nx == 256) fail("fmi2GetContinuousStates", 0);
    rt_log_clear(&log_);
    const double dt = h / nsub;
#define DERIV(tt, xx, kk)                                                        \
  do {                                                                           \
    if (a.SetTime(c, (tt)) != fmi2OK || a.SetContinuousStates(c, (xx), nx) != fmi2OK || \
        a.GetDerivatives(c, (kk), nx) != fmi2OK)                                 \
      fail("derivatives", k);                                                    \
  } while (0)
    for (long k = 0; k < n; k++) {
      const double t = (double)k * h;
      const double s = shape(profile, k, n, t, t_end, &seed);
      const double u[2] = {s * amp[0], s * amp[1]};
      if (a.SetReal(c, vin, 2, u) != fmi2OK) fail("fmi2SetReal", k);
      for (int j = 0; j < nsub; j++) {
        const double ts = t + j * dt;
        DERIV(ts, xs, k1);
        for (size_t i = 0; i < nx; i++) tmp[i] = xs[i] + 0.5 * dt * k1[i];
        DERIV(ts + 0.5 * dt, tmp, k2);
        for (size_t i = 0; i < nx; i++) tmp[i] = xs[i] + 0.5 * dt * k2[i];
        DERIV(ts + 0.5 * dt, tmp, k3);
        for (size_t i = 0; i < nx; i++) tmp[i] = xs[i] + dt * k3[i];
        DERIV(ts + dt, tmp, k4);
        for (size_t i = 0; i < nx; i++)
          xs[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
      }
      if (a.SetTime(c, (double)(k + 1) * h) != fmi2OK || a.SetContinuousStates(c, xs, nx) != fmi2OK ||
          a.GetReal(c, vy, (size_t)ny, rec + (size_t)(k + 1) * (size_t)ny) != fmi2OK)
        fail("outputs", k);
    }
#undef DERIV
  }
  a.Terminate(c);
  a.FreeInstance(c);
  double cpu = clock_s(CLOCK_PROCESS_CPUTIME_ID) - c0, wall = clock_s(CLOCK_MONOTONIC) - w0;
  FILE* f = fopen(out, "wb");
  if (!f || fwrite(rec, sizeof(double), (size_t)(n + 1) * (size_t)ny, f) !=
                (size_t)(n + 1) * (size_t)ny) {
    fprintf(stderr, "cs_master: cannot write %s\n", out);
    return 1;
  }
  fclose(f);
  printf("%.6f %.6f\n", cpu, wall);
  return 0;
}
