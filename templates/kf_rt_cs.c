/* kf_rt_cs.c -- Co-Simulation: fmi2DoStep integrates the model with CVODE.
 *
 * CVODE's memory lives across steps and is restarted (CVodeReInit) only when its history no
 * longer describes the model: after fmi2Set* changed a state, parameter or input (a value with
 * the same bits changes nothing) or the largest step, after a state event, after
 * fmi2GetFMUstate/fmi2SetFMUstate (so a restored run repeats the original bit for bit), after a
 * failed step and after fmi2Reset. Every other step just moves the stop time and calls CVode,
 * keeping CVODE's order and step size. Each step ends exactly at its end time
 * (CVodeSetStopTime), so the inputs the importer sets between steps act from where they belong;
 * or, built with KF_CS_STEP_PAST=1, CVODE may step past it and interpolates back (below).
 * A step that fails is discarded whole: the states go back to their copy from its start. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <arkode/arkode_arkstep.h>
#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include "kf_rt.h"

#define CS (KF_ONLY_CS)

/* internal steps per CVode call before it returns CV_TOO_MUCH_WORK; the step goes on while
 * that return still made progress, up to KF_MAX_STEPS_PER_DOSTEP in all */
#define KF_CV_MXSTEP 5000
/* how a step ends.
 * 0: exactly at its end time, CVODE's stop time; CVODE's steps never cross a communication
 *    point, so its largest step is in effect the communication step.
 * 1 (default): while the importer leaves the model alone, CVODE integrates towards the step's
 *    end without a stop time (the experiment's stopTime aside), may step past it and returns
 *    y(end) by interpolation; the next step carries on from CVODE's own time, keeping its step
 *    size and order. Root finding reports an event past the end in the step that reaches it.
 *    After CVODE was (re)started -- something was set, an event, an FMU state -- the next two
 *    steps end exactly at their end time as in 0: inputs that change at every communication
 *    point then cost no work thrown away past the point. The accuracy is the tolerance's, as in
 *    a Model Exchange integration (0 over-resolves: its steps never exceed the communication
 *    step); solver.maxStep = the communication step gives back the accuracy of 0. */
#ifndef KF_CS_STEP_PAST
#define KF_CS_STEP_PAST 1
#endif
/* state events handled within one communication step before the step is given up (chatter) */
#define KF_MAX_EVENTS_PER_STEP 10000
#define KF_STR_(x) #x
#define KF_STR(x) KF_STR_(x)

/* ---- CVODE callbacks ------------------------------------------------------------------- */

/* a non-finite derivative is a recoverable failure: CVODE retries with a smaller step and,
 * should that keep failing, the step ends with fmi2Discard */
static int cv_rhs(realtype t, N_Vector y, N_Vector ydot, void* user_data) {
  kf_inst* m = (kf_inst*)user_data;
  double* f = NV_DATA_S(ydot);
  kf_derivatives(t, NV_DATA_S(y), m->p, m->c, kfrt_inputs(m, t), f);
  for (int i = 0; i < kf_nx; i++) {
    if (!isfinite(f[i])) {
      m->cv_failed_rhs = 1;
      m->cv_failed_t = t;
      m->cv_failed_i = i;
      return 1;
    }
  }
  return 0;
}

static int cv_root(realtype t, N_Vector y, realtype* gout, void* user_data) {
  kf_inst* m = (kf_inst*)user_data;
  kf_event_indicators(t, NV_DATA_S(y), m->p, m->c, kfrt_inputs(m, t), gout);
  return kfrt_all_finite(gout, kf_nz, NULL) ? 0 : 1;
}

static int cv_jac(realtype t, N_Vector y, N_Vector fy, SUNMatrix J, void* user_data,
                  N_Vector tmp1, N_Vector tmp2, N_Vector tmp3) {
  (void)fy;
  (void)tmp1;
  (void)tmp2;
  (void)tmp3;
  kf_inst* m = (kf_inst*)user_data;
  /* the dense matrix is column-major, as the model writes it */
  double* a = SM_DATA_D(J);
  const size_t bytes = sizeof(double) * (size_t)kf_nx * (size_t)kf_nx;
  /* right after a restart for new inputs the states have not moved: the last Jacobian serves
   * Newton's iteration (it affects its convergence, not the accuracy; should Newton fail, CVODE
   * asks again and gets a fresh one) */
  if (m->jac_reuse && m->jac_cached) {
    m->jac_reuse = 0;
    memcpy(a, m->jac_cache, bytes);
    return 0;
  }
  m->jac_reuse = 0;
  kf_jac_derivatives(t, NV_DATA_S(y), m->p, m->c, kfrt_inputs(m, t), a, m->dfdin);
  if (!kfrt_all_finite(a, kf_nx * kf_nx, NULL)) return 1;
  memcpy(m->jac_cache, a, bytes);
  m->jac_cached = 1;
  return 0;
}

static void cv_errors(int error_code, const char* module, const char* function, char* msg,
                      void* user_data) {
  kf_inst* m = (kf_inst*)user_data;
  if (error_code == CV_WARNING) {
    kfrt_log(m, fmi2Warning, KF_LOG_STATUS_WARNING, "%s %s: %s", module, function, msg);
  } else if (error_code == CV_TOO_MUCH_WORK) {
    /* (ARK_TOO_MUCH_WORK alike) the step goes on while the solver makes progress, within the
     * step budget (integrate, ark_integrate), and says so itself when it gives up: logged as
     * a Discard, this went to the importer beside a step that returned fmi2OK */
    if (kfrt_log_on(m, KF_LOG_ALL))
      kfrt_log(m, fmi2OK, KF_LOG_ALL, "%s %s (%d): %s", module, function, error_code, msg);
  } else {
    fmi2Status st = m->cv_msg_status;
    kfrt_log(m, st, st == fmi2Discard ? KF_LOG_STATUS_DISCARD : KF_LOG_STATUS_ERROR,
             "%s %s (%d): %s", module, function, error_code, msg);
  }
}

/* ---- CVODE memory ---------------------------------------------------------------------- */

int kfrt_cs_create(kf_inst* m) {
  if (SUNContext_Create(NULL, &m->sunctx) != 0) {
    m->sunctx = NULL;
    kfrt_error(m, "fmi2Instantiate: SUNContext_Create failed");
    return 0;
  }
  m->cv_msg_status = fmi2Error;
  return 1;
}

static void ark_forget(kf_inst* m);

void kfrt_cs_forget(kf_inst* m) {
  if (m->cvode) CVodeFree(&m->cvode);
  m->cvode = NULL;
  if (m->ls) SUNLinSolFree(m->ls);
  m->ls = NULL;
  if (m->jac) SUNMatDestroy(m->jac);
  m->jac = NULL;
  if (m->nls) SUNNonlinSolFree(m->nls);
  m->nls = NULL;
  if (m->abstol) N_VDestroy(m->abstol);
  m->abstol = NULL;
  if (m->yv) N_VDestroy(m->yv);
  m->yv = NULL;
  kfrt_free(m, m->roots);
  m->roots = NULL;
  ark_forget(m);
  m->cv_reinit = 1;
  m->cv_inputs_only = 0;
  m->cv_maxstep_dirty = 1;
}

void kfrt_cs_destroy(kf_inst* m) {
  kfrt_cs_forget(m);
  if (m->sunctx) SUNContext_Free(&m->sunctx);
  m->sunctx = NULL;
}

