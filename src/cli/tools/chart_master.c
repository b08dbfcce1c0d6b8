/* chart_master.c -- the Co-Simulation master of `kanefmu chart` and `kanefmu simplify`.
 *
 * Compiled at run time by kftool.py against the FMI headers the FMU ships in sources/, so that
 * the CS runs are timed here, in C, and not in the Python loop that drives the chart. Loads the
 * FMU's shared library, sets the solver and the parameters, steps the scene with a fixed
 * communication step (inputs held over each step, as a master in Simulink would), records the
 * outputs after every step and times the whole run (instantiation to free) on the process CPU
 * clock. The run is repeated until it has taken MIN_CPU seconds or REPEAT runs; the least CPU
 * time of one run is reported.
 *
 *   chart_master SO GUID RESOURCES SOLVER_VR METHOD RTOL T0 H N REPEAT MIN_CPU INPUTS.bin OUT.bin
 *                NI VR_IN... NY VR_OUT... NP (VR VALUE)...
 *
 * INPUTS.bin: N rows of NI doubles (the inputs of step k); OUT.bin: N + 1 rows of NY doubles.
 * Prints "ok CPU_S WALL_S RUNS" or "failed T_FAIL STATUS" (exit 0 in both cases; 2 on usage,
 * 1 when the FMU cannot be loaded). */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

