/* test_rt_state.c -- FMU states (kf_rt_state.c): a restored run continues bit for bit like
 * the original, serialized states survive a round trip into another instance, and corrupt or
 * foreign bytes are refused. model_pendulum.c is linked in; its stop makes state events
 * happen in the stretch that is repeated. */
#include <math.h>
#include <stdint.h>

#include "kf_model.h"
#include "kf_runtime_info.h"
#include "rt_test.h"

enum { VR_Q = 0, VR_U, VR_DQ, VR_DU, VR_L, VR_D, VR_G, VR_QSTOP, VR_KSTOP, VR_TAU, VR_ANGLE,
       VR_X };

static rt_api api;
static rt_log log_;
static fmi2CallbackFunctions cb;

#define N 100 /* steps before the state is saved; the stop is hit at 0.20 s, left at 0.32 s */
#define M 700 /* steps after */
#define H 1e-3

/* M steps from t, with an input that changes every 50 steps; q, u, x after each */
static int run(fmi2Component c, double t, double* rec) {
  const fmi2ValueReference vr[3] = {VR_Q, VR_U, VR_X}, tau = VR_TAU;
  int ok = 1;
  for (int k = 0; k < M; k++) {
    if (k % 50 == 0) {
      double v = 0.5 * sin(0.1 * k);
      ok &= api.SetReal(c, &tau, 1, &v) == fmi2OK;
    }
    ok &= api.DoStep(c, t + k * H, H, fmi2True) == fmi2OK;
    ok &= api.GetReal(c, vr, 3, rec + 3 * k) == fmi2OK;
  }
  return ok;
}

static fmi2Component start_cs(const char* name) {
  fmi2Component c = api.Instantiate(name, fmi2CoSimulation, kf_guid, "", &cb, 0, 0);
  CHECK(api.SetupExperiment(c, fmi2True, 1e-8, 0.0, fmi2False, 0.0) == fmi2OK);
  CHECK(api.EnterInitializationMode(c) == fmi2OK);
  CHECK(api.ExitInitializationMode(c) == fmi2OK);
  for (int k = 0; k < N; k++) CHECK(api.DoStep(c, k * H, H, fmi2True) == fmi2OK);
  return c;
}

static double rec1[3 * M], rec2[3 * M], rec3[3 * M], rec4[3 * M];

