/* test_rt_cs.c -- Co-Simulation (kf_rt_cs.c) against closed-form solutions, with the linear
 * oscillator of model_oscillator.c linked in.
 *
 * x' = v, v' = F - 2 zeta w v - w^2 x, w = w_pos (x > 0) or w_neg (x <= 0), x(0) = 1, v(0) = 0.
 */
#include <math.h>

#include "kf_model.h"
#include "kf_runtime_info.h"
#include "rt_test.h"

#define PI 3.14159265358979323846

enum { VR_X = 0, VR_V = 1, VR_DX = 2, VR_DV = 3, VR_WPOS = 4, VR_WNEG = 5, VR_ZETA = 6,
       VR_TNAN = 7, VR_F = 8, VR_YX = 9, VR_YV = 10 };

static rt_api api;
static rt_log log_;
static fmi2CallbackFunctions cb;

static fmi2Component start(double tol, const fmi2ValueReference* vr, const double* val,
                           size_t n) {
  fmi2Component c = rt_start(&api, fmi2CoSimulation, kf_guid, &cb, tol, 0.0, vr, val, n);
  CHECK(c != NULL);
  return c;
}

/* an instance with solver.method set before its experiment */
static fmi2Component start_solver(double tol, int solver) {
  fmi2Component c = api.Instantiate("cs", fmi2CoSimulation, kf_guid, "", &cb, 0, 0);
  CHECK(c != NULL);
  const fmi2ValueReference ivr = KF_IVR_SOLVER;
  CHECK(api.SetInteger(c, &ivr, 1, &solver) == fmi2OK);
  CHECK(api.SetupExperiment(c, tol > 0, tol, 0.0, fmi2False, 0.0) == fmi2OK);
  CHECK(api.EnterInitializationMode(c) == fmi2OK);
  CHECK(api.ExitInitializationMode(c) == fmi2OK);
  return c;
}

static void get_xv(fmi2Component c, double* x, double* v) {
  const fmi2ValueReference vr[2] = {VR_X, VR_V};
  double r[2] = {NAN, NAN};
  CHECK(api.GetReal(c, vr, 2, r) == fmi2OK);
  *x = r[0];
  *v = r[1];
}

/* undamped, constant force F, from (x0, v0) after tau seconds */
static void linear(double w, double F, double x0, double v0, double tau, double* x, double* v) {
  double xs = F / (w * w);
  *x = xs + (x0 - xs) * cos(w * tau) + v0 / w * sin(w * tau);
  *v = -(x0 - xs) * w * sin(w * tau) + v0 * cos(w * tau);
}

/* plain oscillator: max error over 10 s against cos/sin, with tolerance tol and solver */
static double run_undamped(double tol, int solver, double h) {
  const fmi2ValueReference vr[2] = {VR_WPOS, VR_WNEG};
  const double w[2] = {2.0, 2.0};
  fmi2Component c = fmi2Instantiate("cs", fmi2CoSimulation, kf_guid, "", &cb, 0, 0);
  CHECK(c != NULL);
  const fmi2ValueReference ivr = KF_IVR_SOLVER;
  CHECK(api.SetInteger(c, &ivr, 1, &solver) == fmi2OK);
  CHECK(api.SetupExperiment(c, tol > 0, tol, 0.0, fmi2False, 0.0) == fmi2OK);
  CHECK(api.SetReal(c, vr, 2, w) == fmi2OK);
  CHECK(api.EnterInitializationMode(c) == fmi2OK);
  CHECK(api.ExitInitializationMode(c) == fmi2OK);
  double err = 0.0, t = 0.0;
  int n = (int)(10.0 / h + 0.5);
  for (int i = 0; i < n; i++) {
    CHECK(api.DoStep(c, t, h, fmi2True) == fmi2OK);
    t = (i + 1) * h;
    double x, v;
    get_xv(c, &x, &v);
    err = fmax(err, fmax(fabs(x - cos(2.0 * t)), fabs(v + 2.0 * sin(2.0 * t)) / 2.0));
  }
  api.FreeInstance(c);
  return err;
}

static void test_accuracy(void) {
  double e_bdf = run_undamped(1e-10, 0, 0.01);
  double e_adams = run_undamped(1e-10, 1, 0.01);
  double e_default = run_undamped(0.0, 0, 0.01);
  printf("undamped 10 s: max error BDF(1e-10) %.2e, Adams(1e-10) %.2e, BDF(default) %.2e\n",
         e_bdf, e_adams, e_default);
  CHECK(e_bdf < 1e-7);
  CHECK(e_adams < 1e-7);
  CHECK(e_default < 1e-3);
  CHECK(e_default > e_bdf); /* the tolerance does act */
  /* long steps: CVODE takes many internal steps within one communication step */
  double e_long = run_undamped(1e-10, 0, 2.5);
  CHECK(e_long < 1e-7);

  /* damped: x = e^{-zeta w t} (cos wd t + zeta/sqrt(1-zeta^2) sin wd t) */
  const fmi2ValueReference vr[3] = {VR_WPOS, VR_WNEG, VR_ZETA};
  const double val[3] = {3.0, 3.0, 0.1};
  fmi2Component c = start(1e-10, vr, val, 3);
  double w = 3.0, z = 0.1, wd = w * sqrt(1 - z * z), err = 0.0, t = 0.0;
  for (int i = 0; i < 500; i++) {
    CHECK(api.DoStep(c, t, 0.02, fmi2True) == fmi2OK);
    t = (i + 1) * 0.02;
    double x, v;
    get_xv(c, &x, &v);
    double xa = exp(-z * w * t) * (cos(wd * t) + z / sqrt(1 - z * z) * sin(wd * t));
    err = fmax(err, fabs(x - xa));
  }
  printf("damped 10 s: max error %.2e\n", err);
  CHECK(err < 1e-7);
  api.FreeInstance(c);
}

