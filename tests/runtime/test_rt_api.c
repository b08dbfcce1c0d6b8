/* test_rt_api.c -- the runtime's guard rails (kf_rt_common.c): calls in the wrong state,
 * NULL pointers, bad value references and sizes, fmi2Instantiate's checks, logging. Every
 * misuse returns fmi2Error with a message naming the instance, and leaves the instance as it
 * was. model_pendulum.c is linked in. */
#include <math.h>

#include "kf_model.h"
#include "kf_runtime_info.h"
#include "rt_test.h"

enum { VR_Q = 0, VR_U, VR_DQ, VR_DU, VR_L, VR_D, VR_G, VR_QSTOP, VR_KSTOP, VR_TAU, VR_ANGLE,
       VR_X };
#define NREAL 12

static rt_api api;
static rt_log log_;
static fmi2CallbackFunctions cb;

/* an error, with one more message, naming the instance */
#define CHECK_ERR(call)                           \
  do {                                            \
    int n0_ = log_.n_error;                       \
    CHECK((call) == fmi2Error);                   \
    CHECK(log_.n_error == n0_ + 1);               \
  } while (0)

static void test_instantiate(void) {
  fmi2CallbackFunctions no_alloc = cb;
  no_alloc.allocateMemory = NULL;
  rt_log_clear(&log_);
  CHECK(api.Instantiate("a", fmi2CoSimulation, kf_guid, "", NULL, 0, 0) == NULL);
  CHECK(api.Instantiate("a", fmi2CoSimulation, kf_guid, "", &no_alloc, 0, 0) == NULL);
  CHECK(rt_log_has(&log_, "allocateMemory"));
  CHECK(api.Instantiate("a", fmi2CoSimulation, "{not-this-model}", "", &cb, 0, 0) == NULL);
  CHECK(rt_log_has(&log_, "GUID"));
  CHECK(api.Instantiate("a", fmi2CoSimulation, NULL, "", &cb, 0, 0) == NULL);
  CHECK(api.Instantiate("a", (fmi2Type)42, kf_guid, "", &cb, 0, 0) == NULL);
  CHECK(api.Instantiate(NULL, fmi2CoSimulation, kf_guid, "", &cb, 0, 0) == NULL);
  CHECK(api.Instantiate("", fmi2CoSimulation, kf_guid, "", &cb, 0, 0) == NULL);
  CHECK(log_.n_error == 6);
  /* without a logger the checks still hold */
  fmi2CallbackFunctions quiet = cb;
  quiet.logger = NULL;
  CHECK(api.Instantiate("a", fmi2CoSimulation, "{x}", "", &quiet, 0, 0) == NULL);
  fmi2Component c = api.Instantiate("a", fmi2ModelExchange, kf_guid, NULL, &quiet, 0, 0);
  CHECK(c != NULL);
  CHECK(api.GetReal(c, NULL, 1, NULL) == fmi2Error);
  api.FreeInstance(c);
  CHECK(strcmp(api.GetVersion(), "2.0") == 0);
  CHECK(strcmp(api.GetTypesPlatform(), "default") == 0);
}