static void test_get_set(void) {
  fmi2Component c = start_cs("a");
  const double t = N * H;
  fmi2FMUstate s = NULL;
  CHECK(api.GetFMUstate(c, &s) == fmi2OK && s != NULL);
  const fmi2String ev[1] = {"logEvents"};
  CHECK(api.SetDebugLogging(c, fmi2True, 1, ev) == fmi2OK);
  rt_log_clear(&log_);
  CHECK(run(c, t, rec1));
  int events = rt_log_count(&log_, "state event");
  /* back to t, and the same M steps again */
  CHECK(api.SetFMUstate(c, s) == fmi2OK);
  CHECK(run(c, t, rec2));
  printf("restored run: %d state events in %d steps, bit-identical: %s\n", events, M,
         rt_same_bits(rec1, rec2, 3 * M) ? "yes" : "no");
  CHECK(events >= 2);
  CHECK(rt_same_bits(rec1, rec2, 3 * M));

  /* serialized, read back by another instance that has been elsewhere */
  size_t size = 0;
  CHECK(api.SerializedFMUstateSize(c, s, &size) == fmi2OK && size > 64);
  fmi2Byte* bytes = (fmi2Byte*)malloc(size);
  CHECK(api.SerializeFMUstate(c, s, bytes, size - 1) == fmi2Error);
  CHECK(api.SerializeFMUstate(c, s, bytes, size) == fmi2OK);
  fmi2Component b = start_cs("b");
  for (int k = 0; k < 123; k++) CHECK(api.DoStep(b, (N + k) * H, H, fmi2True) == fmi2OK);
  fmi2FMUstate sb = NULL;
  CHECK(api.DeSerializeFMUstate(b, bytes, size, &sb) == fmi2OK);
  CHECK(api.SetFMUstate(b, sb) == fmi2OK);
  CHECK(run(b, t, rec3));
  CHECK(rt_same_bits(rec1, rec3, 3 * M));
  /* and by a fresh instance that never stepped, with another solver set before */
  fmi2Component f = api.Instantiate("f", fmi2CoSimulation, kf_guid, "", &cb, 0, 0);
  const fmi2ValueReference ivr = KF_IVR_SOLVER;
  const fmi2Integer adams = 1;
  CHECK(api.SetInteger(f, &ivr, 1, &adams) == fmi2OK);
  fmi2FMUstate sf = NULL;
  CHECK(api.DeSerializeFMUstate(f, bytes, size, &sf) == fmi2OK);
  CHECK(api.SetFMUstate(f, sf) == fmi2OK);
  CHECK(run(f, t, rec4));
  CHECK(rt_same_bits(rec1, rec4, 3 * M));
  fmi2Integer solver = -1;
  CHECK(api.GetInteger(f, &ivr, 1, &solver) == fmi2OK && solver == KF_SOLVER_START);

  /* a state handle is reused by a second fmi2GetFMUstate */
  fmi2FMUstate again = s;
  CHECK(api.GetFMUstate(c, &again) == fmi2OK && again == s);
  /* after a failed step, a saved state brings the instance back */
  const fmi2ValueReference L = VR_L;
  const double zero = 0.0;
  double tc = t + M * H;
  CHECK(api.SetReal(c, &L, 1, &zero) == fmi2OK);
  CHECK(api.DoStep(c, tc, H, fmi2True) == fmi2Discard);
  CHECK(api.DoStep(c, tc, H, fmi2True) == fmi2Error); /* Step Failed */
  CHECK(api.SetFMUstate(c, s) == fmi2OK);
  CHECK(api.DoStep(c, tc, H, fmi2True) == fmi2OK);
  CHECK(api.Terminate(c) == fmi2OK);
  CHECK(api.SetFMUstate(c, s) == fmi2OK); /* from Terminated, too */
  CHECK(api.DoStep(c, tc, H, fmi2True) == fmi2OK);

  CHECK(api.FreeFMUstate(c, &s) == fmi2OK && s == NULL);
  CHECK(api.FreeFMUstate(c, &s) == fmi2OK);
  CHECK(api.FreeFMUstate(b, &sb) == fmi2OK);
  CHECK(api.FreeFMUstate(f, &sf) == fmi2OK);
  free(bytes);
  api.FreeInstance(c);
  api.FreeInstance(b);
  api.FreeInstance(f);
}

/* FNV-1a, as the runtime checksums its states: lets the test forge well-formed states */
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