/* the communication step size may change from step to step, down to tiny steps */
static void test_variable_steps(void) {
  fmi2Component c = start(1e-10, NULL, NULL, 0);
  const double hs[] = {0.001, 0.1, 0.37, 1e-9, 0.5, 1e-12, 0.05, 1.3, 0.0, 1e-20, 0.2};
  double t = 0.0, err = 0.0;
  for (size_t i = 0; i < sizeof hs / sizeof hs[0]; i++) {
    CHECK(api.DoStep(c, t, hs[i], fmi2True) == fmi2OK);
    t += hs[i];
    double x, v;
    get_xv(c, &x, &v);
    err = fmax(err, fabs(x - cos(2.0 * t)));
  }
  CHECK(err < 1e-7);
  /* the step must start where the last one ended */
  CHECK(api.DoStep(c, t + 0.1, 0.1, fmi2True) == fmi2Error);
  CHECK(api.DoStep(c, t, -0.1, fmi2True) == fmi2Error);
  CHECK(api.DoStep(c, t, NAN, fmi2True) == fmi2Error);
  CHECK(api.DoStep(c, t, 0.1, fmi2True) == fmi2OK);
  api.FreeInstance(c);
}

/* an input that changes at every step holds exactly over its step (zero-order hold): going on
 * without restarting CVODE once applied each value about half a step late */
static void test_input_every_step(void) {
  fmi2Component c = start(1e-10, NULL, NULL, 0);
  const fmi2ValueReference f = VR_F;
  double t = 0.0, xe = 1.0, ve = 0.0, err = 0.0;
  for (int k = 0; k < 300; k++) {
    /* positive forces keep x > 0, so the stiffness stays w_pos = 2 and no event intervenes */
    const double F = 4.0 + 3.0 * sin(0.37 * k);
    CHECK(api.SetReal(c, &f, 1, &F) == fmi2OK);
    CHECK(api.DoStep(c, t, 0.01, fmi2True) == fmi2OK);
    t += 0.01;
    linear(2.0, F, xe, ve, 0.01, &xe, &ve);
    double x, v;
    get_xv(c, &x, &v);
    err = fmax(err, fmax(fabs(x - xe), fabs(v - ve)));
  }
  printf("input at every step: max error %.2e against the exact zero-order-hold solution\n", err);
  CHECK(err < 1e-7);
  api.FreeInstance(c);
}

/* max error over 10 s of 50 ms steps against the exact zero-order-hold solution, with a new
 * input at every step (changing) or the same one throughout (held) */
static double zoh_error(int solver, double tol, int changing) {
  fmi2Component c = start_solver(tol, solver);
  const fmi2ValueReference f = VR_F;
  const double h = 0.05;
  double t = 0.0, xe = 1.0, ve = 0.0, err = 0.0;
  for (int k = 0; k < 200; k++) {
    const double F = changing ? 4.0 + 3.0 * sin(0.37 * k) : 7.0;
    CHECK(api.SetReal(c, &f, 1, &F) == fmi2OK);
    CHECK(api.DoStep(c, t, h, fmi2True) == fmi2OK);
    t += h;
    linear(2.0, F, xe, ve, h, &xe, &ve);
    double x, v;
    get_xv(c, &x, &v);
    err = fmax(err, fmax(fabs(x - xe), fabs(v - ve)));
  }
  api.FreeInstance(c);
  return err;
}

/* the error with an input that changes at every step follows the tolerance: it falls as the
 * tolerance tightens and stays within 10x of the error with the input held still (a CVODE
 * restarted at every step was first order in the step, whatever the tolerance) */
static void test_input_tolerance(void) {
  const double tols[4] = {1e-4, 1e-6, 1e-8, 1e-10};
  const int solvers[3] = {KF_SOLVER_AUTO, KF_SOLVER_ERK, KF_SOLVER_DIRK};
  const char* names[3] = {"auto", "explicit RK", "implicit RK"};
  for (int s = 0; s < 3; s++) {
    double prev = INFINITY;
    for (int i = 0; i < 4; i++) {
      double changing = zoh_error(solvers[s], tols[i], 1);
      double held = zoh_error(solvers[s], tols[i], 0);
      printf("%-11s rtol %.0e: max error %.2e with a new input every step, %.2e held\n",
             names[s], tols[i], changing, held);
      CHECK(changing < prev);
      CHECK(changing <= 10.0 * held);
      CHECK(changing <= 100.0 * tols[i]);
      prev = changing;
    }
  }
}

/* F(t) = a + b t + c t^2 given to the FMU as its value and first two derivatives at every
 * communication point: the FMU integrates the polynomial (exact solution below), where the
 * zero-order hold of the same values is off by O(b h); the output derivatives are the
 * model's (x' = v, v' = F - w^2 x, w = 2) at the instance's states */