#define CV_TRY(m, call)                                                   \
  do {                                                                    \
    int flag_ = (call);                                                   \
    if (flag_ < 0) {                                                      \
      char* name_ = CVodeGetReturnFlagName(flag_);                        \
      kfrt_error((m), "fmi2DoStep: %s failed: %s", #call, name_ ? name_ : "?"); \
      free(name_);                                                        \
      return 0;                                                           \
    }                                                                     \
  } while (0)

/* absolute tolerances: rtol times each state's nominal (1 where the nominal is 0) */
static void fill_abstol(const kf_inst* m, double* atol) {
  for (int i = 0; i < kf_nx; i++) {
    double nom = fabs(kf_x_nominal[i]);
    atol[i] = m->rtol * (nom > 0.0 ? nom : 1.0);
  }
}

/* the CVODE method: Adams when solver.method asks for it and the model was not found stiff
 * for it (adams_check), else BDF */
static int cv_method(const kf_inst* m) {
  return m->solver == KF_SOLVER_ADAMS && !m->adams_stiff ? KF_SOLVER_ADAMS : KF_SOLVER_BDF;
}

/* CVODE for the instance's current solver, tolerance, time and states */
static int cv_create(kf_inst* m) {
  m->jac_cached = 0;
  m->jac_reuse = 0;
  const int nx = kf_nx;
  SUNContext ctx = m->sunctx;
  m->yv = N_VMake_Serial(nx, m->x, ctx);
  m->abstol = N_VNew_Serial(nx, ctx);
  if (kf_nz > 0 && !m->roots) m->roots = (int*)kfrt_alloc(m, (size_t)kf_nz, sizeof(int));
  if (!m->yv || !m->abstol || (kf_nz > 0 && !m->roots)) {
    kfrt_error(m, "fmi2DoStep: out of memory for CVODE's vectors");
    return 0;
  }
  fill_abstol(m, NV_DATA_S(m->abstol));
  const int adams = cv_method(m) == KF_SOLVER_ADAMS;
  m->cvode = CVodeCreate(adams ? CV_ADAMS : CV_BDF, ctx);
  m->cv_solver = cv_method(m);
  if (!m->cvode) {
    kfrt_error(m, "fmi2DoStep: CVodeCreate failed");
    return 0;
  }
  CV_TRY(m, CVodeSetErrHandlerFn(m->cvode, cv_errors, m));
  CV_TRY(m, CVodeInit(m->cvode, cv_rhs, m->t, m->yv));
  CV_TRY(m, CVodeSetUserData(m->cvode, m));
  CV_TRY(m, CVodeSVtolerances(m->cvode, m->rtol, m->abstol));
  CV_TRY(m, CVodeSetMaxNumSteps(m->cvode, KF_CV_MXSTEP));
  if (kf_nz > 0) {
    CV_TRY(m, CVodeRootInit(m->cvode, kf_nz, cv_root));
    CV_TRY(m, CVodeSetNoInactiveRootWarn(m->cvode));
  }
  if (adams) {
    /* non-stiff: functional (fixed-point) iteration, no Jacobian */
    m->nls = SUNNonlinSol_FixedPoint(m->yv, 0, ctx);
    if (!m->nls) {
      kfrt_error(m, "fmi2DoStep: SUNNonlinSol_FixedPoint failed");
      return 0;
    }
    CV_TRY(m, CVodeSetNonlinearSolver(m->cvode, m->nls));
  } else {
    /* stiff: Newton (CVODE's default) with the dense solver and the model's Jacobian */
    m->jac = SUNDenseMatrix(nx, nx, ctx);
    m->ls = m->jac ? SUNLinSol_Dense(m->yv, m->jac, ctx) : NULL;
    if (!m->ls) {
      kfrt_error(m, "fmi2DoStep: out of memory for the dense linear solver");
      return 0;
    }
    CV_TRY(m, CVodeSetLinearSolver(m->cvode, m->ls, m->jac));
    CV_TRY(m, CVodeSetJacFn(m->cvode, cv_jac));
  }
  m->cv_rtol = m->rtol;
  m->cv_maxstep_dirty = 1;
  m->cv_reinit = 0;
  return 1;
}

/* CVODE ready to integrate on from (t, x): made, or restarted when its history is stale */
static int cv_ready(kf_inst* m) {
  if (m->cvode && (m->cv_solver != cv_method(m) || m->cv_rtol != m->rtol)) kfrt_cs_forget(m);
  if (m->cv_stale) {
    /* the Runge-Kutta solver took the steps since CVODE's last one */
    m->cv_reinit = 1;
    m->cv_inputs_only = 0;
    m->cv_stale = 0;
  }
  if (!m->cvode) {
    if (!cv_create(m)) {
      kfrt_cs_forget(m);
      return 0;
    }
    m->n_reinit++;
    m->cv_tstop_set = 0;
    m->cv_quiet = 0;
    if (kfrt_log_on(m, KF_LOG_ALL))
      kfrt_log(m, fmi2OK, KF_LOG_ALL, "fmi2DoStep: CVODE (%s) started at t = %.17g",
               cv_method(m) == KF_SOLVER_ADAMS ? "Adams" : "BDF", m->t);
  } else if (m->cv_reinit) {
    /* after new inputs alone CVODE's last step size is a good first one: no estimate needed */
    double hlast = 0.0;
    if (!m->cv_inputs_only || CVodeGetLastStep(m->cvode, &hlast) != CV_SUCCESS ||
        !(hlast > 0.0))
      hlast = 0.0;
    CV_TRY(m, CVodeSetInitStep(m->cvode, hlast));
    CV_TRY(m, CVodeReInit(m->cvode, m->t, m->yv));
    m->jac_reuse = m->cv_inputs_only;
    m->cv_inputs_only = 0;
    m->cv_reinit = 0;
    m->n_reinit++;
    m->cv_tstop_set = 0;
    m->cv_quiet = 0;
    if (kfrt_log_on(m, KF_LOG_ALL))
      kfrt_log(m, fmi2OK, KF_LOG_ALL, "fmi2DoStep: CVodeReInit at t = %.17g", m->t);
  }
  if (m->cv_maxstep_dirty) {
    CV_TRY(m, CVodeSetMaxStep(m->cvode, m->r[KF_VR_MAX_STEP]));
    m->cv_maxstep_dirty = 0;
  }
  return 1;
}

static void log_event(kf_inst* m, double t) {
  if (!kfrt_log_on(m, KF_LOG_EVENTS)) return;
  if (CVodeGetRootInfo(m->cvode, m->roots) != CV_SUCCESS) return;
  for (int i = 0; i < kf_nz; i++) {
    if (m->roots[i])
      kfrt_log(m, fmi2OK, KF_LOG_EVENTS, "fmi2DoStep: state event at t = %.17g: indicator %d %s",
               t, i, m->roots[i] > 0 ? "rising" : "falling");
  }
}

/* the step gives up: the instance goes back to where it started (the last successful time),
 * with the states saved there, and CVODE restarts from them should the importer go on */
static fmi2Status step_failed(kf_inst* m, int flag, double tcv, double t0, double tend,
                              const char* cause) {
  char* name = flag ? CVodeGetReturnFlagName(flag) : NULL;
  char why[256] = "";
  if (m->cv_failed_rhs)
    snprintf(why, sizeof why, "; derivative %s was not finite at t = %.17g",
             kf_real_names[kf_vr_dx + m->cv_failed_i], m->cv_failed_t);
  kfrt_log(m, fmi2Discard, KF_LOG_STATUS_DISCARD,
           "fmi2DoStep: %s%s%s at t = %.17g in the step from %.17g to %.17g%s; the states are "
           "back at t = %.17g", cause, name ? " " : "", name ? name : "", tcv, t0, tend, why, t0);
  free(name);
  memcpy(m->x, m->x_step, sizeof(double) * (size_t)kf_nx);
  m->t = t0;
  kfrt_touch(m);
  m->last_ok_time = t0;
  m->cv_reinit = 1;
  m->cv_inputs_only = 0;
  m->state = KF_STEP_FAILED;
  m->last_step_status = fmi2Discard;
  m->have_step = 1;
  return fmi2Discard;
}

/* internal CVODE steps one fmi2DoStep may take before it gives up with fmi2Discard: the
 * model's time scales are then far below the step (a parameter made it stiff or fast beyond
 * what the tolerance can follow). A small solver.maxStep raises the bound by the steps it
 * forces, twice over, so it never trips a step the importer sized that way. */
#define KF_MAX_STEPS_PER_DOSTEP 100000.0
/* and never more than this, whatever maxStep and the step ask: one call returns in bounded time */
#define KF_MAX_STEPS_CEILING 1000000.0

static double step_budget(const kf_inst* m, double h) {
  double hmax = m->r[KF_VR_MAX_STEP];
  double b = KF_MAX_STEPS_PER_DOSTEP + (hmax > 0.0 ? 2.0 * h / hmax : 0.0);
  return b < KF_MAX_STEPS_CEILING ? b : KF_MAX_STEPS_CEILING;
}

static long cv_steps(kf_inst* m) {
  long nst = 0;
  CVodeGetNumSteps(m->cvode, &nst);
  return nst;
}

static double cv_time(kf_inst* m) {
  double tcur = NAN;
  if (CVodeGetCurrentTime(m->cvode, &tcur) != CV_SUCCESS) return NAN;
  return tcur;
}

/* where CVODE must stop: the step's end, or with KF_CS_STEP_PAST only the experiment's stopTime
 * when there is one (or the step's end, should the step overrun it by the tolerance fmi2DoStep
 * allows) */
static int cv_stop_time(kf_inst* m, double tend) {
  const int past = KF_CS_STEP_PAST && m->cv_quiet >= 2;
  /* SUNDIALS 6.4 keeps a stop time once reached, so going past one needs a new, later one */
  const double ts = !past ? tend : m->stop_defined ? fmax(m->stop_time, tend) : INFINITY;
  if (m->cv_tstop_set && m->cv_tstop == ts) return 1;
  if (CVodeSetStopTime(m->cvode, ts) != CV_SUCCESS) {
    kfrt_error(m, "fmi2DoStep: CVodeSetStopTime(%.17g) failed at t = %.17g", ts, m->t);
    return 0;
  }
  m->cv_tstop = ts;
  m->cv_tstop_set = 1;
  return 1;
}

/* ---- ARKODE: one-step Runge-Kutta for steps that start with new inputs ------------------
 *
 * A multistep method (CVODE) restarted at every communication point starts again at order 1:
 * with an input that changes at every step, every step is one or two backward Euler steps,
 * each within the tolerance locally, and the error of the run is first order in the step,
 * whatever the tolerance (measured on the satellite: the same error for rtol 1e-3 .. 1e-8).
 * A Runge-Kutta method has no history to lose: restarted at each communication point with
 * the new input held over the step, it keeps its full order and its error estimate is that of
 * the step it takes. Explicit (ERKStep) for non-stiff models, of an order that grows as the
 * tolerance tightens (kf_erk_order); implicit (ARKStep's DIRK with Newton and the model's
 * Jacobian) for stiff ones. Each step lands exactly on its end (stop time); the next starts
 * there, reset (the explicit one with the last step size). */

/* solver auto: an explicit step that needs more internal steps than this may be bounded by
 * stability (a stiff model) rather than accuracy; stiff_check decides which */
#define KF_ERK_STIFF_STEPS 64
/* stiff when h |lambda_max| of the mean internal step reaches this: the explicit methods of
 * orders 2..4 are stable to about 2..2.8 on the negative real axis, and error control on a
 * stiff mode keeps the mean step near that bound (0.69 measured, tests/runtime/test_rt_cs.c),
 * while a step bounded by accuracy on a slow model (a tight tolerance) sits far below */
#define KF_STIFF_H_LAMBDA 0.2
/* communication steps with new inputs between two stiffness checks that found none */
#define KF_STIFF_RECHECK 200

/* h |lambda_max| for the step size h at the instance's state and time t: the Jacobian's
 * largest eigenvalue modulus by power iteration on forward differences of kf_derivatives, in
 * the states' nominal scaling (D^-1 J D has J's eigenvalues); 24 derivative evaluations, in
 * the 4 nx of rk_work. Infinite if the model is not finite there. The estimate is the
 * geometric mean of the last two growth ratios, sqrt(|J^2 v| / |v|): for a dominant complex
 * pair (an undamped oscillator, the spacecraft's boom: eigenvalues +-i w) the single ratios
 * alternate between a and w^2 / a, whatever a, and only their product is w^2. */
static double h_lambda(kf_inst* m, double t, double h) {
  const int nx = kf_nx;
  double *f0 = m->rk_work, *v = f0 + nx, *xp = v + nx, *fp = xp + nx;
  const double* u = kfrt_inputs(m, t);
  kf_derivatives(t, m->x, m->p, m->c, u, f0);
  double s = 0.0;
  for (int i = 0; i < nx; i++) {
    v[i] = 1.0 + 0.37 * (double)(i % 7) - 0.21 * (double)(i % 3);
    s += v[i] * v[i];
  }
  for (int i = 0; i < nx; i++) v[i] /= sqrt(s);
  double lam = 0.0, prev = 0.0;
  for (int it = 0; it < 24; it++) {
    for (int i = 0; i < nx; i++) {
      const double nom = fabs(kf_x_nominal[i]) > 0.0 ? fabs(kf_x_nominal[i]) : 1.0;
      xp[i] = m->x[i] + 1e-7 * nom * v[i];
    }
    kf_derivatives(t, xp, m->p, m->c, u, fp);
    s = 0.0;
    for (int i = 0; i < nx; i++) {
      const double nom = fabs(kf_x_nominal[i]) > 0.0 ? fabs(kf_x_nominal[i]) : 1.0;
      v[i] = (fp[i] - f0[i]) / (1e-7 * nom);
      s += v[i] * v[i];
    }
    s = sqrt(s);
    if (!isfinite(s)) return INFINITY;
    if (s == 0.0) return 0.0;
    lam = prev > 0.0 ? sqrt(s * prev) : s;
    prev = s;
    for (int i = 0; i < nx; i++) v[i] /= s;
  }
  return h * lam;
}

/* after an explicit step from t0 to tend that took `taken` internal steps. Solver auto: a
 * stiff model (h |lambda| at the stability bound) sends the steps with new inputs to the
 * implicit method from now on; one bounded by accuracy stays explicit (and is checked again
 * KF_STIFF_RECHECK steps later). Solver ERK (forced): the user's choice stays, since its error
 * control keeps the result within the tolerance (at the cost of the steps the stability bound
 * forces, and fmi2Discard once they pass the step budget); the stiffness is said once, as a
 * warning with the figures, and 1 is returned (the step then returns fmi2Warning). */
static int stiff_check(kf_inst* m, long taken, double t0, double tend) {
  const int forced = m->solver == KF_SOLVER_ERK;
  if ((m->solver != KF_SOLVER_AUTO && !forced) || taken <= KF_ERK_STIFF_STEPS || m->ark_stiff ||
      m->erk_warned || m->n_rk_steps < m->stiff_next)
    return 0;
  const double hmean = (tend - t0) / (double)taken;
  const double hl = h_lambda(m, tend, hmean);
  if (hl >= KF_STIFF_H_LAMBDA && forced) {
    m->erk_warned = 1;
    kfrt_log(m, fmi2Warning, KF_LOG_STATUS_WARNING,
             "fmi2DoStep: the model is stiff for the explicit Runge-Kutta method (solver.method "
             "3): %ld steps from t = %.17g to %.17g, bounded by stability (h |lambda| = %.3g of "
             "the mean step, |lambda| = %.4g 1/s the Jacobian's largest eigenvalue modulus); the "
             "error control keeps the tolerance at this cost (and fmi2Discard past %.0f steps); "
             "solver.method 0 (BDF) takes far fewer steps", taken, t0, tend, hl, hl / hmean,
             step_budget(m, tend - t0));
    return 1;
  }
  if (hl >= KF_STIFF_H_LAMBDA) {
    m->ark_stiff = 1;
    if (kfrt_log_on(m, KF_LOG_ALL))
      kfrt_log(m, fmi2OK, KF_LOG_ALL,
               "fmi2DoStep: the explicit Runge-Kutta method took %ld steps from t = %.17g to "
               "%.17g, bounded by stability (h |lambda| = %.3g): steps with new inputs go to "
               "the implicit one from now on", taken, t0, tend, hl);
  } else {
    m->stiff_next = m->n_rk_steps + KF_STIFF_RECHECK;
    if (kfrt_log_on(m, KF_LOG_ALL))
      kfrt_log(m, fmi2OK, KF_LOG_ALL,
               "fmi2DoStep: the explicit Runge-Kutta method took %ld steps from t = %.17g to "
               "%.17g, bounded by accuracy (h |lambda| = %.3g, not stiff): it stays explicit",
               taken, t0, tend, hl);
  }
  return 0;
}

/* the order the explicit method starts with: a low order is cheapest while the tolerance is
 * loose and the communication steps short (at rtol 1e-6 the satellite's 1 ms steps are 1e-10
 * accurate with order 2, one internal step each), a higher one keeps the steps long as it
 * tightens */
static int kf_erk_order(double rtol) { return rtol >= 1e-7 ? 2 : rtol >= 1e-10 ? 3 : 4; }
/* The order is then chosen by what it costs: every KF_ERK_WINDOW communication steps the
 * derivative evaluations per step are averaged; above KF_ERK_RAISE_STEPS internal steps' worth
 * at the present order, the next order (up to 5, ARKODE's Cash-Karp) is tried for a window, and
 * kept only if it cost fewer evaluations; if not, the lower order comes back and no trial is made
 * for KF_ERK_HOLD steps. With long communication steps a low order pays for its cheap stages with
 * many steps (the car at 10 ms steps: 131 ms a 10 s run at rtol 1e-7 with order 2, 27 ms with
 * the choice). The threshold is four steps, not two: with short steps and jumps in the inputs
 * (the satellite's dithered 1 ms steps) rejected first steps make order 2 take two or three, and
 * the next order, in ERKStep with its overhead, cost 2.2x the time at about as many
 * evaluations. The first window after a start or an FMU state is skipped (the first step size is
 * a guess). */
#define KF_ERK_RAISE_STEPS 4
#define KF_ERK_HOLD 1000
#define KF_ERK_MAX_ORDER 5
static int erk_order(const kf_inst* m) {
  const int p = kf_erk_order(m->rtol) + m->erk_raised;
  return p < KF_ERK_MAX_ORDER ? p : KF_ERK_MAX_ORDER;
}
/* stages of ARKODE's default explicit table of each order (Heun-Euler, Bogacki-Shampine,
 * Zonneveld, Cash-Karp) */
static int erk_stages(int p) { return p <= 2 ? 2 : p == 3 ? 4 : p == 4 ? 5 : 6; }
static void erk_choose(kf_inst* m, long evals, double t) {
  if (m->erk_hold > 0) {
    m->erk_hold--;
    return;
  }
  m->erk_evals += evals;
  if (++m->erk_n < KF_ERK_WINDOW) return;
  const double avg = (double)m->erk_evals / m->erk_n;
  m->erk_n = 0;
  m->erk_evals = 0;
  const int p = erk_order(m);
  if (m->erk_base > 0.0) { /* the trial of order p ends */
    const double base = m->erk_base;
    m->erk_base = 0.0;
    if (avg >= base) {
      m->erk_raised--;
      m->erk_hold = KF_ERK_HOLD;
      if (kfrt_log_on(m, KF_LOG_ALL))
        kfrt_log(m, fmi2OK, KF_LOG_ALL,
                 "fmi2DoStep: t = %.17g: the explicit Runge-Kutta method of order %d took %.1f "
                 "evaluations a step against %.1f at order %d: back to order %d",
                 t, p, avg, base, erk_order(m), erk_order(m));
      return;
    }
    if (kfrt_log_on(m, KF_LOG_ALL))
      kfrt_log(m, fmi2OK, KF_LOG_ALL,
               "fmi2DoStep: t = %.17g: order %d kept (%.1f evaluations a step against %.1f)",
               t, p, avg, base);
  }
  if (p >= KF_ERK_MAX_ORDER || avg <= KF_ERK_RAISE_STEPS * erk_stages(p)) return;
  m->erk_base = avg;
  m->erk_raised++;
  if (kfrt_log_on(m, KF_LOG_ALL))
    kfrt_log(m, fmi2OK, KF_LOG_ALL,
             "fmi2DoStep: t = %.17g: the explicit Runge-Kutta method of order %d took %.1f "
             "evaluations a step: trying order %d",
             t, p, avg, erk_order(m));
}

/* ERKStep and ARKStep share these calls, with the same signatures */
typedef struct {
  int (*reset)(void*, realtype, N_Vector);
  int (*set_init_step)(void*, realtype);
  int (*set_stop_time)(void*, realtype);
  int (*set_max_step)(void*, realtype);
  int (*evolve)(void*, realtype, N_Vector, realtype*, int);
  int (*num_steps)(void*, long*);
  int (*current_time)(void*, realtype*);
  int (*current_step)(void*, realtype*);
  int (*root_info)(void*, int*);
  char* (*flag_name)(long);
  void (*free_mem)(void**);
} rk_api;

static const rk_api erk_api = {ERKStepReset,         ERKStepSetInitStep,    ERKStepSetStopTime,
                               ERKStepSetMaxStep,    ERKStepEvolve,         ERKStepGetNumSteps,
                               ERKStepGetCurrentTime, ERKStepGetCurrentStep, ERKStepGetRootInfo,
                               ERKStepGetReturnFlagName, ERKStepFree};
static const rk_api dirk_api = {ARKStepReset,         ARKStepSetInitStep,    ARKStepSetStopTime,
                                ARKStepSetMaxStep,    ARKStepEvolve,         ARKStepGetNumSteps,
                                ARKStepGetCurrentTime, ARKStepGetCurrentStep, ARKStepGetRootInfo,
                                ARKStepGetReturnFlagName, ARKStepFree};

static const rk_api* rk(const kf_inst* m) { return m->ark_implicit ? &dirk_api : &erk_api; }

static int ark_rhs(realtype t, N_Vector y, N_Vector ydot, void* user_data) {
  return cv_rhs(t, y, ydot, user_data);
}

static int ark_jac(realtype t, N_Vector y, N_Vector fy, SUNMatrix J, void* user_data,
                   N_Vector tmp1, N_Vector tmp2, N_Vector tmp3) {
  return cv_jac(t, y, fy, J, user_data, tmp1, tmp2, tmp3);
}

#define ARK_TRY(m, call)                                                  \
  do {                                                                    \
    int flag_ = (call);                                                   \
    if (flag_ < 0) {                                                      \
      char* name_ = rk(m)->flag_name(flag_);                              \
      kfrt_error((m), "fmi2DoStep: %s failed: %s", #call, name_ ? name_ : "?"); \
      free(name_);                                                        \
      return 0;                                                           \
    }                                                                     \
  } while (0)

static void ark_forget(kf_inst* m) {
  if (m->ark) rk(m)->free_mem(&m->ark);
  m->ark = NULL;
  if (m->ark_ls) SUNLinSolFree(m->ark_ls);
  m->ark_ls = NULL;
  if (m->ark_jac) SUNMatDestroy(m->ark_jac);
  m->ark_jac = NULL;
  if (m->ark_abstol) N_VDestroy(m->ark_abstol);
  m->ark_abstol = NULL;
  if (m->ark_y) N_VDestroy(m->ark_y);
  m->ark_y = NULL;
  m->ark_h = 0.0;
}

static int ark_create(kf_inst* m, int implicit) {
  const int nx = kf_nx;
  SUNContext ctx = m->sunctx;
  m->ark_implicit = implicit;
  m->ark_y = N_VMake_Serial(nx, m->x, ctx);
  m->ark_abstol = N_VNew_Serial(nx, ctx);
  if (kf_nz > 0 && !m->roots) m->roots = (int*)kfrt_alloc(m, (size_t)kf_nz, sizeof(int));
  if (!m->ark_y || !m->ark_abstol || (kf_nz > 0 && !m->roots)) {
    kfrt_error(m, "fmi2DoStep: out of memory for ARKODE's vectors");
    return 0;
  }
  fill_abstol(m, NV_DATA_S(m->ark_abstol));
  if (!implicit) {
    m->ark = ERKStepCreate(ark_rhs, m->t, m->ark_y, ctx);
    if (!m->ark) {
      kfrt_error(m, "fmi2DoStep: ERKStepCreate failed");
      return 0;
    }
    ARK_TRY(m, ERKStepSetErrHandlerFn(m->ark, cv_errors, m));
    ARK_TRY(m, ERKStepSetUserData(m->ark, m));
    ARK_TRY(m, ERKStepSVtolerances(m->ark, m->rtol, m->ark_abstol));
    ARK_TRY(m, ERKStepSetMaxNumSteps(m->ark, KF_CV_MXSTEP));
    ARK_TRY(m, ERKStepSetOrder(m->ark, erk_order(m)));
    m->ark_order = erk_order(m);
    if (kf_nz > 0) {
      ARK_TRY(m, ERKStepRootInit(m->ark, kf_nz, cv_root));
      ARK_TRY(m, ERKStepSetNoInactiveRootWarn(m->ark));
    }
  } else {
    m->ark = ARKStepCreate(NULL, ark_rhs, m->t, m->ark_y, ctx);
    if (!m->ark) {
      kfrt_error(m, "fmi2DoStep: ARKStepCreate failed");
      return 0;
    }
    ARK_TRY(m, ARKStepSetErrHandlerFn(m->ark, cv_errors, m));
    ARK_TRY(m, ARKStepSetUserData(m->ark, m));
    ARK_TRY(m, ARKStepSVtolerances(m->ark, m->rtol, m->ark_abstol));
    ARK_TRY(m, ARKStepSetMaxNumSteps(m->ark, KF_CV_MXSTEP));
    if (kf_nz > 0) {
      ARK_TRY(m, ARKStepRootInit(m->ark, kf_nz, cv_root));
      ARK_TRY(m, ARKStepSetNoInactiveRootWarn(m->ark));
    }
    m->ark_jac = SUNDenseMatrix(nx, nx, ctx);
    m->ark_ls = m->ark_jac ? SUNLinSol_Dense(m->ark_y, m->ark_jac, ctx) : NULL;
    if (!m->ark_ls) {
      kfrt_error(m, "fmi2DoStep: out of memory for the dense linear solver");
      return 0;
    }
    ARK_TRY(m, ARKStepSetLinearSolver(m->ark, m->ark_ls, m->ark_jac));
    ARK_TRY(m, ARKStepSetJacFn(m->ark, ark_jac));
    /* ARKODE's default of 3 Newton iterations with a Newton matrix kept over several steps
     * lost the tolerance at rtol 1e-10 (oscillator: 4e-5 against 2e-10 with 10) */
    ARK_TRY(m, ARKStepSetMaxNonlinIters(m->ark, 10));
    /* and its default Newton convergence test (0.1 of the local tolerance) lost it on a lightly
     * damped fast mode, whose stage errors add up over the steps unseen by the error estimate:
     * the spacecraft's boom 10^6 times stiffer, error of 0.1 s at rtol 1e-4 / 1e-6 / 1e-8:
     * 0.26 / 3.5e-2 / 4.0e-3 with 0.1, 0.12 / 3.4e-5 / 2.5e-4 with 1e-4, 1.2e-3 / 1.4e-5 /
     * 1.3e-7 with 1e-6 (BDF: 8.6e-2 / 2.1e-3 / 4.1e-5), for 1.4x the CPU time
     * (tests/fmu/test_stability.py). Not below 1e-13 / rtol, where rounding keeps Newton from
     * converging (the oscillator of test_rt_cs.c at rtol 1e-10 with 1e-6: 2.4e-5) */
    ARK_TRY(m, ARKStepSetNonlinConvCoef(m->ark, fmin(0.1, fmax(1e-6, 1e-13 / m->rtol))));
  }
  m->ark_rtol = m->rtol;
  m->ark_h = 0.0;
  if (kfrt_log_on(m, KF_LOG_ALL))
    kfrt_log(m, fmi2OK, KF_LOG_ALL, "fmi2DoStep: ARKODE (%s Runge-Kutta) started at t = %.17g",
             implicit ? "implicit" : "explicit", m->t);
  return 1;
}

/* ARKODE ready to take a step from (t, x): its state is reset to them, whatever it held */
static int ark_ready(kf_inst* m, int implicit) {
  if (m->ark && (m->ark_implicit != implicit || m->ark_rtol != m->rtol ||
                 (!implicit && m->ark_order != erk_order(m))))
    ark_forget(m);
  if (!m->ark && !ark_create(m, implicit)) return 0;
  const rk_api* a = rk(m);
  /* the explicit method starts with its last step size (no estimate: half its cost at 1 ms
   * steps); the implicit one estimates it anew, since starting DIRK with the carried step
   * size lost the tolerance (oscillator at rtol 1e-8: 2e-4 against 9e-9, tests/runtime) */
  ARK_TRY(m, a->set_init_step(m->ark, implicit ? 0.0 : m->ark_h));
  ARK_TRY(m, a->reset(m->ark, m->t, m->ark_y));
  ARK_TRY(m, a->set_max_step(m->ark, m->r[KF_VR_MAX_STEP]));
  /* new inputs alone: the last Jacobian still serves Newton's iteration (should it fail,
   * ARKODE asks again and gets a fresh one) */
  m->jac_reuse = implicit && m->cv_inputs_only;
  m->cv_inputs_only = 0;
  m->cv_reinit = 0;
  /* CVODE's history, if any, is older than this step */
  m->cv_stale = 1;
  return 1;
}

static long ark_steps(kf_inst* m) {
  long nst = 0;
  rk(m)->num_steps(m->ark, &nst);
  return nst;
}

static fmi2Status ark_fail(kf_inst* m, int flag, double tnow, double t0, double tend,
                           const char* cause) {
  char* name = flag ? rk(m)->flag_name(flag) : NULL;
  char what[240];
  snprintf(what, sizeof what, "%s%s%s (ARKODE)", cause, name ? " " : "", name ? name : "");
  free(name);
  return step_failed(m, 0, tnow, t0, tend, what);
}

static fmi2Status ark_integrate(kf_inst* m, double t0, double tend, int implicit) {
  if (!ark_ready(m, implicit)) {
    m->state = KF_ERROR;
    return fmi2Error;
  }
  const rk_api* a = rk(m);
  const double budget = step_budget(m, tend - t0);
  const long nst0 = ark_steps(m);
  long nfe0 = 0;
  if (!implicit) ERKStepGetNumRhsEvals(m->ark, &nfe0);
  int events = 0;
  for (;;) {
    double tret = m->t, tprev = NAN, tnow = NAN;
    /* ARKODE forgets its stop time once there, as CVODE does */
    if (a->set_stop_time(m->ark, tend) != ARK_SUCCESS) {
      kfrt_error(m, "fmi2DoStep: setting ARKODE's stop time %.17g failed", tend);
      m->state = KF_ERROR;
      return fmi2Error;
    }
    a->current_time(m->ark, &tprev);
    int flag = a->evolve(m->ark, tend, m->ark_y, &tret, ARK_NORMAL);
    a->current_time(m->ark, &tnow);
    if (flag == ARK_SUCCESS || flag == ARK_TSTOP_RETURN) {
      if (!(tret >= tend)) return ark_fail(m, 0, tnow, t0, tend, "stopped short of the step's end");
      if (!kfrt_all_finite(m->x, kf_nx, NULL))
        return ark_fail(m, 0, tnow, t0, tend, "the states are not finite");
      break;
    }
    if (flag == ARK_ROOT_RETURN) {
      m->n_events++;
      if (kfrt_log_on(m, KF_LOG_EVENTS) && a->root_info(m->ark, m->roots) == ARK_SUCCESS) {
        for (int i = 0; i < kf_nz; i++)
          if (m->roots[i])
            kfrt_log(m, fmi2OK, KF_LOG_EVENTS,
                     "fmi2DoStep: state event at t = %.17g: indicator %d %s", tret, i,
                     m->roots[i] > 0 ? "rising" : "falling");
      }
      if (++events > KF_MAX_EVENTS_PER_STEP)
        return ark_fail(m, flag, tret, t0, tend,
                        "more than " KF_STR(KF_MAX_EVENTS_PER_STEP)
                        " state events in one step (chattering?):");
      if (tret >= tend) break;
      /* the model switches branch here: ARKODE goes on from the event with nothing of before */
      if (a->reset(m->ark, tret, m->ark_y) != ARK_SUCCESS) {
        kfrt_error(m, "fmi2DoStep: resetting ARKODE failed at the event at t = %.17g", tret);
        m->state = KF_ERROR;
        return fmi2Error;
      }
    } else if (!(flag == ARK_TOO_MUCH_WORK && tnow > tprev)) {
      return ark_fail(m, flag, tnow, t0, tend, "ARKODE failed with");
    }
    if ((double)(ark_steps(m) - nst0) > budget) {
      char cause[160];
      snprintf(cause, sizeof cause,
               "more than %.0f internal Runge-Kutta steps in one step (the model is too fast or "
               "stiff for the step at this tolerance); last return", budget);
      return ark_fail(m, flag, tnow, t0, tend, cause);
    }
  }
  const long taken = ark_steps(m) - nst0;
  /* the step size ARKODE would take next: the next communication step's first one */
  double hcur = 0.0;
  if (a->current_step(m->ark, &hcur) == ARK_SUCCESS && hcur > 0.0) m->ark_h = hcur;
  const int warned = !implicit && stiff_check(m, taken, t0, tend);
  if (!implicit) {
    long nfe = nfe0;
    ERKStepGetNumRhsEvals(m->ark, &nfe);
    erk_choose(m, nfe - nfe0, tend);
  }
  m->t = tend;
  m->n_rk_steps++;
  kfrt_touch(m);
  return warned ? fmi2Warning : fmi2OK;
}

/* The order-2 explicit method (ARKODE's Heun-Euler 2(1) table, the one ERKStep runs at
 * rtol >= 1e-7) run by this loop instead of ERKStep for models without event indicators: at
 * 1 ms steps of the satellite ERKStep's reset and vector operations cost 1.4 us a step against
 * 0.8 us for the two derivative evaluations (perf, tests/bench/README.md). Same error control
 * as ARKODE: the embedded Euler solution's difference in the weighted RMS norm of the
 * tolerances, step sizes from 0.2x to 5x with safety 0.9, the last step size carried to the
 * next communication step. Models with events keep ERKStep (root finding). */
static int heun_rhs(kf_inst* m, double t, const double* x, double* f) {
  kf_derivatives(t, x, m->p, m->c, kfrt_inputs(m, t), f);
  for (int i = 0; i < kf_nx; i++) {
    if (!isfinite(f[i])) {
      m->cv_failed_rhs = 1;
      m->cv_failed_t = t;
      m->cv_failed_i = i;
      return 0;
    }
  }
  return 1;
}

/* the runtime's own Runge-Kutta loops (Heun-Euler, RK4) reached tend: CVODE's history, if
 * any, is older than this step */
static void own_rk_done(kf_inst* m, double tend) {
  m->t = tend;
  m->n_rk_steps++;
  m->cv_inputs_only = 0;
  m->cv_reinit = 0;
  m->cv_stale = 1;
  kfrt_touch(m);
}

static fmi2Status heun_integrate(kf_inst* m, double t0, double tend) {
  const int nx = kf_nx;
  double *k1 = m->rk_work, *k2 = k1 + nx, *y1 = k2 + nx, *atol = y1 + nx;
  fill_abstol(m, atol);
  const double hmax = m->r[KF_VR_MAX_STEP] > 0.0 ? m->r[KF_VR_MAX_STEP] : INFINITY;
  const double budget = step_budget(m, tend - t0);
  double t = m->t, h = m->ark_h > 0.0 ? m->ark_h : tend - t0;
  long steps = 0, evals = 0;
  int k1_ok = 0;
  m->cv_failed_rhs = 0;
  while (t < tend) {
    h = fmin(h, hmax);
    const int last = t + h >= tend;
    const double hs = last ? tend - t : h;
    if (!k1_ok) {
      evals++;
      if (!heun_rhs(m, t, m->x, k1)) return step_failed(m, 0, t, t0, tend, "Runge-Kutta:");
    }
    k1_ok = 1;
    for (int i = 0; i < nx; i++) y1[i] = m->x[i] + hs * k1[i];
    double norm = INFINITY;
    evals++;
    if (heun_rhs(m, t + hs, y1, k2)) {
      double s = 0.0;
      for (int i = 0; i < nx; i++) {
        const double e = 0.5 * hs * (k2[i] - k1[i]);
        const double w = m->rtol * fabs(m->x[i]) + atol[i];
        s += (e / w) * (e / w);
      }
      norm = sqrt(s / nx);
    }
    if (++steps > budget)
      return step_failed(m, 0, t, t0, tend,
                         "more than the step budget of internal Runge-Kutta steps (the model is "
                         "too fast or stiff for the step at this tolerance):");
    if (norm <= 1.0) {
      for (int i = 0; i < nx; i++) m->x[i] += 0.5 * hs * (k1[i] + k2[i]);
      t = last ? tend : t + hs;
      k1_ok = 0;
      const double grow = norm > 0.0 ? 0.9 / sqrt(norm) : 5.0;
      /* the cut last step says nothing of the natural one: keep h unless it must shrink */
      const double hnew = hs * fmin(5.0, fmax(0.2, grow));
      h = last && hs < h && grow >= 1.0 ? h : hnew;
    } else {
      h = hs * (isfinite(norm) ? fmax(0.2, 0.9 / sqrt(norm)) : 0.25);
      if (!(h > 1e-14 * fmax(1.0, fabs(t))))
        return step_failed(m, 0, t, t0, tend, "the Runge-Kutta step size underflowed:");
    }
  }
  if (!kfrt_all_finite(m->x, nx, NULL))
    return step_failed(m, 0, t, t0, tend, "the states are not finite");
  m->ark_h = h;
  const int warned = stiff_check(m, steps, t0, tend);
  erk_choose(m, evals, tend);
  own_rk_done(m, tend);
  return warned ? fmi2Warning : fmi2OK;
}

/* ---- solver.method 5: classical Runge-Kutta of order 4 with a fixed step ----------------
 *
 * The step is solver.maxStep when it is positive (the communication step cut into the fewest
 * equal steps no longer than it), else the communication step itself. There is no error
 * control: the importer chose the step, so its stability is checked instead. h |lambda| (the
 * power-iteration estimate of h_lambda) must stay below RK4's stability bound, about 2.78 on
 * the negative real axis and 2.83 on the imaginary one: beyond it the step returns
 * fmi2Discard naming the bound and a stable step, which a shorter communication step (or
 * solver.maxStep) gives; a switch to another method would break the fixed cost the importer
 * chose RK4 for. The check runs at the first step, whenever the step size or a parameter
 * changed, and every KF_STIFF_RECHECK steps (the Jacobian moves with the state); growth between
 * checks still ends in non-finite states, which are refused. */
#define KF_RK4_STABILITY 2.78

static fmi2Status rk4_integrate(kf_inst* m, double t0, double tend) {
  const int nx = kf_nx;
  const double h = tend - t0, hmax = m->r[KF_VR_MAX_STEP];
  double n = hmax > 0.0 ? ceil(h / hmax * (1.0 - 1e-12)) : 1.0;
  if (n < 1.0) n = 1.0;
  if (n > step_budget(m, h))
    return step_failed(m, 0, t0, t0, tend,
                       "the RK4 steps of solver.maxStep would be more than the step budget:");
  const double hs = h / n;
  const uint64_t phash = kfrt_hash(KF_HASH_SEED, m->p, sizeof(double) * (size_t)kf_np);
  if (m->rk4_h != hs || m->rk4_phash != phash || m->n_rk_steps >= m->check_next) {
    const double hl = h_lambda(m, t0, hs);
    if (!(hl < KF_RK4_STABILITY)) {
      char cause[400];
      snprintf(cause, sizeof cause,
               "RK4 (solver.method 5) with its fixed step h = %.3g s is beyond its stability "
               "bound: h |lambda| = %.3g > " KF_STR(KF_RK4_STABILITY) " (|lambda| = %.4g 1/s, the "
               "Jacobian's largest eigenvalue modulus); a step below %.3g s is stable "
               "(solver.maxStep or a shorter communication step), or solver.method 0 (BDF)",
               hs, hl, hl / hs, KF_RK4_STABILITY * hs / hl);
      return step_failed(m, 0, t0, t0, tend, cause);
    }
    m->rk4_h = hs;
    m->rk4_phash = phash;
    m->check_next = m->n_rk_steps + KF_STIFF_RECHECK;
  }
  double *k = m->rk_work, *acc = k + nx, *y = acc + nx;
  m->cv_failed_rhs = 0;
  for (double i = 0.0; i < n; i += 1.0) {
    const double t = t0 + i * hs, tn = i + 1.0 >= n ? tend : t0 + (i + 1.0) * hs;
    const double th = 0.5 * (t + tn), dt = tn - t;
    if (!heun_rhs(m, t, m->x, k)) return step_failed(m, 0, t, t0, tend, "RK4:");
    for (int j = 0; j < nx; j++) {
      acc[j] = k[j];
      y[j] = m->x[j] + 0.5 * dt * k[j];
    }
    if (!heun_rhs(m, th, y, k)) return step_failed(m, 0, t, t0, tend, "RK4:");
    for (int j = 0; j < nx; j++) {
      acc[j] += 2.0 * k[j];
      y[j] = m->x[j] + 0.5 * dt * k[j];
    }
    if (!heun_rhs(m, th, y, k)) return step_failed(m, 0, t, t0, tend, "RK4:");
    for (int j = 0; j < nx; j++) {
      acc[j] += 2.0 * k[j];
      y[j] = m->x[j] + dt * k[j];
    }
    if (!heun_rhs(m, tn, y, k)) return step_failed(m, 0, t, t0, tend, "RK4:");
    for (int j = 0; j < nx; j++) m->x[j] += dt / 6.0 * (acc[j] + k[j]);
  }
  if (!kfrt_all_finite(m->x, nx, NULL))
    return step_failed(m, 0, tend, t0, tend, "the states are not finite");
  own_rk_done(m, tend);
  return fmi2OK;
}

/* which solver takes the step: 0 CVODE, 1 explicit Runge-Kutta, 2 implicit, 3 fixed-step RK4 */
static int step_solver(const kf_inst* m) {
  switch (m->solver) {
    case KF_SOLVER_ERK: return 1;
    case KF_SOLVER_DIRK: return 2;
    case KF_SOLVER_RK4: return 3;
    case KF_SOLVER_AUTO: return m->new_inputs ? (m->ark_stiff ? 2 : 1) : 0;
    default: return 0;
  }
}

/* solver Adams (forced), after a CVODE step from t0 to tend that took `steps` internal steps
 * over `span` of CVODE's time: is the model stiff for Adams? Adams with fixed-point iteration
 * has no error growth control on a fast mode: on the spacecraft's boom made 10^6..10^8 times
 * stiffer (a lightly damped mode at 5e3..5e4 rad/s) its steps sat at h |lambda| 0.2..0.5 and
 * the per-step growth compounded over the thousands of steps of the fast mode, within the
 * local tolerance each: at rtol 1e-3 the boom ended 25x (10^6) and 1e5x (10^8) its amplitude
 * off with fmi2OK, BDF within 1.5x. The test is solver auto's (stiff_check) with its own
 * bound: more than KF_ERK_STIFF_STEPS internal steps in the step and h |lambda| of the mean
 * step at least KF_ADAMS_H_LAMBDA; then BDF takes this step again and the following ones (the
 * warning says so once). Checked again KF_STIFF_RECHECK steps after a check that found no
 * stiffness. */
/* measured on that boom (first 10 ms step, mean step): 0.31 (10^6, rtol 1e-3) and 0.33 (10^8,
 * 1e-3), where Adams failed; 0.22 (10^6, 1e-5) and 0.21 (10^8, 1e-5), where it kept within
 * BDF's error; 0.11 at 1e-7 */
#define KF_ADAMS_H_LAMBDA 0.25

static int adams_check(kf_inst* m, double steps, double span, double t0, double tend) {
  if (cv_method(m) != KF_SOLVER_ADAMS || steps <= KF_ERK_STIFF_STEPS || !(span > 0.0) ||
      m->n_cv_steps < m->check_next)
    return 0;
  const double hmean = span / steps;
  const double hl = h_lambda(m, tend, hmean);
  if (!(hl >= KF_ADAMS_H_LAMBDA)) {
    m->check_next = m->n_cv_steps + KF_STIFF_RECHECK;
    return 0;
  }
  m->adams_stiff = 1;
  kfrt_log(m, fmi2Warning, KF_LOG_STATUS_WARNING,
           "fmi2DoStep: the model is stiff for Adams (solver.method 1): %.0f steps from t = "
           "%.17g to %.17g, bounded by stability (h |lambda| = %.3g of the mean step, |lambda| "
           "= %.4g 1/s the Jacobian's largest eigenvalue modulus), where Adams' errors compound "
           "over the steps of the fast mode; BDF takes this step again from t = %.17g and the "
           "following ones", steps, t0, tend, hl, hl / hmean, t0);
  return 1;
}

static fmi2Status integrate(kf_inst* m, double t0, double tend) {
  if (!kfrt_constants(m, "fmi2DoStep")) return fmi2Error;
  if (kf_nx == 0) {
    m->t = tend;
    kfrt_touch(m);
    return fmi2OK;
  }
  const int rk = step_solver(m);
  if (rk == 3) return rk4_integrate(m, t0, tend);
  if (rk == 1 && kf_nz == 0 && erk_order(m) == 2) return heun_integrate(m, t0, tend);
  if (rk) return ark_integrate(m, t0, tend, rk == 2);
  if (!cv_ready(m)) {
    m->state = KF_ERROR;
    return fmi2Error;
  }
  if (!cv_stop_time(m, tend)) {
    m->state = KF_ERROR;
    return fmi2Error;
  }
  m->cv_failed_rhs = 0;
  const double budget = step_budget(m, tend - t0);
  double steps = 0.0;
  int events = 0;
  const double tcv0 = cv_time(m);
  for (;;) {
    double tret = m->t;
    /* CVODE's own time before and after the call: it may already be past m->t */
    const long nst0 = cv_steps(m);
    const double tprev = cv_time(m);
    int flag = CVode(m->cvode, tend, m->yv, &tret, CV_NORMAL);
    steps += (double)(cv_steps(m) - nst0);
    const double tcv = cv_time(m);
    if (flag == CV_TSTOP_RETURN) m->cv_tstop_set = 0; /* CVODE forgets it once there */
    if (flag == CV_SUCCESS || flag == CV_TSTOP_RETURN) {
      /* CVODE reports success also when its step size has underflowed to zero and it never
       * got to tend (then y(tend) is not even interpolated): success is reaching tend */
      if (!(tcv >= tend || (flag == CV_TSTOP_RETURN && tret >= tend)))
        return step_failed(m, 0, tcv, t0, tend, "CVODE stopped short of the step's end");
      if (!kfrt_all_finite(m->x, kf_nx, NULL))
        return step_failed(m, 0, tcv, t0, tend, "the states are not finite");
      break;
    }
    if (flag == CV_ROOT_RETURN) {
      /* the model switches branch here: stop, restart CVODE from the event, go on */
      m->n_events++;
      log_event(m, tret);
      if (++events > KF_MAX_EVENTS_PER_STEP)
        return step_failed(m, flag, tret, t0, tend,
                           "more than " KF_STR(KF_MAX_EVENTS_PER_STEP)
                           " state events in one step (chattering?):");
      if (tret >= tend) {
        m->cv_reinit = 1;
        m->cv_inputs_only = 0;
        break;
      }
      if (CVodeReInit(m->cvode, tret, m->yv) != CV_SUCCESS) {
        kfrt_error(m, "fmi2DoStep: CVodeReInit failed at the event at t = %.17g", tret);
        m->state = KF_ERROR;
        return fmi2Error;
      }
      m->n_reinit++;
      m->cv_tstop_set = 0;
      m->cv_quiet = 0;
      if (!cv_stop_time(m, tend)) {
        m->state = KF_ERROR;
        return fmi2Error;
      }
      if (kfrt_log_on(m, KF_LOG_ALL))
        kfrt_log(m, fmi2OK, KF_LOG_ALL, "fmi2DoStep: CVodeReInit at t = %.17g (event)", tret);
    } else if (flag == CV_TOO_MUCH_WORK && tcv > tprev) {
      /* CVODE's own bound per call: go on while it makes progress, within the budget */
    } else if (flag == CV_TOO_CLOSE) {
      /* what is left of the step is below CVODE's time resolution: the states do not move */
      m->cv_reinit = 1;
      m->cv_inputs_only = 0;
      break;
    } else {
      return step_failed(m, flag, tcv, t0, tend, "CVODE failed with");
    }
    if (steps > budget) {
      char cause[160];
      snprintf(cause, sizeof cause,
               "more than %.0f internal CVODE steps in one step (the model is too fast or "
               "stiff for the step at this tolerance); last return", budget);
      return step_failed(m, flag, tcv, t0, tend, cause);
    }
  }
  m->t = tend;
  m->cv_quiet++;
  m->n_cv_steps++;
  kfrt_touch(m);
  if (adams_check(m, steps, cv_time(m) - tcv0, t0, tend)) {
    /* the step again, from its start, by BDF (cv_ready makes it anew) */
    memcpy(m->x, m->x_step, sizeof(double) * (size_t)kf_nx);
    m->t = t0;
    kfrt_touch(m);
    const fmi2Status st = integrate(m, t0, tend);
    return st == fmi2OK ? fmi2Warning : st;
  }
  return fmi2OK;
}

#ifndef KF_PROJECT_TOL
#define KF_PROJECT_TOL 1e-6
#endif

/* ---- Co-Simulation functions ----------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
  static const char fn[] = "fmi2DoStep";
  (void)noSetFMUStatePriorToCurrentPoint;
  kf_inst* m = kfrt_enter(c, fn, CS | KF_STEP_COMPLETE);
  if (!m) return fmi2Error;
  const double t0 = currentCommunicationPoint, h = communicationStepSize;
  if (!isfinite(t0) || !isfinite(h) || h < 0.0) {
    kfrt_error(m, "%s: currentCommunicationPoint %g and communicationStepSize %g are not a "
               "finite time and a step >= 0", fn, t0, h);
    return fmi2Error;
  }
  if (fabs(t0 - m->t) > 1e-9 * fmax(1.0, fabs(m->t))) {
    kfrt_error(m, "%s: currentCommunicationPoint %.17g is not the instance's time %.17g", fn, t0,
               m->t);
    return fmi2Error;
  }
  const double tend = t0 + h;
  if (m->stop_defined && tend > m->stop_time + 1e-9 * fmax(1.0, fabs(m->stop_time))) {
    kfrt_error(m, "%s: the step ends at %.17g, past the experiment's stopTime %.17g", fn, tend,
               m->stop_time);
    return fmi2Error;
  }
  /* a step too short to move the time (h = 0, or below the time's resolution) is done */
  if (h == 0.0 || tend <= m->t) return fmi2OK;
  /* the states at the last successful time, for a step that fails */
  memcpy(m->x_step, m->x, sizeof(double) * (size_t)kf_nx);
  m->cv_msg_status = fmi2Discard;
  fmi2Status st = integrate(m, m->t, tend);
  m->new_inputs = 0;
  m->cv_msg_status = fmi2Error;
  if (st == fmi2OK || st == fmi2Warning) {
    /* the model's projection (Euler parameters to unit norm) once the states have drifted by
     * more than KF_PROJECT_TOL or 1000 rtol: the equations do not depend on the drift, and
     * CVODE restarts from the projected states, which costs it its order and step size */
    if (kf_project(m->x, fmax(KF_PROJECT_TOL, 1e3 * m->rtol))) {
      kfrt_touch(m);
      m->cv_reinit = 1;
      m->cv_inputs_only = 0;
      if (kfrt_log_on(m, KF_LOG_ALL))
        kfrt_log(m, fmi2OK, KF_LOG_ALL, "%s: states projected at t = %.17g", fn, m->t);
    }
    kfrt_check_margins(m, fn);
    m->last_ok_time = m->t;
    m->last_step_status = st;
    m->have_step = 1;
    if (m->cvode && kfrt_log_on(m, KF_LOG_ALL)) {
      long nst = 0, netf = 0, ncfn = 0;
      int q = 0;
      double hlast = 0.0;
      CVodeGetNumSteps(m->cvode, &nst);
      CVodeGetNumErrTestFails(m->cvode, &netf);
      CVodeGetNumNonlinSolvConvFails(m->cvode, &ncfn);
      CVodeGetLastOrder(m->cvode, &q);
      CVodeGetLastStep(m->cvode, &hlast);
      kfrt_log(m, fmi2OK, KF_LOG_ALL,
               "%s: at t = %.17g, nst = %ld since CVODE's last restart (error test failures "
               "%ld, convergence failures %ld, last order %d, last step %.3g), CVODE's own time "
               "%.17g", fn, m->t, nst, netf, ncfn, q, hlast, cv_time(m));
    }
  }
  return st;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
  kf_inst* m = kfrt_enter(c, "fmi2CancelStep", CS | KF_ANY_STATE);
  if (!m) return fmi2Error;
  /* fmi2DoStep never returns fmi2Pending, so there is never a step to cancel */
  kfrt_error(m, "fmi2CancelStep: no step in progress (fmi2DoStep is synchronous: "
             "canRunAsynchronuously = false)");
  return fmi2Error;
}

/* input i over the following steps: in[i] + d1 (t - t0) + d2 (t - t0)^2 / 2 from the
 * communication point t0 where its derivatives were set, until they are set again or the
 * input's value is (fmi2SetReal drops them). The step then integrates the polynomial
 * (zero-order hold becomes first or second order). */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
  static const char fn[] = "fmi2SetRealInputDerivatives";
  kf_inst* m = kfrt_enter(c, fn, CS | KF_INSTANTIATED | KF_INIT_MODE | KF_STEP_COMPLETE);
  if (!m) return fmi2Error;
  if (nvr == 0) return fmi2OK;
  if (!vr || !order || !value) {
    kfrt_error(m, "%s: vr, order or value is NULL", fn);
    return fmi2Error;
  }
  for (size_t i = 0; i < nvr; i++) {
    if (vr[i] < (unsigned)kf_vr_in || vr[i] >= (unsigned)kf_vr_y) {
      kfrt_error(m, "%s: value reference %u is not an input", fn, vr[i]);
      return fmi2Error;
    }
    if (order[i] < 1 || order[i] > KF_MAX_INPUT_DERIVATIVE_ORDER) {
      kfrt_error(m, "%s: order %d of %s: only 1 .. " KF_STR(KF_MAX_INPUT_DERIVATIVE_ORDER)
                 " are taken", fn, (int)order[i], kfrt_real_name(vr[i]));
      return fmi2Error;
    }
    if (!isfinite(value[i])) {
      kfrt_error(m, "%s: derivative %g of %s is not finite", fn, value[i], kfrt_real_name(vr[i]));
      return fmi2Error;
    }
  }
  for (size_t i = 0; i < nvr; i++) {
    const int k = (int)vr[i] - kf_vr_in;
    double* d = order[i] == 1 ? &m->in_d1[k] : &m->in_d2[k];
    if (*d == value[i] && m->in_t0[k] == m->t) continue;
    /* the polynomial starts here, from the input's value */
    if (m->in_t0[k] != m->t) {
      m->in_d1[k] = order[i] == 1 ? value[i] : 0.0;
      m->in_d2[k] = order[i] == 2 ? value[i] : 0.0;
      m->in_t0[k] = m->t;
    } else {
      *d = value[i];
    }
    if (!m->cv_reinit) m->cv_inputs_only = 1;
    m->new_inputs = 1;
    m->cv_reinit = 1;
  }
  m->in_poly = 0;
  for (int k = 0; k < kf_ni; k++) m->in_poly |= m->in_d1[k] != 0.0 || m->in_d2[k] != 0.0;
  kfrt_touch(m);
  return fmi2OK;
}