/* every function, given no instance, returns fmi2Error (or nothing) and does not crash */
static void test_null_component(void) {
  double r[4] = {0};
  fmi2ValueReference vr[1] = {0};
  fmi2Integer i[1];
  fmi2Boolean b[1];
  fmi2String s[1];
  fmi2Status st;
  fmi2FMUstate fs = NULL;
  size_t sz;
  fmi2Byte bytes[8] = {0};
  fmi2EventInfo ev;
  fmi2Component c = NULL;
  CHECK(api.SetDebugLogging(c, 1, 0, NULL) == fmi2Error);
  api.FreeInstance(c);
  CHECK(api.SetupExperiment(c, 0, 0, 0, 0, 0) == fmi2Error);
  CHECK(api.EnterInitializationMode(c) == fmi2Error);
  CHECK(api.ExitInitializationMode(c) == fmi2Error);
  CHECK(api.Terminate(c) == fmi2Error);
  CHECK(api.Reset(c) == fmi2Error);
  CHECK(api.GetReal(c, vr, 1, r) == fmi2Error);
  CHECK(api.GetInteger(c, vr, 1, i) == fmi2Error);
  CHECK(api.GetBoolean(c, vr, 1, b) == fmi2Error);
  CHECK(api.GetString(c, vr, 1, s) == fmi2Error);
  CHECK(api.SetReal(c, vr, 1, r) == fmi2Error);
  CHECK(api.SetInteger(c, vr, 1, i) == fmi2Error);
  CHECK(api.SetBoolean(c, vr, 1, b) == fmi2Error);
  CHECK(api.SetString(c, vr, 1, s) == fmi2Error);
  CHECK(api.GetFMUstate(c, &fs) == fmi2Error);
  CHECK(api.SetFMUstate(c, fs) == fmi2Error);
  CHECK(api.FreeFMUstate(c, &fs) == fmi2Error);
  CHECK(api.SerializedFMUstateSize(c, fs, &sz) == fmi2Error);
  CHECK(api.SerializeFMUstate(c, fs, bytes, 8) == fmi2Error);
  CHECK(api.DeSerializeFMUstate(c, bytes, 8, &fs) == fmi2Error);
  CHECK(api.GetDirectionalDerivative(c, vr, 1, vr, 1, r, r) == fmi2Error);
  CHECK(api.EnterEventMode(c) == fmi2Error);
  CHECK(api.NewDiscreteStates(c, &ev) == fmi2Error);
  CHECK(api.EnterContinuousTimeMode(c) == fmi2Error);
  CHECK(api.CompletedIntegratorStep(c, 1, b, b) == fmi2Error);
  CHECK(api.SetTime(c, 0) == fmi2Error);
  CHECK(api.SetContinuousStates(c, r, 2) == fmi2Error);
  CHECK(api.GetDerivatives(c, r, 2) == fmi2Error);
  CHECK(api.GetEventIndicators(c, r, 1) == fmi2Error);
  CHECK(api.GetContinuousStates(c, r, 2) == fmi2Error);
  CHECK(api.GetNominalsOfContinuousStates(c, r, 2) == fmi2Error);
  CHECK(api.SetRealInputDerivatives(c, vr, 1, i, r) == fmi2Error);
  CHECK(api.GetRealOutputDerivatives(c, vr, 1, i, r) == fmi2Error);
  CHECK(api.DoStep(c, 0, 1, 1) == fmi2Error);
  CHECK(api.CancelStep(c) == fmi2Error);
  CHECK(api.GetStatus(c, fmi2DoStepStatus, &st) == fmi2Error);
  CHECK(api.GetRealStatus(c, fmi2LastSuccessfulTime, r) == fmi2Error);
  CHECK(api.GetIntegerStatus(c, fmi2DoStepStatus, i) == fmi2Error);
  CHECK(api.GetBooleanStatus(c, fmi2Terminated, b) == fmi2Error);
  CHECK(api.GetStringStatus(c, fmi2PendingStatus, s) == fmi2Error);
  /* something that is not an instance is not mistaken for one */
  double junk[64] = {0};
  CHECK(api.DoStep(junk, 0, 1, 1) == fmi2Error);
  api.FreeInstance(junk);
}