static void test_input_derivatives(void) {
  const double a = 4.0, b = 0.8, cc = -0.05, w = 2.0, h = 0.05;
  const fmi2ValueReference f[2] = {VR_F, VR_F}, yv[2] = {VR_YX, VR_YV};
  const fmi2Integer orders[2] = {1, 2}, ones[2] = {1, 1};
  double err_poly = 0.0, err_zoh = 0.0, err_dy = 0.0;
  for (int poly = 0; poly < 2; poly++) {
    fmi2Component c = start(1e-9, NULL, NULL, 0);
    double t = 0.0;
    for (int k = 0; k < 100; k++) {
      const double F = a + b * t + cc * t * t, d[2] = {b + 2.0 * cc * t, 2.0 * cc};
      CHECK(api.SetReal(c, f, 1, &F) == fmi2OK);
      if (poly) CHECK(api.SetRealInputDerivatives(c, f, 2, orders, d) == fmi2OK);
      CHECK(api.DoStep(c, t, h, fmi2True) == fmi2OK);
      t += h;
      /* x = xp + A cos wt + B sin wt, xp = (F - F''/w^2) / w^2, x(0) = 1, v(0) = 0 */
      const double w2 = w * w, xp0 = (a - 2.0 * cc / w2) / w2, A = 1.0 - xp0, B = -b / w2 / w;
      const double xe = (a + b * t + cc * t * t - 2.0 * cc / w2) / w2 + A * cos(w * t) +
                        B * sin(w * t);
      double xs, vs;
      get_xv(c, &xs, &vs);
      if (poly) {
        err_poly = fmax(err_poly, fabs(xs - xe));
        /* dy/dt at the step's end, the input's polynomial there included */
        double dy[2] = {NAN, NAN};
        CHECK(api.GetRealOutputDerivatives(c, yv, 2, ones, dy) == fmi2OK);
        const double Ft = a + b * (t - h) + cc * (t - h) * (t - h) + d[0] * h + 0.5 * d[1] * h * h;
        err_dy = fmax(err_dy, fmax(fabs(dy[0] - vs), fabs(dy[1] - (Ft - w2 * xs))));
      } else {
        err_zoh = fmax(err_zoh, fabs(xs - xe));
      }
    }
    api.FreeInstance(c);
  }
  printf("input polynomial over each step: max error %.2e with derivatives, %.2e held; output "
         "derivatives off by %.2e\n", err_poly, err_zoh, err_dy);
  CHECK(err_poly < 1e-7);
  CHECK(err_zoh > 100.0 * err_poly);
  CHECK(err_dy < 1e-9);
}

/* inputs and parameters set between steps act from the step they are set before */
static void test_inputs_and_parameters(void) {
  fmi2Component c = start(1e-10, NULL, NULL, 0);
  double t = 0.0, xe = 1.0, ve = 0.0, err = 0.0;
  const fmi2ValueReference f = VR_F, wp[2] = {VR_WPOS, VR_WNEG};
  const double forces[4] = {0.0, 3.0, -1.0, 0.5};
  for (int seg = 0; seg < 4; seg++) {
    /* F shifts the rest point to F/w^2 = 0.75 etc.; x stays positive so w = w_pos */
    CHECK(api.SetReal(c, &f, 1, &forces[seg]) == fmi2OK);
    double x0 = xe, v0 = ve;
    for (int i = 0; i < 50; i++) {
      CHECK(api.DoStep(c, t, 0.01, fmi2True) == fmi2OK);
      t += 0.01;
    }
    linear(2.0, forces[seg], x0, v0, 0.5, &xe, &ve);
    double x, v;
    get_xv(c, &x, &v);
    err = fmax(err, fmax(fabs(x - xe), fabs(v - ve)));
    xe = x;
    ve = v;
  }
  CHECK(err < 1e-7);
  /* a new stiffness (tunable parameter) between steps */
  const double w5[2] = {5.0, 5.0};
  CHECK(api.SetReal(c, wp, 2, w5) == fmi2OK);
  double x0 = xe, v0 = ve;
  for (int i = 0; i < 30; i++) {
    CHECK(api.DoStep(c, t, 0.01, fmi2True) == fmi2OK);
    t += 0.01;
  }
  linear(5.0, 0.5, x0, v0, 0.3, &xe, &ve);
  double x, v;
  get_xv(c, &x, &v);
  CHECK_NEAR(x, xe, 1e-7);
  CHECK_NEAR(v, ve, 1e-6);
  /* invalid parameters are refused when the model is next evaluated */
  const double bad[2] = {-1.0, 5.0};
  CHECK(api.SetReal(c, wp, 2, bad) == fmi2OK);
  CHECK(api.DoStep(c, t, 0.01, fmi2True) == fmi2Error);
  CHECK(rt_log_has(&log_, "parameters are invalid"));
  CHECK(api.SetReal(c, wp, 2, w5) == fmi2OK);
  CHECK(api.DoStep(c, t, 0.01, fmi2True) == fmi2OK);
  api.FreeInstance(c);
}

/* t_k of the bilinear oscillator: quarter period on the positive side, then halves */
static double crossing(int k, double wp, double wn) {
  double t = PI / (2.0 * wp);
  for (int i = 1; i < k; i++) t += (i % 2) ? PI / wn : PI / wp;
  return t;
}

static double bilinear_x(double t, double wp, double wn) {
  double t1 = crossing(1, wp, wn);
  if (t <= t1) return cos(wp * t);
  double period = PI / wp + PI / wn;
  double s = fmod(t - t1, period);
  if (s < PI / wn) return -(wp / wn) * sin(wn * s);
  return sin(wp * (s - PI / wn));
}