/* first derivatives of outputs at the instance's time, from the tangent code:
 * dy/dt = dy/dx x' + dy/du u' (+ the explicit time dependence, by a central difference that is
 * exactly 0 when the outputs do not use t) */
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
  static const char fn[] = "fmi2GetRealOutputDerivatives";
  kf_inst* m = kfrt_enter(c, fn,
                          CS | KF_STEP_COMPLETE | KF_STEP_FAILED | KF_STEP_CANCELED |
                              KF_TERMINATED | KF_ERROR);
  if (!m) return fmi2Error;
  if (nvr == 0) return fmi2OK;
  if (!vr || !order || !value) {
    kfrt_error(m, "%s: vr, order or value is NULL", fn);
    return fmi2Error;
  }
  for (size_t i = 0; i < nvr; i++) {
    if (vr[i] < (unsigned)kf_vr_y || vr[i] >= (unsigned)kf_nreal) {
      kfrt_error(m, "%s: value reference %u is not an output", fn, vr[i]);
      return fmi2Error;
    }
    if (order[i] != 1) {
      kfrt_error(m, "%s: order %d of %s: maxOutputDerivativeOrder is 1", fn, (int)order[i],
                 kfrt_real_name(vr[i]));
      return fmi2Error;
    }
  }
  if (!kfrt_eval_dx(m, fn)) return fmi2Error;
  const double t = m->t;
  const double* in = kfrt_inputs(m, t);
  kf_jac_outputs(t, m->x, m->p, m->c, in, m->dydx, m->dydin);
  /* explicit time dependence: the outputs a little before and after t, at the same states and
   * inputs */
  const double dt = 1e-6 * fmax(1.0, fabs(t));
  double* ya = m->y_fd;
  double* yb = ya + kf_ny;
  kf_outputs(t + dt, m->x, m->p, m->c, in, ya);
  kf_outputs(t - dt, m->x, m->p, m->c, in, yb);
  for (size_t i = 0; i < nvr; i++) {
    const int j = (int)vr[i] - kf_vr_y;
    double s = 0.0;
    for (int k = 0; k < kf_nx; k++) s += m->dydx[j + kf_ny * k] * m->dx[k];
    for (int k = 0; k < kf_ni; k++) {
      const double du = m->in_d1[k] + m->in_d2[k] * (t - m->in_t0[k]);
      s += m->dydin[j + kf_ny * k] * du;
    }
    s += (ya[j] - yb[j]) / (2.0 * dt);
    if (!isfinite(s)) {
      kfrt_error(m, "%s: the derivative of %s is not finite at t = %.17g", fn,
                 kfrt_real_name(vr[i]), t);
      return fmi2Error;
    }
    value[i] = s;
  }
  return fmi2OK;
}

