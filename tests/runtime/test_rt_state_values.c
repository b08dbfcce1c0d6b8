#define _POSIX_C_SOURCE 200809L
/* test_rt_state_values.c -- what a checksum cannot vouch for (kf_rt_state.c, issue 12 item 10)
 * and a solver.maxStep that would make fmi2DoStep run without end (item 3).
 *
 * A serialized state whose bytes are sealed with a valid checksum but hold a value that
 * fmi2SetupExperiment or fmi2SetReal would refuse (a NaN or infinite time, tolerance, state,
 * parameter or input; a negative or too small maxStep; a flag that is not 0 or 1) is refused by
 * fmi2DeSerializeFMUstate with a message naming the value. model_pendulum.c is linked in. */
#include <math.h>
#include <stdint.h>
#include <time.h>

#include "kf_model.h"
#include "kf_runtime_info.h"
#include "rt_test.h"

enum { VR_Q = 0, VR_U, VR_DQ, VR_DU, VR_L, VR_D, VR_G, VR_QSTOP, VR_KSTOP, VR_TAU };

static rt_api api;
static rt_log log_;
static fmi2CallbackFunctions cb;

static uint64_t fnv(const unsigned char* b, size_t n) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (size_t i = 0; i < n; i++) {
    h ^= b[i];
    h *= 0x100000001b3ull;
  }
  return h;
}

static void reseal(unsigned char* b, size_t n) {
  uint64_t h = fnv(b, n - 8);
  memcpy(b + n - 8, &h, 8);
}

static fmi2Component start_cs(void) {
  fmi2Component c = api.Instantiate("cs", fmi2CoSimulation, kf_guid, "", &cb, 0, 0);
  CHECK(c != NULL);
  CHECK(api.SetupExperiment(c, fmi2True, 1e-8, 0.0, fmi2False, 0.0) == fmi2OK);
  CHECK(api.EnterInitializationMode(c) == fmi2OK);
  CHECK(api.ExitInitializationMode(c) == fmi2OK);
  for (int k = 0; k < 10; k++) CHECK(api.DoStep(c, k * 1e-3, 1e-3, fmi2True) == fmi2OK);
  return c;
}

#define REAL(vr) (128u + 8u * (unsigned)(vr))