/* a state event inside a communication step is located where the closed form puts it */
static void test_events(void) {
  const double wp = 2.0, wn = 0.7;
  const fmi2ValueReference vr[2] = {VR_WPOS, VR_WNEG};
  const double val[2] = {wp, wn};
  fmi2Component c = start(1e-10, vr, val, 2);
  const fmi2String cats[1] = {"logEvents"};
  CHECK(api.SetDebugLogging(c, fmi2True, 1, cats) == fmi2OK);
  rt_log_clear(&log_);
  double t = 0.0, err = 0.0;
  for (int i = 0; i < 40; i++) {
    CHECK(api.DoStep(c, t, 0.25, fmi2True) == fmi2OK);
    t = (i + 1) * 0.25;
    double x, v;
    get_xv(c, &x, &v);
    err = fmax(err, fabs(x - bilinear_x(t, wp, wn)));
  }
  printf("bilinear 10 s: max state error %.2e\n", err);
  CHECK(err < 1e-7);
  /* the logged event times against t_k */
  int k = 0;
  double terr = 0.0;
  for (const char* s = log_.text; (s = strstr(s, "state event at t = ")) != NULL; k++) {
    s += strlen("state event at t = ");
    char* end;
    double te = strtod(s, &end);
    terr = fmax(terr, fabs(te - crossing(k + 1, wp, wn)));
    /* first down through zero, then up, ... */
    const char* dir = (k % 2) ? ": indicator 0 rising\n" : ": indicator 0 falling\n";
    CHECK(strncmp(end, dir, strlen(dir)) == 0);
  }
  int expect = 0;
  while (crossing(expect + 1, wp, wn) < 10.0) expect++;
  printf("events: %d found, %d expected, max time error %.2e\n", k, expect, terr);
  CHECK(k == expect);
  CHECK(terr < 1e-8);
  api.FreeInstance(c);
}

/* CVODE restarts only when something changed: counted through the logAll trace (CVODE for
 * every step: solver.method BDF) */
static void test_reinit_policy(void) {
  fmi2Component c = start_solver(1e-8, KF_SOLVER_BDF);
  const fmi2String cats[1] = {"logAll"};
  CHECK(api.SetDebugLogging(c, fmi2True, 1, cats) == fmi2OK);
  rt_log_clear(&log_);
  const fmi2ValueReference f = VR_F, wp = VR_WPOS, ms = KF_VR_MAX_STEP;
  double t = 0.0, zero = 0.0, one = 1.0, w = 2.0, hmax = 0.001;
  for (int i = 0; i < 100; i++, t += 0.001) CHECK(api.DoStep(c, t, 0.001, fmi2True) == fmi2OK);
  CHECK(rt_log_count(&log_, "CVODE (BDF) started") == 1);
  CHECK(rt_log_count(&log_, "CVodeReInit") == 0);
  /* the same values again: no restart */
  for (int i = 0; i < 10; i++, t += 0.001) {
    CHECK(api.SetReal(c, &f, 1, &zero) == fmi2OK);
    CHECK(api.SetReal(c, &wp, 1, &w) == fmi2OK);
    CHECK(api.DoStep(c, t, 0.001, fmi2True) == fmi2OK);
  }
  CHECK(rt_log_count(&log_, "CVodeReInit") == 0);
  /* a new input value, a new parameter value, a saved state: one restart each */
  CHECK(api.SetReal(c, &f, 1, &one) == fmi2OK);
  CHECK(api.DoStep(c, t, 0.001, fmi2True) == fmi2OK);
  t += 0.001;
  CHECK(rt_log_count(&log_, "CVodeReInit") == 1);
  w = 2.5;
  CHECK(api.SetReal(c, &wp, 1, &w) == fmi2OK);
  CHECK(api.DoStep(c, t, 0.001, fmi2True) == fmi2OK);
  t += 0.001;
  CHECK(rt_log_count(&log_, "CVodeReInit") == 2);
  fmi2FMUstate s = NULL;
  CHECK(api.GetFMUstate(c, &s) == fmi2OK);
  CHECK(api.DoStep(c, t, 0.001, fmi2True) == fmi2OK);
  t += 0.001;
  CHECK(rt_log_count(&log_, "CVodeReInit") == 3);
  CHECK(api.SetFMUstate(c, s) == fmi2OK);
  t -= 0.001;
  CHECK(api.DoStep(c, t, 0.001, fmi2True) == fmi2OK);
  t += 0.001;
  CHECK(rt_log_count(&log_, "CVodeReInit") == 4);
  CHECK(api.FreeFMUstate(c, &s) == fmi2OK);
  /* the largest internal step: one restart, then CVODE takes at least 1/hmax steps; a force
   * that keeps x > 0 keeps events out of the way */
  const double ften = 10.0;
  CHECK(api.SetReal(c, &f, 1, &ften) == fmi2OK);
  for (int i = 0; i < 3; i++, t += 0.001) CHECK(api.DoStep(c, t, 0.001, fmi2True) == fmi2OK);
  rt_log_clear(&log_);
  CHECK(api.DoStep(c, t, 1.0, fmi2True) == fmi2OK);
  t += 1.0;
  const char* s1 = strstr(log_.text, "nst = ");
  long nst_free = s1 ? strtol(s1 + 6, NULL, 10) : -1;
  CHECK(api.SetReal(c, &ms, 1, &hmax) == fmi2OK);
  rt_log_clear(&log_);
  CHECK(api.DoStep(c, t, 1.0, fmi2True) == fmi2OK);
  t += 1.0;
  const char* s2 = strstr(log_.text, "nst = ");
  long nst_total = s2 ? strtol(s2 + 6, NULL, 10) : -1;
  printf("1 s step: %ld internal steps free, %ld with maxStep = 1 ms\n", nst_free, nst_total);
  CHECK(rt_log_count(&log_, "CVodeReInit") == 1);
  CHECK(nst_free > 0 && nst_free < 1000);
  CHECK(nst_total >= 1000);
  double bad = -1.0;
  CHECK(api.SetReal(c, &ms, 1, &bad) == fmi2Error);
  api.FreeInstance(c);
}

