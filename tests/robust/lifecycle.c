/* lifecycle.c -- the whole life of FMU instances, again and again, for valgrind (issue 12):
 * instantiate, set up, set a parameter and an input, initialize, step (Co-Simulation: fmi2DoStep;
 * Model Exchange: the importer's own explicit Euler), save, serialize, deserialize and restore the
 * state, step on, terminate, free. Every status is checked, allocations through the callbacks must
 * balance, and the restored run must repeat the saved one bit for bit.
 *
 * usage: lifecycle FMU.so GUID CYCLES [VR_PARAM VALUE VR_INPUT]
 * ctest runs 3 cycles under valgrind (tests/robust/CMakeLists.txt); the longer run of
 * tests/robust/README.md runs 1000. */
#include <math.h>

#include "rt_test.h"

static rt_log log_;
static fmi2CallbackFunctions cb;
static rt_api api;

#define STEPS 20
#define H 1e-3

static int cs_steps(fmi2Component c, double t0, int n) {
  int ok = 1;
  for (int k = 0; k < n; k++) ok &= api.DoStep(c, t0 + k * H, H, fmi2True) == fmi2OK;
  return ok;
}

static int me_steps(fmi2Component c, double t0, int n, size_t nx) {
  double x[16], dx[16];
  int ok = nx <= 16;
  for (int k = 0; ok && k < n; k++) {
    fmi2Boolean enter = 0, term = 0;
    ok &= api.GetContinuousStates(c, x, nx) == fmi2OK;
    ok &= api.GetDerivatives(c, dx, nx) == fmi2OK;
    for (size_t i = 0; i < nx; i++) x[i] += H * dx[i];
    ok &= api.SetTime(c, t0 + (k + 1) * H) == fmi2OK;
    ok &= api.SetContinuousStates(c, x, nx) == fmi2OK;
    ok &= api.CompletedIntegratorStep(c, fmi2True, &enter, &term) == fmi2OK;
  }
  return ok;
}

static void cycle(const char* guid, fmi2Type type, fmi2ValueReference vp, double p,
                  fmi2ValueReference vi) {
  fmi2Component c = api.Instantiate(type == fmi2CoSimulation ? "cs" : "me", type, guid, "", &cb,
                                    fmi2False, fmi2False);
  CHECK(c != NULL);
  if (!c) return;
  double u = 0.25;
  CHECK(api.SetupExperiment(c, fmi2True, 1e-6, 0.0, fmi2False, 0.0) == fmi2OK);
  CHECK(api.SetReal(c, &vp, 1, &p) == fmi2OK);
  CHECK(api.EnterInitializationMode(c) == fmi2OK);
  CHECK(api.ExitInitializationMode(c) == fmi2OK);
  size_t nx = 2;
  if (type == fmi2ModelExchange) {
    fmi2EventInfo ei;
    memset(&ei, 0, sizeof ei);
    CHECK(api.NewDiscreteStates(c, &ei) == fmi2OK);
    CHECK(api.EnterContinuousTimeMode(c) == fmi2OK);
  }
  CHECK(api.SetReal(c, &vi, 1, &u) == fmi2OK);
  int ok = type == fmi2CoSimulation ? cs_steps(c, 0.0, STEPS) : me_steps(c, 0.0, STEPS, nx);
  CHECK(ok);
  const double t1 = STEPS * H;
  fmi2FMUstate s = NULL, s2 = NULL;
  CHECK(api.GetFMUstate(c, &s) == fmi2OK);
  size_t n = 0;
  CHECK(api.SerializedFMUstateSize(c, s, &n) == fmi2OK);
  fmi2Byte* bytes = (fmi2Byte*)malloc(n);
  CHECK(bytes && api.SerializeFMUstate(c, s, bytes, n) == fmi2OK);
  CHECK(bytes && api.DeSerializeFMUstate(c, bytes, n, &s2) == fmi2OK);
  free(bytes);
  double x1[16], x2[16];
  ok = type == fmi2CoSimulation ? cs_steps(c, t1, STEPS) : me_steps(c, t1, STEPS, nx);
  CHECK(ok);
  fmi2ValueReference xv[2] = {0, 1};
  CHECK(api.GetReal(c, xv, 2, x1) == fmi2OK);
  CHECK(api.SetFMUstate(c, s2) == fmi2OK);
  ok = type == fmi2CoSimulation ? cs_steps(c, t1, STEPS) : me_steps(c, t1, STEPS, nx);
  CHECK(ok);
  CHECK(api.GetReal(c, xv, 2, x2) == fmi2OK);
  CHECK(rt_same_bits(x1, x2, 2));
  CHECK(isfinite(x1[0]) && isfinite(x1[1]));
  CHECK(api.FreeFMUstate(c, &s) == fmi2OK && s == NULL);
  CHECK(api.FreeFMUstate(c, &s2) == fmi2OK && s2 == NULL);
  CHECK(api.Terminate(c) == fmi2OK);
  api.FreeInstance(c);
}

int main(int argc, char** argv) {
  if (argc != 4 && argc != 7) {
    fprintf(stderr, "usage: %s FMU.so GUID CYCLES [VR_PARAM VALUE VR_INPUT]\n", argv[0]);
    return 2;
  }
  cb = rt_callbacks(&log_);
  log_.echo = getenv("LIFECYCLE_ECHO") != NULL;
  void* h = rt_api_load(argv[1], &api);
  CHECK(h != NULL);
  if (!h) CHECK_DONE();
  int cycles = atoi(argv[3]);
  /* the defaults are model_pendulum.c's L (vr 4) = 1.05 and tau (vr 9) */
  fmi2ValueReference vp = argc == 7 ? (fmi2ValueReference)atoi(argv[4]) : 4;
  double p = argc == 7 ? atof(argv[5]) : 1.05;
  fmi2ValueReference vi = argc == 7 ? (fmi2ValueReference)atoi(argv[6]) : 9;
  for (int k = 0; k < cycles; k++) {
    cycle(argv[2], fmi2CoSimulation, vp, p, vi);
    cycle(argv[2], fmi2ModelExchange, vp, p, vi);
  }
  CHECK(atomic_load(&rt_allocs) == atomic_load(&rt_frees));
  CHECK(log_.n_error == 0);
  if (log_.n_error) fprintf(stderr, "%s", log_.text);
  printf("%d cycles (Co-Simulation and Model Exchange), %ld allocations, all freed\n", cycles,
         (long)atomic_load(&rt_allocs));
  dlclose(h);
  CHECK_DONE();
}