static double clock_s(clockid_t id) {
  struct timespec ts;
  clock_gettime(id, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* the FMU's messages of status warning and above go to stderr, once per run at most 20 */
static int nlog;
static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
  (void)env;
  if (status < fmi2Warning || nlog >= 20) return;
  nlog++;
  va_list ap;
  va_start(ap, message);
  fprintf(stderr, "%s [%s]: ", instance ? instance : "?", category ? category : "?");
  vfprintf(stderr, message, ap);
  fputc('\n', stderr);
  va_end(ap);
}

typedef struct {
  fmi2InstantiateTYPE* Instantiate;
  fmi2FreeInstanceTYPE* FreeInstance;
  fmi2SetupExperimentTYPE* SetupExperiment;
  fmi2EnterInitializationModeTYPE* EnterInitializationMode;
  fmi2ExitInitializationModeTYPE* ExitInitializationMode;
  fmi2TerminateTYPE* Terminate;
  fmi2SetRealTYPE* SetReal;
  fmi2GetRealTYPE* GetReal;
  fmi2SetIntegerTYPE* SetInteger;
  fmi2DoStepTYPE* DoStep;
} api;

static int load(const char* so, api* a) {
  void* h = dlopen(so, RTLD_NOW | RTLD_LOCAL);
  if (!h) {
    fprintf(stderr, "chart_master: %s\n", dlerror());
    return 0;
  }
#define SYM(f)                                                  \
  if (!(*(void**)&a->f = dlsym(h, "fmi2" #f))) {                \
    fprintf(stderr, "chart_master: no fmi2" #f " in %s\n", so); \
    return 0;                                                   \
  }
  SYM(Instantiate) SYM(FreeInstance) SYM(SetupExperiment) SYM(EnterInitializationMode)
  SYM(ExitInitializationMode) SYM(Terminate) SYM(SetReal) SYM(GetReal) SYM(SetInteger) SYM(DoStep)
#undef SYM
  return 1;
}

typedef struct {
  const char *guid, *resources;
  fmi2ValueReference solver_vr; /* solver.method */
  int method;
  double rtol, t0, h;
  long n;
  const double* in; /* n * ni */
  int ni, ny, np;
  const fmi2ValueReference *vin, *vout, *vpar;
  const double* par;
  double* rec; /* (n + 1) * ny */
} run_cfg;

/* one run; returns fmi2OK, or the status of the failing call with *t_fail its time */
static fmi2Status run(const api* a, const run_cfg* r, double* t_fail) {
  fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
  *t_fail = r->t0;
  fmi2Component c = a->Instantiate("chart", fmi2CoSimulation, r->guid, r->resources, &cb,
                                   fmi2False, fmi2False);
  if (!c) return fmi2Fatal;
  fmi2Status s = a->SetInteger(c, &r->solver_vr, 1, &r->method);
  if (s <= fmi2Warning && r->np) s = a->SetReal(c, r->vpar, (size_t)r->np, r->par);
  if (s <= fmi2Warning) s = a->SetupExperiment(c, fmi2True, r->rtol, r->t0, fmi2False, 0.0);
  if (s <= fmi2Warning) s = a->EnterInitializationMode(c);
  if (s <= fmi2Warning) s = a->ExitInitializationMode(c);
  if (s <= fmi2Warning) s = a->GetReal(c, r->vout, (size_t)r->ny, r->rec);
  for (long k = 0; k < r->n && s <= fmi2Warning; k++) {
    const double t = r->t0 + (double)k * r->h;
    *t_fail = t;
    if (r->ni) s = a->SetReal(c, r->vin, (size_t)r->ni, r->in + (size_t)k * (size_t)r->ni);
    if (s <= fmi2Warning) s = a->DoStep(c, t, r->h, fmi2True);
    if (s <= fmi2Warning)
      s = a->GetReal(c, r->vout, (size_t)r->ny, r->rec + (size_t)(k + 1) * (size_t)r->ny);
  }
  if (s <= fmi2Warning) a->Terminate(c);
  a->FreeInstance(c);
  return s <= fmi2Warning ? fmi2OK : s;
}

static double* read_doubles(const char* path, size_t n) {
  double* v = malloc(sizeof(double) * (n ? n : 1));
  FILE* f = fopen(path, "rb");
  if (!f || fread(v, sizeof(double), n, f) != n) {
    fprintf(stderr, "chart_master: cannot read %zu doubles from %s\n", n, path);
    exit(1);
  }
  fclose(f);
  return v;
}

int main(int argc, char** argv) {
  if (argc < 16) {
    fprintf(stderr, "usage: chart_master SO GUID RESOURCES SOLVER_VR METHOD RTOL T0 H N REPEAT MIN_CPU "
                    "INPUTS OUT NI VR... NY VR... NP (VR VALUE)...\n");
    return 2;
  }
  api a;
  if (!load(argv[1], &a)) return 1;
  run_cfg r;
  memset(&r, 0, sizeof r);
  r.guid = argv[2];
  r.resources = argv[3];
  r.solver_vr = (fmi2ValueReference)atol(argv[4]);
  r.method = atoi(argv[5]);
  r.rtol = atof(argv[6]);
  r.t0 = atof(argv[7]);
  r.h = atof(argv[8]);
  r.n = atol(argv[9]);
  const int repeat = atoi(argv[10]);
  const double min_cpu = atof(argv[11]);
  const char *in_path = argv[12], *out_path = argv[13];
  int i = 14;
  r.ni = atoi(argv[i++]);
  fmi2ValueReference* v = malloc(sizeof *v * (size_t)argc);
  for (int k = 0; k < r.ni && i < argc; k++) v[k] = (fmi2ValueReference)atol(argv[i++]);
  r.vin = v;
  r.ny = i < argc ? atoi(argv[i++]) : 0;
  fmi2ValueReference* w = malloc(sizeof *w * (size_t)argc);
  for (int k = 0; k < r.ny && i < argc; k++) w[k] = (fmi2ValueReference)atol(argv[i++]);
  r.vout = w;
  r.np = i < argc ? atoi(argv[i++]) : 0;
  fmi2ValueReference* vp = malloc(sizeof *vp * (size_t)argc);
  double* pv = malloc(sizeof *pv * (size_t)argc);
  for (int k = 0; k < r.np; k++) {
    if (i + 1 >= argc) {
      fprintf(stderr, "chart_master: %d parameters announced, fewer given\n", r.np);
      return 2;
    }
    vp[k] = (fmi2ValueReference)atol(argv[i++]);
    pv[k] = atof(argv[i++]);
  }
  r.vpar = vp;
  r.par = pv;
  if (r.n < 1 || r.ny < 1 || !(r.h > 0) || repeat < 1) {
    fprintf(stderr, "chart_master: bad arguments\n");
    return 2;
  }
  r.in = read_doubles(in_path, (size_t)r.n * (size_t)r.ni);
  r.rec = malloc(sizeof(double) * (size_t)(r.n + 1) * (size_t)r.ny);
  double best_cpu = 0, best_wall = 0, total = 0;
  int runs = 0;
  while (runs < repeat && (runs == 0 || total < min_cpu)) {
    double c0 = clock_s(CLOCK_PROCESS_CPUTIME_ID), w0 = clock_s(CLOCK_MONOTONIC), t_fail;
    fmi2Status s = run(&a, &r, &t_fail);
    double cpu = clock_s(CLOCK_PROCESS_CPUTIME_ID) - c0, wall = clock_s(CLOCK_MONOTONIC) - w0;
    if (s != fmi2OK) {
      printf("failed %.17g %d\n", t_fail, (int)s);
      return 0;
    }
    if (!runs || cpu < best_cpu) best_cpu = cpu;
    if (!runs || wall < best_wall) best_wall = wall;
    total += cpu;
    runs++;
  }
  FILE* f = fopen(out_path, "wb");
  size_t nrec = (size_t)(r.n + 1) * (size_t)r.ny;
  if (!f || fwrite(r.rec, sizeof(double), nrec, f) != nrec || fclose(f) != 0) {
    fprintf(stderr, "chart_master: cannot write %s\n", out_path);
    return 1;
  }
  printf("ok %.9f %.9f %d\n", best_cpu, best_wall, runs);
  return 0;
}