/* NaN derivatives in the middle of a step: fmi2Discard, the last good time, no NaN out */
static void test_nonfinite(void) {
  const fmi2ValueReference tn = VR_TNAN;
  const double t_nan = 0.55;
  fmi2Component c = start(1e-8, &tn, &t_nan, 1);
  double t = 0.0;
  for (int i = 0; i < 5; i++) {
    CHECK(api.DoStep(c, t, 0.1, fmi2True) == fmi2OK);
    t = (i + 1) * 0.1;
  }
  double xb, vb;
  get_xv(c, &xb, &vb);
  rt_log_clear(&log_);
  CHECK(api.DoStep(c, t, 0.1, fmi2True) == fmi2Discard);
  CHECK(rt_log_has(&log_, "not finite"));
  CHECK(rt_log_has(&log_, "CV_"));
  double tl = -1.0;
  CHECK(api.GetRealStatus(c, fmi2LastSuccessfulTime, &tl) == fmi2OK);
  printf("NaN past t = 0.55: fmi2Discard, lastSuccessfulTime %.17g\n", tl);
  CHECK(tl >= 0.5 && tl <= t_nan + 1e-12);
  double x, v;
  get_xv(c, &x, &v);
  CHECK(isfinite(x) && isfinite(v));
  CHECK_NEAR(x, cos(2.0 * tl), 1e-6);
  /* the whole step is discarded: the states are those of its start, bit for bit */
  CHECK(tl == t);
  CHECK(x == xb && v == vb);
  fmi2Status st = fmi2OK;
  CHECK(api.GetStatus(c, fmi2DoStepStatus, &st) == fmi2OK && st == fmi2Discard);
  fmi2Boolean term = fmi2True;
  CHECK(api.GetBooleanStatus(c, fmi2Terminated, &term) == fmi2OK && term == fmi2False);
  /* Step Failed: no more steps, but values, terminate */
  CHECK(api.DoStep(c, tl, 0.1, fmi2True) == fmi2Error);
  CHECK(api.Terminate(c) == fmi2OK);
  api.FreeInstance(c);

  /* NaN from the start: the first step is discarded at its start */
  const double t0 = -1.0;
  c = start(1e-8, &tn, &t0, 1);
  CHECK(api.DoStep(c, 0.0, 0.1, fmi2True) == fmi2Discard);
  CHECK(api.GetRealStatus(c, fmi2LastSuccessfulTime, &tl) == fmi2OK && tl == 0.0);
  get_xv(c, &x, &v);
  CHECK(x == 1.0 && v == 0.0);
  const fmi2ValueReference dv = VR_DV;
  double d = 0.0;
  CHECK(api.GetReal(c, &dv, 1, &d) == fmi2Error); /* NaN is never handed out */
  CHECK(d == 0.0);
  api.FreeInstance(c);
}

/* the status functions and the Co-Simulation functions the runtime does not support */
static void test_status(void) {
  fmi2Component c = start(0.0, NULL, NULL, 0);
  fmi2Status st = fmi2Fatal;
  CHECK(api.GetStatus(c, fmi2DoStepStatus, &st) == fmi2Discard); /* no step yet */
  CHECK(api.DoStep(c, 0.0, 0.1, fmi2True) == fmi2OK);
  CHECK(api.GetStatus(c, fmi2DoStepStatus, &st) == fmi2OK && st == fmi2OK);
  CHECK(api.GetStatus(c, fmi2PendingStatus, &st) == fmi2Discard);
  double r = 0.0;
  CHECK(api.GetRealStatus(c, fmi2LastSuccessfulTime, &r) == fmi2OK && r == 0.1);
  CHECK(api.GetRealStatus(c, fmi2DoStepStatus, &r) == fmi2Discard);
  fmi2Integer i = 0;
  CHECK(api.GetIntegerStatus(c, fmi2DoStepStatus, &i) == fmi2Discard);
  fmi2String s = NULL;
  CHECK(api.GetStringStatus(c, fmi2PendingStatus, &s) == fmi2Discard);
  CHECK(s != NULL && s[0] == 0);
  CHECK(api.GetRealStatus(c, fmi2LastSuccessfulTime, NULL) == fmi2Error);
  /* synchronous: nothing to cancel */
  CHECK(api.CancelStep(c) == fmi2Error);
  CHECK(rt_log_has(&log_, "synchronous"));
  /* input and output derivatives: orders 1 and 2 in, order 1 out (test_input_derivatives) */
  const fmi2ValueReference f = VR_F, y = VR_YX, x = VR_X;
  const fmi2Integer three = 3, one_ = 1;
  const double one = 1.0;
  CHECK(api.SetRealInputDerivatives(c, &f, 1, &three, &one) == fmi2Error);
  CHECK(api.SetRealInputDerivatives(c, &x, 1, &one_, &one) == fmi2Error);
  CHECK(api.GetRealOutputDerivatives(c, &y, 1, &three, &r) == fmi2Error);
  CHECK(api.GetRealOutputDerivatives(c, &x, 1, &one_, &r) == fmi2Error);
  CHECK(api.DoStep(c, 0.1, 0.1, fmi2True) == fmi2OK);
  CHECK(api.Terminate(c) == fmi2OK);
  CHECK(api.GetRealStatus(c, fmi2LastSuccessfulTime, &r) == fmi2OK && fabs(r - 0.2) < 1e-15);
  CHECK(api.DoStep(c, 0.2, 0.1, fmi2True) == fmi2Error);
  api.FreeInstance(c);

  /* a step past the experiment's stop time */
  c = fmi2Instantiate("cs", fmi2CoSimulation, kf_guid, "", &cb, 0, 0);
  CHECK(api.SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, 1.0) == fmi2OK);
  CHECK(api.EnterInitializationMode(c) == fmi2OK);
  CHECK(api.ExitInitializationMode(c) == fmi2OK);
  CHECK(api.DoStep(c, 0.0, 1.0, fmi2True) == fmi2OK);
  CHECK(api.DoStep(c, 1.0, 0.1, fmi2True) == fmi2Error);
  CHECK(rt_log_has(&log_, "stopTime"));
  api.FreeInstance(c);
}