#define STATUS_STATES (CS | KF_STEP_COMPLETE | KF_STEP_IN_PROGRESS | KF_STEP_FAILED | KF_TERMINATED)

static fmi2Status not_available(kf_inst* m, const char* fn, fmi2StatusKind s) {
  kfrt_log(m, fmi2Discard, KF_LOG_STATUS_DISCARD, "%s: no status of kind %d here", fn, (int)s);
  return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value) {
  static const char fn[] = "fmi2GetStatus";
  kf_inst* m = kfrt_enter(c, fn, STATUS_STATES);
  if (!m) return fmi2Error;
  if (!value) {
    kfrt_error(m, "%s: value is NULL", fn);
    return fmi2Error;
  }
  if (s != fmi2DoStepStatus) return not_available(m, fn, s);
  /* the step is never pending: the status of the last fmi2DoStep is final */
  if (!m->have_step) {
    kfrt_log(m, fmi2Discard, KF_LOG_STATUS_DISCARD, "%s: no fmi2DoStep yet", fn);
    return fmi2Discard;
  }
  *value = m->last_step_status;
  return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value) {
  static const char fn[] = "fmi2GetRealStatus";
  kf_inst* m = kfrt_enter(c, fn, STATUS_STATES);
  if (!m) return fmi2Error;
  if (!value) {
    kfrt_error(m, "%s: value is NULL", fn);
    return fmi2Error;
  }
  if (s != fmi2LastSuccessfulTime) return not_available(m, fn, s);
  *value = m->last_ok_time;
  return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* value) {
  static const char fn[] = "fmi2GetIntegerStatus";
  kf_inst* m = kfrt_enter(c, fn, STATUS_STATES);
  if (!m) return fmi2Error;
  if (!value) {
    kfrt_error(m, "%s: value is NULL", fn);
    return fmi2Error;
  }
  return not_available(m, fn, s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value) {
  static const char fn[] = "fmi2GetBooleanStatus";
  kf_inst* m = kfrt_enter(c, fn, STATUS_STATES);
  if (!m) return fmi2Error;
  if (!value) {
    kfrt_error(m, "%s: value is NULL", fn);
    return fmi2Error;
  }
  if (s != fmi2Terminated) return not_available(m, fn, s);
  /* the model never asks to end the simulation; a Discard means "try a smaller step" */
  *value = fmi2False;
  return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* value) {
  static const char fn[] = "fmi2GetStringStatus";
  kf_inst* m = kfrt_enter(c, fn, STATUS_STATES);
  if (!m) return fmi2Error;
  if (!value) {
    kfrt_error(m, "%s: value is NULL", fn);
    return fmi2Error;
  }
  /* fmi2PendingStatus describes a running asynchronous step, and there never is one */
  *value = "";
  return not_available(m, fn, s);
}