static void test_values(void) {
  fmi2Component c = start_cs();
  fmi2FMUstate s = NULL;
  CHECK(api.GetFMUstate(c, &s) == fmi2OK);
  size_t n = 0;
  CHECK(api.SerializedFMUstateSize(c, s, &n) == fmi2OK);
  unsigned char* good = (unsigned char*)malloc(n);
  unsigned char* b = (unsigned char*)malloc(n);
  CHECK(api.SerializeFMUstate(c, s, (fmi2Byte*)good, n) == fmi2OK);
  const double nan = NAN, inf = INFINITY;
  struct {
    unsigned off;
    double val;
    const char* msg;
  } forged[] = {
      {88, nan, "time = nan"},
      {88, inf, "time = inf"},
      {96, nan, "tolerance = nan"},
      {96, 0.0, "tolerance = 0"},
      {96, -1e-6, "tolerance = -1e-06"},
      {104, -inf, "startTime = -inf"},
      {120, nan, "lastSuccessfulTime = nan"},
      {REAL(VR_Q), nan, "q = nan"},
      {REAL(VR_U), -inf, "u = -inf"},
      {REAL(VR_L), inf, "L = inf"},
      {REAL(VR_KSTOP), nan, "k_stop = nan"},
      {REAL(VR_TAU), nan, "tau = nan"},
      {REAL(KF_VR_MAX_STEP), -1.0, "solver.maxStep = -1"},
      {REAL(KF_VR_MAX_STEP), 1e-300, "solver.maxStep = 1e-300"},
      {REAL(KF_VR_MAX_STEP), nan, "solver.maxStep = nan"},
  };
  fmi2FMUstate t = NULL;
  for (size_t k = 0; k < sizeof forged / sizeof forged[0]; k++) {
    memcpy(b, good, n);
    memcpy(b + forged[k].off, &forged[k].val, 8);
    reseal(b, n);
    rt_log_clear(&log_);
    CHECK(api.DeSerializeFMUstate(c, (fmi2Byte*)b, n, &t) == fmi2Error);
    if (!rt_log_has(&log_, forged[k].msg)) {
      fprintf(stderr, "forged value at %u: no \"%s\" in\n%s", forged[k].off, forged[k].msg,
              log_.text);
      CHECK(0);
    }
  }
  CHECK(t == NULL);
  /* the derivatives are computed again, so a NaN in them is not the state's business */
  memcpy(b, good, n);
  memcpy(b + REAL(VR_DU), &nan, 8);
  reseal(b, n);
  CHECK(api.DeSerializeFMUstate(c, (fmi2Byte*)b, n, &t) == fmi2OK);
  CHECK(api.FreeFMUstate(c, &t) == fmi2OK);
  /* a stop time is checked only where one is defined; with one, it must not precede the start */
  int32_t one = 1, two = 2, seven = 7;
  memcpy(b, good, n);
  memcpy(b + 112, &nan, 8);
  reseal(b, n);
  CHECK(api.DeSerializeFMUstate(c, (fmi2Byte*)b, n, &t) == fmi2OK);
  CHECK(api.FreeFMUstate(c, &t) == fmi2OK);
  memcpy(b + 76, &one, 4);
  reseal(b, n);
  rt_log_clear(&log_);
  CHECK(api.DeSerializeFMUstate(c, (fmi2Byte*)b, n, &t) == fmi2Error);
  CHECK(rt_log_has(&log_, "stopTime = nan"));
  double before = -1.0;
  memcpy(b + 112, &before, 8);
  reseal(b, n);
  rt_log_clear(&log_);
  CHECK(api.DeSerializeFMUstate(c, (fmi2Byte*)b, n, &t) == fmi2Error);
  CHECK(rt_log_has(&log_, "before startTime"));
  /* flags and the last step's status */
  const unsigned flag_off[] = {72, 76, 80};
  for (int k = 0; k < 3; k++) {
    memcpy(b, good, n);
    memcpy(b + flag_off[k], &two, 4);
    reseal(b, n);
    CHECK(api.DeSerializeFMUstate(c, (fmi2Byte*)b, n, &t) == fmi2Error);
  }
  memcpy(b, good, n);
  memcpy(b + 84, &seven, 4);
  reseal(b, n);
  rt_log_clear(&log_);
  CHECK(api.DeSerializeFMUstate(c, (fmi2Byte*)b, n, &t) == fmi2Error);
  CHECK(rt_log_has(&log_, "invalid flag or status"));
  /* and the good bytes still restore */
  CHECK(api.DeSerializeFMUstate(c, (fmi2Byte*)good, n, &t) == fmi2OK);
  CHECK(api.SetFMUstate(c, t) == fmi2OK);
  CHECK(api.FreeFMUstate(c, &t) == fmi2OK);
  CHECK(api.FreeFMUstate(c, &s) == fmi2OK);
  free(good);
  free(b);
  api.FreeInstance(c);
}

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* solver.maxStep = 1e-300 is refused; the smallest accepted one, over a step that would need a
 * billion internal steps, ends in fmi2Discard at the ceiling of the step budget, promptly */
static void test_max_step(void) {
  fmi2Component c = start_cs();
  const fmi2ValueReference ms = KF_VR_MAX_STEP;
  double v = 1e-300;
  rt_log_clear(&log_);
  CHECK(api.SetReal(c, &ms, 1, &v) == fmi2Error);
  CHECK(rt_log_has(&log_, "below the smallest step, 1e-09 s"));
  v = KF_MAX_STEP_MIN / 2;
  CHECK(api.SetReal(c, &ms, 1, &v) == fmi2Error);
  v = 0.0;
  CHECK(api.SetReal(c, &ms, 1, &v) == fmi2OK);
  v = KF_MAX_STEP_MIN;
  CHECK(api.SetReal(c, &ms, 1, &v) == fmi2OK);
  rt_log_clear(&log_);
  double t0 = now_s();
  CHECK(api.DoStep(c, 0.01, 1.0, fmi2True) == fmi2Discard);
  double dt = now_s() - t0;
  printf("maxStep %g over a 1 s step: fmi2Discard after %.2f s\n", KF_MAX_STEP_MIN, dt);
  CHECK(rt_log_has(&log_, "more than 1000000 internal CVODE steps"));
  CHECK(rt_log_count(&log_, "internal CVODE steps") == 1);
  api.FreeInstance(c);
}

int main(void) {
  api = rt_api_linked();
  cb = rt_callbacks(&log_);
  test_values();
  test_max_step();
  CHECK(atomic_load(&rt_allocs) == atomic_load(&rt_frees));
  CHECK_DONE();
}