/* x'' + 2 zeta w x' + w^2 x = F from (x0, v0) over tau, overdamped (zeta > 1) */
static void overdamped(double w, double zeta, double F, double x0, double v0, double tau,
                       double* x, double* v) {
  const double xs = F / (w * w), y0 = x0 - xs, d = w * sqrt(zeta * zeta - 1.0);
  const double r1 = -zeta * w + d, r2 = -zeta * w - d;
  const double a = (v0 - r2 * y0) / (r1 - r2), b = y0 - a;
  *x = xs + a * exp(r1 * tau) + b * exp(r2 * tau);
  *v = r1 * a * exp(r1 * tau) + r2 * b * exp(r2 * tau);
}

/* solver auto, new input at every step, against the exact zero-order-hold solution: returns
 * the largest error; the log holds the runtime's stiffness verdicts */
static double forced_run(int solver, double w, double zeta, double tol, double h, double hmax,
                         int n, int log_all, int st[3]);

/* solver auto, n steps of h with logAll on: every step fmi2OK; the largest error */
static double stiff_run(double w, double zeta, double tol, double h, int n) {
  int st[3];
  const double err = forced_run(KF_SOLVER_AUTO, w, zeta, tol, h, 0.0, n, 1, st);
  CHECK(st[0] == n);
  return err;
}

/* solver auto's stiffness test: many explicit steps in one communication step are stiffness
 * only when the steps sit at the explicit method's stability bound (h |lambda| ~ 1 and more);
 * a tight tolerance on a slow model stays explicit */
static void test_stiffness_detection(void) {
  /* slow oscillator (|lambda| = 2), 0.5 s steps at rtol 1e-10: hundreds of accurate steps */
  double e = stiff_run(2.0, 0.0, 1e-10, 0.5, 20);
  printf("auto, slow model, rtol 1e-10: error %.2e; verdict: %s\n", e,
         rt_log_has(&log_, "bounded by accuracy") ? "accuracy" : "?");
  CHECK(rt_log_has(&log_, "bounded by accuracy"));
  CHECK(!rt_log_has(&log_, "bounded by stability"));
  CHECK(e < 1e-7);
  /* a stiff decaying mode (w = 1000, zeta = 50: eigenvalues -1e5 and -10), rtol 1e-6: the
   * explicit steps are held at h ~ 2e-5 by stability, the implicit method takes over */
  e = stiff_run(1000.0, 50.0, 1e-6, 0.05, 20);
  printf("auto, stiff model, rtol 1e-6: error %.2e; verdict: %s\n", e,
         rt_log_has(&log_, "bounded by stability") ? "stiff" : "?");
  CHECK(rt_log_has(&log_, "bounded by stability"));
  CHECK(rt_log_count(&log_, "bounded by stability") == 1);
  CHECK(e < 1e-4);
}

/* n steps of h with solver.method `solver` (and solver.maxStep `hmax` when positive; the
 * logAll category on with log_all), forces that keep x > 0 (no event); the steps' statuses
 * counted in st[fmi2OK .. fmi2Discard] (a failed step ends the run); the largest error
 * against the exact solution of the steps that passed */