static void test_corrupt(void) {
  fmi2Component c = start_cs("c");
  fmi2FMUstate s = NULL;
  CHECK(api.GetFMUstate(c, &s) == fmi2OK);
  size_t n = 0;
  CHECK(api.SerializedFMUstateSize(c, s, &n) == fmi2OK);
  unsigned char* good = (unsigned char*)malloc(n + 16);
  unsigned char* b = (unsigned char*)malloc(n + 16);
  CHECK(api.SerializeFMUstate(c, s, (fmi2Byte*)good, n) == fmi2OK);
  fmi2FMUstate t = NULL;
  /* every single flipped byte is caught */
  int caught = 0;
  for (size_t i = 0; i < n; i++) {
    memcpy(b, good, n);
    b[i] ^= 0x20;
    caught += api.DeSerializeFMUstate(c, (fmi2Byte*)b, n, &t) == fmi2Error;
  }
  CHECK(caught == (int)n);
  CHECK(t == NULL);
  /* truncated, padded, empty */
  CHECK(api.DeSerializeFMUstate(c, (fmi2Byte*)good, n - 1, &t) == fmi2Error);
  CHECK(api.DeSerializeFMUstate(c, (fmi2Byte*)good, 10, &t) == fmi2Error);
  CHECK(api.DeSerializeFMUstate(c, (fmi2Byte*)good, 0, &t) == fmi2Error);
  memcpy(b, good, n);
  memset(b + n, 0, 16);
  CHECK(api.DeSerializeFMUstate(c, (fmi2Byte*)b, n + 16, &t) == fmi2Error);
  CHECK(api.DeSerializeFMUstate(c, NULL, n, &t) == fmi2Error);
  CHECK(api.DeSerializeFMUstate(c, (fmi2Byte*)good, n, NULL) == fmi2Error);
  /* well sealed but wrong: magic, format version, model, sizes, state machine state */
  rt_log_clear(&log_);
  struct {
    size_t off;
    unsigned char val;
    const char* msg;
  } forged[] = {{0, 'X', "no magic"},          {8, 9, "format"},
                {24, 0x55, "another model"},   {32, 3, "another model"},
                {48, 2, "another model"},      {56, 0, "Model Exchange"},
                {64, 0x7f, "invalid state"},   {68, 6, "invalid state"}};
  for (size_t k = 0; k < sizeof forged / sizeof forged[0]; k++) {
    memcpy(b, good, n);
    b[forged[k].off] = forged[k].val;
    reseal(b, n);
    CHECK(api.DeSerializeFMUstate(c, (fmi2Byte*)b, n, &t) == fmi2Error);
    if (!rt_log_has(&log_, forged[k].msg)) {
      fprintf(stderr, "forged byte %zu: no \"%s\" in\n%s", forged[k].off, forged[k].msg,
              log_.text);
      CHECK(0);
    }
  }
  /* a Model Exchange instance refuses a Co-Simulation state */
  fmi2Component me = api.Instantiate("me", fmi2ModelExchange, kf_guid, "", &cb, 0, 0);
  CHECK(api.DeSerializeFMUstate(me, (fmi2Byte*)good, n, &t) == fmi2Error);
  CHECK(api.SetFMUstate(me, s) == fmi2Error);
  /* handles that are not states */
  double junk[8] = {0};
  CHECK(api.SetFMUstate(c, junk) == fmi2Error);
  CHECK(api.SetFMUstate(c, NULL) == fmi2Error);
  fmi2FMUstate j = junk;
  CHECK(api.FreeFMUstate(c, &j) == fmi2Error);
  CHECK(api.SerializedFMUstateSize(c, junk, &n) == fmi2Error);
  CHECK(api.GetFMUstate(c, NULL) == fmi2Error);
  /* the good bytes still work after all that */
  CHECK(api.DeSerializeFMUstate(c, (fmi2Byte*)good, n, &t) == fmi2OK);
  CHECK(api.SetFMUstate(c, t) == fmi2OK);
  CHECK(api.FreeFMUstate(c, &t) == fmi2OK);
  CHECK(api.FreeFMUstate(c, &s) == fmi2OK);
  free(good);
  free(b);
  api.FreeInstance(me);
  api.FreeInstance(c);
}

/* Model Exchange: the state (time, states, inputs, mode) comes back */
static void test_me_state(void) {
  fmi2Component c = api.Instantiate("me", fmi2ModelExchange, kf_guid, "", &cb, 0, 0);
  CHECK(api.EnterInitializationMode(c) == fmi2OK);
  CHECK(api.ExitInitializationMode(c) == fmi2OK);
  CHECK(api.EnterContinuousTimeMode(c) == fmi2OK);
  const double x1[2] = {0.1, -0.2}, x2[2] = {0.5, 0.6};
  CHECK(api.SetTime(c, 1.5) == fmi2OK);
  CHECK(api.SetContinuousStates(c, x1, 2) == fmi2OK);
  double d1[2], d2[2], x[2];
  CHECK(api.GetDerivatives(c, d1, 2) == fmi2OK);
  fmi2FMUstate s = NULL;
  CHECK(api.GetFMUstate(c, &s) == fmi2OK);
  CHECK(api.SetContinuousStates(c, x2, 2) == fmi2OK);
  CHECK(api.EnterEventMode(c) == fmi2OK);
  const fmi2ValueReference g = VR_G;
  const double g2 = 1.62;
  CHECK(api.SetReal(c, &g, 1, &g2) == fmi2OK);
  CHECK(api.SetFMUstate(c, s) == fmi2OK);
  CHECK(api.SetContinuousStates(c, x1, 2) == fmi2OK); /* back in continuous-time mode */
  CHECK(api.GetContinuousStates(c, x, 2) == fmi2OK && rt_same_bits(x, x1, 2));
  CHECK(api.GetDerivatives(c, d2, 2) == fmi2OK && rt_same_bits(d1, d2, 2));
  CHECK(api.FreeFMUstate(c, &s) == fmi2OK);
  api.FreeInstance(c);
}

int main(void) {
  api = rt_api_linked();
  cb = rt_callbacks(&log_);
  test_get_set();
  test_corrupt();
  test_me_state();
  CHECK(atomic_load(&rt_allocs) == atomic_load(&rt_frees));
  CHECK_DONE();
}