/* calls the state machine does not allow where the instance is: fmi2Error, state kept */
static void test_wrong_state_me(void) {
  rt_log_clear(&log_);
  log_.expect_instance = "me";
  fmi2Component c = api.Instantiate("me", fmi2ModelExchange, kf_guid, "", &cb, 0, 0);
  double x[2], z[1], r = 0.5;
  const fmi2ValueReference q = VR_Q, tau = VR_TAU, d = VR_D;
  fmi2EventInfo ev;
  fmi2Boolean b1, b2;
  fmi2Status st;
  /* Instantiated */
  CHECK_ERR(api.GetReal(c, &q, 1, &r));
  CHECK_ERR(api.ExitInitializationMode(c));
  CHECK_ERR(api.SetTime(c, 1.0));
  CHECK_ERR(api.GetDerivatives(c, x, 2));
  CHECK_ERR(api.GetContinuousStates(c, x, 2));
  CHECK_ERR(api.NewDiscreteStates(c, &ev));
  CHECK_ERR(api.EnterEventMode(c));
  CHECK_ERR(api.Terminate(c));
  CHECK_ERR(api.GetDirectionalDerivative(c, &q, 1, &q, 1, x, x));
  /* Co-Simulation functions on a Model Exchange instance */
  CHECK_ERR(api.DoStep(c, 0.0, 0.1, 1));
  CHECK_ERR(api.GetStatus(c, fmi2DoStepStatus, &st));
  CHECK_ERR(api.GetRealStatus(c, fmi2LastSuccessfulTime, &r));
  CHECK(api.GetNominalsOfContinuousStates(c, x, 2) == fmi2OK);
  CHECK(api.EnterInitializationMode(c) == fmi2OK);
  /* Initialization Mode */
  CHECK_ERR(api.SetupExperiment(c, 0, 0, 0, 0, 0));
  CHECK_ERR(api.EnterInitializationMode(c));
  CHECK_ERR(api.EnterContinuousTimeMode(c));
  CHECK_ERR(api.SetContinuousStates(c, x, 2));
  CHECK_ERR(api.GetDerivatives(c, x, 2));
  CHECK(api.GetContinuousStates(c, x, 2) == fmi2OK);
  CHECK(api.GetEventIndicators(c, z, 1) == fmi2OK);
  CHECK(api.ExitInitializationMode(c) == fmi2OK);
  /* Event Mode */
  CHECK_ERR(api.SetContinuousStates(c, x, 2));
  CHECK_ERR(api.CompletedIntegratorStep(c, 1, &b1, &b2));
  CHECK_ERR(api.ExitInitializationMode(c));
  CHECK_ERR(api.SetReal(c, &q, 1, &r)); /* a state is not an input */
  CHECK(api.SetReal(c, &d, 1, &r) == fmi2OK);
  CHECK(api.NewDiscreteStates(c, &ev) == fmi2OK);
  CHECK(api.EnterContinuousTimeMode(c) == fmi2OK);
  /* Continuous-Time Mode */
  CHECK_ERR(api.NewDiscreteStates(c, &ev));
  CHECK_ERR(api.EnterContinuousTimeMode(c));
  CHECK_ERR(api.SetReal(c, &d, 1, &r)); /* tunable parameters only in event mode */
  CHECK(api.SetReal(c, &tau, 1, &r) == fmi2OK);
  CHECK(api.SetContinuousStates(c, x, 2) == fmi2OK);
  CHECK(api.CompletedIntegratorStep(c, 1, &b1, &b2) == fmi2OK);
  CHECK(api.Terminate(c) == fmi2OK);
  /* Terminated: values may be read, nothing changed, until a reset */
  CHECK_ERR(api.SetContinuousStates(c, x, 2));
  CHECK_ERR(api.SetTime(c, 2.0));
  CHECK_ERR(api.SetReal(c, &tau, 1, &r));
  CHECK_ERR(api.Terminate(c));
  CHECK(api.GetReal(c, &q, 1, &r) == fmi2OK);
  CHECK(api.GetDerivatives(c, x, 2) == fmi2OK);
  CHECK(api.Reset(c) == fmi2OK);
  CHECK(api.SetupExperiment(c, 0, 0, 0, 0, 0) == fmi2OK);
  CHECK(log_.wrong_instance == 0);
  api.FreeInstance(c);
  log_.expect_instance = NULL;
}