static double forced_run(int solver, double w, double zeta, double tol, double h, double hmax,
                         int n, int log_all, int st[3]) {
  fmi2Component c = api.Instantiate("cs", fmi2CoSimulation, kf_guid, "", &cb, 0, 0);
  CHECK(c != NULL);
  const fmi2ValueReference ivr = KF_IVR_SOLVER, pv[3] = {VR_WPOS, VR_WNEG, VR_ZETA};
  const fmi2ValueReference ms = KF_VR_MAX_STEP, f = VR_F;
  const double pval[3] = {w, w, zeta};
  CHECK(api.SetInteger(c, &ivr, 1, &solver) == fmi2OK);
  CHECK(api.SetReal(c, pv, 3, pval) == fmi2OK);
  if (hmax > 0.0) CHECK(api.SetReal(c, &ms, 1, &hmax) == fmi2OK);
  CHECK(api.SetupExperiment(c, fmi2True, tol, 0.0, fmi2False, 0.0) == fmi2OK);
  CHECK(api.EnterInitializationMode(c) == fmi2OK);
  CHECK(api.ExitInitializationMode(c) == fmi2OK);
  const fmi2String cats[1] = {"logAll"};
  if (log_all) CHECK(api.SetDebugLogging(c, fmi2True, 1, cats) == fmi2OK);
  rt_log_clear(&log_);
  st[0] = st[1] = st[2] = 0;
  double t = 0.0, xe = 1.0, ve = 0.0, err = 0.0;
  for (int k = 0; k < n; k++, t += h) {
    const double F = w * w * (2.0 + sin(0.37 * k));
    CHECK(api.SetReal(c, &f, 1, &F) == fmi2OK);
    const fmi2Status s = api.DoStep(c, t, h, fmi2True);
    CHECK(s <= fmi2Discard);
    st[s <= fmi2Discard ? s : 2]++;
    if (s > fmi2Warning) break;
    if (zeta > 1.0) overdamped(w, zeta, F, xe, ve, h, &xe, &ve);
    else linear(w, F, xe, ve, h, &xe, &ve);
    double x, v;
    get_xv(c, &x, &v);
    err = fmax(err, fmax(fabs(x - xe), fabs(v - ve) / w));
  }
  api.FreeInstance(c);
  return err;
}

/* forced solvers on a model they do not suit (kf_rt_cs.c, adams_check, stiff_check,
 * rk4_integrate): Adams switches to BDF with a warning, the explicit Runge-Kutta method keeps
 * its (accurate) steps and warns, RK4 beyond its stability bound returns fmi2Discard; on the
 * slow model none of them says anything */
static void test_forced_solvers(void) {
  int st[3];
  /* the stiff decaying mode of test_stiffness_detection (eigenvalues -1e5 and -10) */
  double e = forced_run(KF_SOLVER_ADAMS, 1000.0, 50.0, 1e-6, 0.05, 0.0, 20, 0, st);
  printf("Adams, stiff model: error %.2e, %d OK, %d warning\n", e, st[0], st[1]);
  CHECK(rt_log_count(&log_, "stiff for Adams") == 1 && st[1] == 1 && st[0] == 19);
  CHECK(rt_log_has(&log_, "BDF takes this step again"));
  CHECK(e < 1e-4);
  e = forced_run(KF_SOLVER_ADAMS, 2.0, 0.0, 1e-10, 0.5, 0.0, 20, 0, st);
  CHECK(!rt_log_has(&log_, "stiff for") && st[0] == 20 && e < 1e-7);
  e = forced_run(KF_SOLVER_ERK, 1000.0, 50.0, 1e-6, 0.05, 0.0, 20, 0, st);
  printf("ERK, stiff model: error %.2e, %d OK, %d warning\n", e, st[0], st[1]);
  CHECK(rt_log_count(&log_, "stiff for the explicit Runge-Kutta method") == 1 && st[1] == 1 &&
        st[0] == 19);
  CHECK(e < 1e-4);
  e = forced_run(KF_SOLVER_ERK, 2.0, 0.0, 1e-10, 0.5, 0.0, 20, 0, st);
  CHECK(!rt_log_has(&log_, "stiff for") && st[0] == 20 && e < 1e-7);
  /* RK4: w = 2 at h = 0.05 (h |lambda| = 0.1): fourth order, no error control (40 steps of
   * local error (h w)^5 / 120 on x ~ 3: about 1e-5) */
  e = forced_run(KF_SOLVER_RK4, 2.0, 0.0, 1e-6, 0.05, 0.0, 40, 0, st);
  printf("RK4, h |lambda| = 0.1: error %.2e\n", e);
  CHECK(st[0] == 40 && e < 1e-5 && !rt_log_has(&log_, "stability bound"));
  /* halving the step divides the error by about 2^4 */
  const double e2 = forced_run(KF_SOLVER_RK4, 2.0, 0.0, 1e-6, 0.05, 0.025, 40, 0, st);
  printf("RK4, maxStep h/2: error %.2e (ratio %.1f)\n", e2, e / e2);
  CHECK(st[0] == 40 && e / e2 > 12.0 && e / e2 < 20.0);
  /* w = 60 at h = 0.05: h |lambda| = 3 > 2.78, a growth of 1.5 per step that stays finite
   * for hundreds of steps: the first step is refused, the states left where they were */
  e = forced_run(KF_SOLVER_RK4, 60.0, 0.0, 1e-6, 0.05, 0.0, 10, 0, st);
  CHECK(st[2] == 1 && st[0] == 0 && rt_log_has(&log_, "beyond its stability bound"));
  CHECK(rt_log_has(&log_, "h |lambda| = 3 >"));
  /* the same with solver.maxStep 0.01 (h |lambda| = 0.6): stable */
  e = forced_run(KF_SOLVER_RK4, 60.0, 0.0, 1e-6, 0.05, 0.01, 10, 0, st);
  CHECK(st[0] == 10 && !rt_log_has(&log_, "stability bound"));
}

/* the switch from Adams to BDF is part of the FMU state: restored into an instance that has
 * not switched, the steps go on with BDF, without a new check and warning */
static void test_adams_switch_in_state(void) {
  const fmi2ValueReference ivr = KF_IVR_SOLVER, pv[3] = {VR_WPOS, VR_WNEG, VR_ZETA}, f = VR_F;
  const fmi2Integer adams = KF_SOLVER_ADAMS;
  const double pval[3] = {1000.0, 1000.0, 50.0}, F = 2e6;
  fmi2Component c[2];
  for (int i = 0; i < 2; i++) {
    c[i] = api.Instantiate("cs", fmi2CoSimulation, kf_guid, "", &cb, 0, 0);
    CHECK(c[i] != NULL);
    CHECK(api.SetInteger(c[i], &ivr, 1, &adams) == fmi2OK);
    CHECK(api.SetReal(c[i], pv, 3, pval) == fmi2OK);
    CHECK(api.SetupExperiment(c[i], fmi2True, 1e-6, 0.0, fmi2False, 0.0) == fmi2OK);
    CHECK(api.EnterInitializationMode(c[i]) == fmi2OK);
    CHECK(api.ExitInitializationMode(c[i]) == fmi2OK);
    CHECK(api.SetReal(c[i], &f, 1, &F) == fmi2OK);
  }
  rt_log_clear(&log_);
  CHECK(api.DoStep(c[0], 0.0, 0.05, fmi2True) == fmi2Warning);
  CHECK(rt_log_count(&log_, "stiff for Adams") == 1);
  fmi2FMUstate s = NULL;
  CHECK(api.GetFMUstate(c[0], &s) == fmi2OK);
  CHECK(api.SetFMUstate(c[1], s) == fmi2OK);
  CHECK(api.DoStep(c[1], 0.05, 0.05, fmi2True) == fmi2OK);
  CHECK(api.DoStep(c[0], 0.05, 0.05, fmi2True) == fmi2OK);
  CHECK(rt_log_count(&log_, "stiff for Adams") == 1);
  double x[2][2];
  for (int i = 0; i < 2; i++) get_xv(c[i], &x[i][0], &x[i][1]);
  CHECK(x[0][0] == x[1][0] && x[0][1] == x[1][1]);
  CHECK(api.FreeFMUstate(c[0], &s) == fmi2OK);
  for (int i = 0; i < 2; i++) api.FreeInstance(c[i]);
}

/* the explicit method's order rises while its communication steps keep needing several internal
 * steps (long steps: 0.5 s against a period of pi s), one order at a time up to 5, each kept
 * because it cost fewer derivative evaluations than the one before; with short steps (1 ms) it
 * keeps its first order */
static void test_order_choice(void) {
  double e = stiff_run(2.0, 0.0, 1e-7, 0.5, 60);
  printf("auto, 0.5 s steps, rtol 1e-7: error %.2e, %d trials, %d kept\n", e,
         rt_log_count(&log_, "trying order"), rt_log_count(&log_, "kept ("));
  CHECK(rt_log_has(&log_, "of order 2 took"));
  CHECK(rt_log_has(&log_, "trying order 3"));
  CHECK(rt_log_has(&log_, "trying order 5"));
  CHECK(rt_log_count(&log_, "trying order") == 3);
  CHECK(rt_log_count(&log_, "kept (") == 3);
  CHECK(!rt_log_has(&log_, "back to order"));
  CHECK(e < 1e-5);
  e = stiff_run(2.0, 0.0, 1e-6, 0.001, 300);
  printf("auto, 1 ms steps, rtol 1e-6: error %.2e, %d trials\n", e,
         rt_log_count(&log_, "trying order"));
  /* order 2 is cheapest here: a trial of order 3 (where order 2 looked busy) goes back */
  CHECK(rt_log_count(&log_, "trying order") <= 1);
  CHECK(rt_log_count(&log_, "trying order") == rt_log_count(&log_, "back to order 2"));
  CHECK(!rt_log_has(&log_, "kept ("));
  CHECK(e < 1e-6);
  /* 0.2 s steps at rtol 1e-4: order 3 pays and is kept, order 4 costs more and goes back, and no
   * trial follows within the hold */
  e = stiff_run(2.0, 0.0, 1e-4, 0.2, 200);
  printf("auto, 0.2 s steps, rtol 1e-4: error %.2e, %d trials, %d kept, %d back\n", e,
         rt_log_count(&log_, "trying order"), rt_log_count(&log_, "kept ("),
         rt_log_count(&log_, "back to order"));
  CHECK(rt_log_has(&log_, "trying order 3"));
  CHECK(rt_log_has(&log_, "order 3 kept ("));
  CHECK(rt_log_has(&log_, "trying order 4"));
  CHECK(rt_log_has(&log_, "back to order 3"));
  CHECK(rt_log_count(&log_, "trying order") == 2);
  /* 40 s of an undamped oscillator at rtol 1e-4: the phase error accumulates (4e-2 measured on
   * an amplitude of about 3); this only says no order change broke the run */
  CHECK(e < 0.1);
}

int main(void) {
  api = rt_api_linked();
  cb = rt_callbacks(&log_);
  test_accuracy();
  test_variable_steps();
  test_inputs_and_parameters();
  test_input_every_step();
  test_input_tolerance();
  test_input_derivatives();
  test_stiffness_detection();
  test_forced_solvers();
  test_adams_switch_in_state();
  test_order_choice();
  if (kf_nz > 0) test_events();
  test_reinit_policy();
  test_nonfinite();
  test_status();
  CHECK(atomic_load(&rt_allocs) == atomic_load(&rt_frees));
  CHECK_DONE();
}