static void test_wrong_state_cs(void) {
  log_.expect_instance = "cs";
  fmi2Component c = api.Instantiate("cs", fmi2CoSimulation, kf_guid, "", &cb, 0, 0);
  double x[2], r = 0.5;
  const fmi2ValueReference q = VR_Q, tau = VR_TAU, ivr = KF_IVR_SOLVER;
  fmi2Integer adams = 1;
  fmi2EventInfo ev;
  CHECK_ERR(api.DoStep(c, 0.0, 0.1, 1));
  /* Model Exchange functions on a Co-Simulation instance */
  CHECK_ERR(api.SetTime(c, 0.0));
  CHECK_ERR(api.GetDerivatives(c, x, 2));
  CHECK_ERR(api.NewDiscreteStates(c, &ev));
  CHECK_ERR(api.GetNominalsOfContinuousStates(c, x, 2));
  CHECK(api.SetReal(c, &q, 1, &r) == fmi2OK); /* a start value */
  CHECK(api.EnterInitializationMode(c) == fmi2OK);
  CHECK_ERR(api.DoStep(c, 0.0, 0.1, 1));
  CHECK(api.SetInteger(c, &ivr, 1, &adams) == fmi2OK);
  CHECK(api.ExitInitializationMode(c) == fmi2OK);
  /* Step Complete: states and fixed parameters are no longer set from outside */
  CHECK_ERR(api.SetReal(c, &q, 1, &r));
  CHECK_ERR(api.SetInteger(c, &ivr, 1, &adams));
  CHECK(api.SetReal(c, &tau, 1, &r) == fmi2OK);
  CHECK_ERR(api.EnterInitializationMode(c));
  CHECK(api.DoStep(c, 0.0, 0.1, 1) == fmi2OK);
  fmi2Integer solver = -1;
  CHECK(api.GetInteger(c, &ivr, 1, &solver) == fmi2OK && solver == 1);
  CHECK(api.Terminate(c) == fmi2OK);
  CHECK_ERR(api.DoStep(c, 0.1, 0.1, 1));
  CHECK_ERR(api.SetReal(c, &tau, 1, &r));
  CHECK(api.GetReal(c, &q, 1, &r) == fmi2OK);
  /* Reset: back to Instantiated with the start values */
  CHECK(api.Reset(c) == fmi2OK);
  CHECK_ERR(api.GetReal(c, &q, 1, &r));
  CHECK(api.EnterInitializationMode(c) == fmi2OK);
  CHECK(api.GetReal(c, &q, 1, &r) == fmi2OK && r == kf_x_start[0]);
  CHECK(api.GetInteger(c, &ivr, 1, &solver) == fmi2OK && solver == KF_SOLVER_START);
  CHECK(api.ExitInitializationMode(c) == fmi2OK);
  CHECK(api.DoStep(c, 0.0, 0.1, 1) == fmi2OK);
  CHECK(log_.wrong_instance == 0);
  api.FreeInstance(c);
  log_.expect_instance = NULL;
}

/* NULL arrays, value references out of range or of the wrong kind, wrong sizes */
static void test_bad_arguments(void) {
  fmi2Component c = api.Instantiate("me", fmi2ModelExchange, kf_guid, "", &cb, 0, 0);
  CHECK(api.EnterInitializationMode(c) == fmi2OK);
  CHECK(api.ExitInitializationMode(c) == fmi2OK);
  double r[NREAL + 2];
  fmi2ValueReference all[NREAL + 1];
  for (int i = 0; i <= NREAL; i++) all[i] = (fmi2ValueReference)i;
  CHECK(api.GetReal(c, all, NREAL + 1, r) == fmi2OK); /* every Real, max step included */
  CHECK(r[NREAL] == 0.0);
  const fmi2ValueReference bad = NREAL + 1, huge = 0xffffffffu, dq = VR_DQ, y = VR_ANGLE;
  CHECK_ERR(api.GetReal(c, &bad, 1, r));
  CHECK_ERR(api.GetReal(c, &huge, 1, r));
  CHECK_ERR(api.GetReal(c, NULL, 1, r));
  CHECK_ERR(api.GetReal(c, all, 1, NULL));
  CHECK(api.GetReal(c, NULL, 0, NULL) == fmi2OK);
  CHECK_ERR(api.SetReal(c, &dq, 1, r)); /* a derivative */
  CHECK_ERR(api.SetReal(c, &y, 1, r));  /* an output */
  CHECK_ERR(api.SetReal(c, &bad, 1, r));
  /* all or nothing: one bad element, nothing set */
  const fmi2ValueReference mix[2] = {VR_D, VR_ANGLE};
  const double mixv[2] = {0.7, 1.0};
  CHECK_ERR(api.SetReal(c, mix, 2, mixv));
  const fmi2ValueReference d = VR_D;
  CHECK(api.GetReal(c, &d, 1, r) == fmi2OK && r[0] == kf_p_start[1]);
  const double nan = NAN, inf = INFINITY;
  CHECK_ERR(api.SetReal(c, &d, 1, &nan));
  CHECK_ERR(api.SetReal(c, &d, 1, &inf));
  fmi2Integer iv[1] = {0};
  fmi2Boolean bv[1] = {0};
  fmi2String sv[1] = {NULL};
  const fmi2ValueReference i1 = 1, zero = 0;
  CHECK_ERR(api.GetInteger(c, &i1, 1, iv));
  CHECK_ERR(api.GetBoolean(c, &zero, 1, bv));
  CHECK_ERR(api.GetString(c, &zero, 1, sv));
  CHECK_ERR(api.SetBoolean(c, &zero, 1, bv));
  CHECK_ERR(api.SetString(c, &zero, 1, sv));
  CHECK(api.GetBoolean(c, NULL, 0, NULL) == fmi2OK);
  CHECK(api.SetString(c, NULL, 0, NULL) == fmi2OK);
  CHECK(api.EnterContinuousTimeMode(c) == fmi2OK);
  double x[3];
  CHECK_ERR(api.GetDerivatives(c, x, 3));
  CHECK_ERR(api.GetDerivatives(c, NULL, 2));
  CHECK_ERR(api.GetContinuousStates(c, x, 1));
  CHECK_ERR(api.SetContinuousStates(c, NULL, 2));
  CHECK_ERR(api.GetEventIndicators(c, x, 0));
  CHECK_ERR(api.GetEventIndicators(c, NULL, 1));
  CHECK_ERR(api.GetNominalsOfContinuousStates(c, x, 3));
  const double xs[2] = {NAN, 0.0};
  CHECK_ERR(api.SetContinuousStates(c, xs, 2));
  CHECK_ERR(api.SetTime(c, NAN));
  CHECK_ERR(api.CompletedIntegratorStep(c, 1, NULL, NULL));
  CHECK(api.EnterEventMode(c) == fmi2OK);
  CHECK_ERR(api.NewDiscreteStates(c, NULL));
  /* the instance still works after all that */
  CHECK(api.EnterContinuousTimeMode(c) == fmi2OK);
  CHECK(api.GetDerivatives(c, x, 2) == fmi2OK);
  CHECK(x[0] == kf_x_start[1]);
  api.FreeInstance(c);

  fmi2Component s = api.Instantiate("cs", fmi2CoSimulation, kf_guid, "", &cb, 0, 0);
  const fmi2ValueReference ivr = KF_IVR_SOLVER;
  const fmi2Integer six = 6, minus_one = -1; /* solver.method is 0 .. 5 */
  CHECK_ERR(api.SetInteger(s, &ivr, 1, &six));
  CHECK_ERR(api.SetInteger(s, &ivr, 1, &minus_one));
  CHECK_ERR(api.SetupExperiment(s, fmi2True, -1e-6, 0.0, 0, 0));
  CHECK_ERR(api.SetupExperiment(s, fmi2False, 0.0, 1.0, fmi2True, 0.5));
  CHECK_ERR(api.SetupExperiment(s, fmi2False, 0.0, NAN, 0, 0));
  CHECK(api.SetupExperiment(s, fmi2True, 1e-8, 1.0, fmi2True, 2.0) == fmi2OK);
  CHECK(api.EnterInitializationMode(s) == fmi2OK);
  CHECK(api.ExitInitializationMode(s) == fmi2OK);
  CHECK_ERR(api.DoStep(s, 0.0, 0.1, 1)); /* the experiment starts at 1 */
  CHECK(api.DoStep(s, 1.0, 0.1, 1) == fmi2OK);
  CHECK_ERR(api.GetStatus(s, fmi2DoStepStatus, NULL));
  CHECK_ERR(api.GetBooleanStatus(s, fmi2Terminated, NULL));
  CHECK_ERR(api.GetStringStatus(s, fmi2PendingStatus, NULL));
  CHECK_ERR(api.GetIntegerStatus(s, fmi2DoStepStatus, NULL));
  api.FreeInstance(s);
}

/* categories and the loggingOn switch */
static void test_logging(void) {
  fmi2Component c = api.Instantiate("log 100%", fmi2CoSimulation, kf_guid, "", &cb, 0, 0);
  CHECK(api.EnterInitializationMode(c) == fmi2OK);
  CHECK(api.ExitInitializationMode(c) == fmi2OK);
  rt_log_clear(&log_);
  for (int i = 0; i < 10; i++) CHECK(api.DoStep(c, i * 0.1, 0.1, 1) == fmi2OK);
  CHECK(log_.n == 0); /* loggingOn = false: quiet while all is well */
  /* errors always come through; a '%' in a name arrives as it is */
  const fmi2ValueReference bad = 99;
  double r;
  CHECK(api.GetReal(c, &bad, 1, &r) == fmi2Error);
  CHECK(log_.n == 1 && rt_log_has(&log_, "[3 logStatusError] fmi2GetReal: value reference 99"));
  const fmi2String unknown[2] = {"logEvents", "log%s%n"};
  CHECK(api.SetDebugLogging(c, fmi2True, 2, unknown) == fmi2Error);
  CHECK(rt_log_has(&log_, "unknown log category \"log%s%n\""));
  CHECK(api.SetDebugLogging(c, fmi2True, 1, NULL) == fmi2Error);
  /* events only: no call trace; events are logged (the stop is hit at 2.04 s, left at
   * 2.16 s) */
  rt_log_clear(&log_);
  CHECK(api.SetDebugLogging(c, fmi2True, 1, unknown) == fmi2OK);
  for (int i = 10; i < 25; i++) CHECK(api.DoStep(c, i * 0.1, 0.1, 1) == fmi2OK);
  CHECK(rt_log_count(&log_, "logEvents") >= 2 && rt_log_count(&log_, "logEvents") == log_.n);
  /* everything, then nothing */
  const fmi2String all[1] = {"logAll"};
  CHECK(api.SetDebugLogging(c, fmi2True, 1, all) == fmi2OK);
  rt_log_clear(&log_);
  CHECK(api.DoStep(c, 2.5, 0.1, 1) == fmi2OK);
  CHECK(rt_log_has(&log_, "[0 logAll] fmi2DoStep"));
  CHECK(api.SetDebugLogging(c, fmi2False, 0, NULL) == fmi2OK);
  rt_log_clear(&log_);
  for (int i = 26; i < 35; i++) CHECK(api.DoStep(c, i * 0.1, 0.1, 1) == fmi2OK);
  CHECK(log_.n == 0);
  CHECK(api.GetReal(c, &bad, 1, &r) == fmi2Error); /* errors still */
  CHECK(log_.n == 1);
  api.FreeInstance(c);

  /* loggingOn = true at instantiation: everything from the start */
  rt_log_clear(&log_);
  c = api.Instantiate("loud", fmi2CoSimulation, kf_guid, "", &cb, 0, fmi2True);
  CHECK(rt_log_has(&log_, "fmi2Instantiate: Co-Simulation (pendulum)"));
  api.FreeInstance(c);
}

int main(void) {
  api = rt_api_linked();
  cb = rt_callbacks(&log_);
  test_instantiate();
  test_null_component();
  test_wrong_state_me();
  test_wrong_state_cs();
  test_bad_arguments();
  test_logging();
  CHECK(atomic_load(&rt_allocs) == atomic_load(&rt_frees));
  CHECK(atomic_load(&rt_allocs) > 0);
  CHECK_DONE();
}
