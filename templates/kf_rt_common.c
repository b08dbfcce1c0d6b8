/* kf_rt_common.c -- the fmi2 functions common to Model Exchange and Co-Simulation: instance
 * life cycle, state machine, logging, variable access, directional derivatives. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "kf_rt.h"

/* ---- memory ---------------------------------------------------------------------------- */

void* kfrt_alloc(kf_inst* m, size_t n, size_t size) {
  /* zero-sized blocks still get an address, so "not allocated" stays distinguishable */
  void* p = m->cb.allocateMemory(n ? n : 1, size ? size : 1);
  if (!p) kfrt_error(m, "out of memory (%zu x %zu bytes)", n, size);
  return p;
}

void kfrt_free(kf_inst* m, void* p) {
  if (p) m->cb.freeMemory(p);
}

/* ---- logging --------------------------------------------------------------------------- */

int kfrt_log_on(const kf_inst* m, int category) {
  return m->cb.logger && (m->log_mask >> category & 1u);
}

/* the message goes to the importer as the logger's format string, so a '%' that came in
 * through a name or a formatted value is doubled: a printf-style logger prints it as is */
static void emit(const fmi2CallbackFunctions* cb, const char* instance, fmi2Status status,
                 int category, const char* fmt, va_list ap) {
  char raw[1024], esc[2048];
  vsnprintf(raw, sizeof raw, fmt, ap);
  size_t j = 0;
  for (size_t i = 0; raw[i] && j + 2 < sizeof esc; i++) {
    if (raw[i] == '%') esc[j++] = '%';
    esc[j++] = raw[i];
  }
  esc[j] = 0;
  cb->logger(cb->componentEnvironment, instance, status, kf_log_category_name(category), esc);
}

void kfrt_log(kf_inst* m, fmi2Status status, int category, const char* fmt, ...) {
  if (!m->cb.logger) return;
  if (status < fmi2Error && !(m->log_mask >> category & 1u)) return;
  va_list ap;
  va_start(ap, fmt);
  emit(&m->cb, m->name, status, category, fmt, ap);
  va_end(ap);
}

/* before an instance exists (fmi2Instantiate's own checks) */
static void boot_error(const fmi2CallbackFunctions* cb, const char* instance, const char* fmt,
                       ...) {
  if (!cb || !cb->logger) return;
  va_list ap;
  va_start(ap, fmt);
  emit(cb, instance ? instance : "?", fmi2Error, KF_LOG_STATUS_ERROR, fmt, ap);
  va_end(ap);
}

const char* kfrt_state_name(int state) {
  switch (state) {
    case KF_INSTANTIATED: return "Instantiated";
    case KF_INIT_MODE: return "Initialization Mode";
    case KF_EVENT_MODE: return "Event Mode";
    case KF_CT_MODE: return "Continuous-Time Mode";
    case KF_STEP_COMPLETE: return "Step Complete";
    case KF_STEP_IN_PROGRESS: return "Step In Progress";
    case KF_STEP_FAILED: return "Step Failed";
    case KF_STEP_CANCELED: return "Step Canceled";
    case KF_TERMINATED: return "Terminated";
    case KF_ERROR: return "Error";
    case KF_FATAL: return "Fatal";
    default: return "?";
  }
}

const char* kfrt_real_name(unsigned vr) {
  if (vr < (unsigned)kf_nreal) return kf_real_names[vr];
  if (vr == (unsigned)KF_VR_MAX_STEP) return KF_MAX_STEP_NAME;
  return "?";
}

kf_inst* kfrt_enter(fmi2Component c, const char* fn, int mask) {
  kf_inst* m = (kf_inst*)c;
  /* nothing to log to without an instance */
  if (!m || m->magic != KF_INST_MAGIC) return NULL;
  if ((mask & KF_ONLY_ME) && m->type != fmi2ModelExchange) {
    kfrt_error(m, "%s: a Model Exchange function, called on a Co-Simulation instance", fn);
    return NULL;
  }
  if ((mask & KF_ONLY_CS) && m->type != fmi2CoSimulation) {
    kfrt_error(m, "%s: a Co-Simulation function, called on a Model Exchange instance", fn);
    return NULL;
  }
  if (!(m->state & mask)) {
    kfrt_error(m, "%s: not allowed in state %s", fn, kfrt_state_name(m->state));
    return NULL;
  }
  if (m->log_mask >> KF_LOG_ALL & 1u) kfrt_log(m, fmi2OK, KF_LOG_ALL, "%s", fn);
  return m;
}

#define NULL_ARG(m, fn, ptr)                                          \
  ((ptr) == NULL ? (kfrt_error((m), "%s: %s is NULL", (fn), #ptr), 1) : 0)

/* ---- model evaluation ------------------------------------------------------------------ */

int kfrt_all_finite(const double* v, int n, int* first_bad) {
  for (int i = 0; i < n; i++) {
    if (!isfinite(v[i])) {
      if (first_bad) *first_bad = i;
      return 0;
    }
  }
  return 1;
}

void kfrt_check_margins(kf_inst* m, const char* fn) {
  if (kf_nm == 0) return;
  kf_margins(m->x, m->margin);
  for (int i = 0; i < kf_nm; i++) {
    const double g = m->margin[i];
    if (g < kf_margin_low && !m->margin_near[i]) {
      m->margin_near[i] = 1;
      kfrt_log(m, fmi2Warning, KF_LOG_STATUS_WARNING, "%s: at t = %.17g %s (margin %.3g)", fn,
               m->t, kf_margin_what[i], g);
    } else if (g >= 1.5 * kf_margin_low) {
      m->margin_near[i] = 0; /* out of the margin, with some room: the next entry warns again */
    }
  }
}

void kfrt_touch(kf_inst* m) { m->dx_ok = m->y_ok = m->z_ok = 0; }

int kfrt_constants(kf_inst* m, const char* fn) {
  if (!m->c_dirty) return 1;
  int rc = kf_constants(m->p, m->c);
  if (rc) {
    kfrt_error(m, "%s: the parameters are invalid (the model's kf_constants returned %d)", fn,
               rc);
    return 0;
  }
  m->c_dirty = 0;
  return 1;
}

int kfrt_eval_dx(kf_inst* m, const char* fn) {
  if (m->dx_ok) return 1;
  if (!kfrt_constants(m, fn)) return 0;
  kf_derivatives(m->t, m->x, m->p, m->c, kfrt_inputs(m, m->t), m->dx);
  int bad;
  if (!kfrt_all_finite(m->dx, kf_nx, &bad)) {
    kfrt_error(m, "%s: derivative %s is not finite (%g) at t = %.17g", fn,
               kf_real_names[kf_vr_dx + bad], m->dx[bad], m->t);
    return 0;
  }
  m->dx_ok = 1;
  return 1;
}

int kfrt_eval_y(kf_inst* m, const char* fn) {
  if (m->y_ok) return 1;
  if (!kfrt_constants(m, fn)) return 0;
  kf_outputs(m->t, m->x, m->p, m->c, kfrt_inputs(m, m->t), m->y);
  int bad;
  if (!kfrt_all_finite(m->y, kf_ny, &bad)) {
    kfrt_error(m, "%s: output %s is not finite (%g) at t = %.17g", fn,
               kf_real_names[kf_vr_y + bad], m->y[bad], m->t);
    return 0;
  }
  m->y_ok = 1;
  return 1;
}

int kfrt_eval_z(kf_inst* m, const char* fn) {
  if (m->z_ok) return 1;
  if (!kfrt_constants(m, fn)) return 0;
  if (kf_nz > 0) kf_event_indicators(m->t, m->x, m->p, m->c, kfrt_inputs(m, m->t), m->z);
  int bad;
  if (!kfrt_all_finite(m->z, kf_nz, &bad)) {
    kfrt_error(m, "%s: event indicator %d is not finite (%g) at t = %.17g", fn, bad, m->z[bad],
               m->t);
    return 0;
  }
  m->z_ok = 1;
  return 1;
}

double kfrt_default_tolerance(void) {
  const double tol = kf_default_tolerance;
  return tol > 0.0 && tol < 1.0 ? tol : KF_DEFAULT_TOLERANCE;
}

const double* kfrt_inputs(kf_inst* m, double t) {
  if (!m->in_poly) return m->in;
  for (int i = 0; i < kf_ni; i++) {
    const double s = t - m->in_t0[i];
    m->in_t[i] = m->in[i] + s * (m->in_d1[i] + 0.5 * s * m->in_d2[i]);
  }
  return m->in_t;
}

void kfrt_set_start_values(kf_inst* m) {
  for (int i = 0; i < kf_nreal; i++) m->r[i] = 0.0;
  for (int i = 0; i < kf_nx; i++) m->x[i] = kf_x_start[i];
  for (int i = 0; i < kf_np; i++) m->p[i] = kf_p_start[i];
  for (int i = 0; i < kf_ni; i++) {
    m->in[i] = kf_in_start[i];
    m->in_d1[i] = m->in_d2[i] = m->in_t0[i] = 0.0;
  }
  m->in_poly = 0;
  m->r[KF_VR_MAX_STEP] = KF_MAX_STEP_START;
  m->solver = KF_SOLVER_START;
  m->t = 0.0;
  m->tol_defined = 0;
  m->rtol = kfrt_default_tolerance();
  m->start_time = 0.0;
  m->stop_defined = 0;
  m->stop_time = 0.0;
  m->c_dirty = 1;
  kfrt_touch(m);
  for (int i = 0; i < kf_nm; i++) m->margin_near[i] = 0;
  m->cv_reinit = 1;
  m->cv_inputs_only = 0;
  m->cv_maxstep_dirty = 1;
  m->last_ok_time = 0.0;
  m->last_step_status = fmi2OK;
  m->have_step = 0;
  m->new_inputs = 0;
  m->ark_stiff = 0;
  m->erk_raised = 0;
  kfrt_erk_window_forget(m);
  m->stiff_next = 0;
  m->adams_stiff = 0;
  m->erk_warned = 0;
  m->rk4_h = 0.0;
  m->rk4_phash = 0;
  m->check_next = 0;
  m->n_cv_steps = 0;
}

/* the explicit method's order choice starts a new window (at a reset, and on both sides of an
 * FMU state): a trial in progress ends, keeping the order it tried, and the first window is
 * skipped, since the first step size is a guess */
void kfrt_erk_window_forget(kf_inst* m) {
  m->erk_n = 0;
  m->erk_evals = 0;
  m->erk_base = 0.0;
  m->erk_hold = KF_ERK_WINDOW;
}

/* ---- instance life cycle --------------------------------------------------------------- */

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

static void free_instance(kf_inst* m) {
  kfrt_cs_destroy(m);
  kfrt_free(m, m->x_step);
  kfrt_free(m, m->in_d1);
  kfrt_free(m, m->dydin);
  kfrt_free(m, m->dydx);
  kfrt_free(m, m->dfdin);
  kfrt_free(m, m->dfdx);
  kfrt_free(m, m->jac_cache);
  kfrt_free(m, m->z);
  kfrt_free(m, m->margin);
  kfrt_free(m, m->margin_near);
  kfrt_free(m, m->c);
  kfrt_free(m, m->r);
  kfrt_free(m, m->name);
  m->magic = 0;
  fmi2CallbackFreeMemory release = m->cb.freeMemory;
  release(m);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions* functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
  (void)fmuResourceLocation;
  (void)visible;
  if (!functions) return NULL;
  if (!functions->allocateMemory || !functions->freeMemory) {
    boot_error(functions, instanceName,
               "fmi2Instantiate: allocateMemory and freeMemory callbacks are required");
    return NULL;
  }
  if (!instanceName || !instanceName[0]) {
    boot_error(functions, instanceName, "fmi2Instantiate: instanceName is NULL or empty");
    return NULL;
  }
  if (!fmuGUID || strcmp(fmuGUID, kf_guid) != 0) {
    boot_error(functions, instanceName,
               "fmi2Instantiate: GUID \"%s\" does not match this FMU's \"%s\" (%s)",
               fmuGUID ? fmuGUID : "(null)", kf_guid, kf_model_name);
    return NULL;
  }
  if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
    boot_error(functions, instanceName, "fmi2Instantiate: unknown fmuType %d", (int)fmuType);
    return NULL;
  }

  kf_inst* m = (kf_inst*)functions->allocateMemory(1, sizeof(kf_inst));
  if (!m) {
    boot_error(functions, instanceName, "fmi2Instantiate: out of memory");
    return NULL;
  }
  memset(m, 0, sizeof *m);
  m->magic = KF_INST_MAGIC;
  m->cb = *functions;
  m->type = fmuType;
  m->state = KF_INSTANTIATED;
  m->log_mask = (1u << KF_LOG_STATUS_WARNING) | (1u << KF_LOG_STATUS_DISCARD) |
                (1u << KF_LOG_STATUS_ERROR) | (1u << KF_LOG_STATUS_FATAL) |
                (1u << KF_LOG_STATUS_PENDING);
  if (loggingOn) m->log_mask = (1u << KF_NLOG) - 1u;

  size_t len = strlen(instanceName);
  /* until the name is copied, messages name the caller's string */
  m->name = (char*)instanceName;
  char* name = (char*)kfrt_alloc(m, len + 1, 1);
  if (!name) {
    m->name = NULL;
    free_instance(m);
    return NULL;
  }
  memcpy(name, instanceName, len + 1);
  m->name = name;

  const size_t nx = (size_t)kf_nx, ni = (size_t)kf_ni, ny = (size_t)kf_ny;
  m->r = (double*)kfrt_alloc(m, (size_t)kf_nreal + 1, sizeof(double));
  m->c = (double*)kfrt_alloc(m, (size_t)kf_nc, sizeof(double));
  m->z = (double*)kfrt_alloc(m, (size_t)kf_nz, sizeof(double));
  m->dfdx = (double*)kfrt_alloc(m, nx * nx, sizeof(double));
  m->jac_cache = (double*)kfrt_alloc(m, nx * nx, sizeof(double));
  m->dfdin = (double*)kfrt_alloc(m, nx * ni, sizeof(double));
  m->dydx = (double*)kfrt_alloc(m, ny * nx, sizeof(double));
  m->dydin = (double*)kfrt_alloc(m, ny * ni, sizeof(double));
  m->x_step = (double*)kfrt_alloc(m, nx, sizeof(double));
  m->in_d1 = (double*)kfrt_alloc(m, 4 * ni + 2 * ny + 4 * nx + 1, sizeof(double));
  m->margin = (double*)kfrt_alloc(m, (size_t)kf_nm + 1, sizeof(double));
  m->margin_near = (unsigned char*)kfrt_alloc(m, (size_t)kf_nm + 1, 1);
  if (!m->r || !m->c || !m->z || !m->dfdx || !m->jac_cache || !m->dfdin || !m->dydx || !m->dydin || !m->x_step ||
      !m->in_d1 || !m->margin || !m->margin_near) {
    free_instance(m);
    return NULL;
  }
  m->x = m->r + kf_vr_x;
  m->dx = m->r + kf_vr_dx;
  m->p = m->r + kf_vr_p;
  m->in = m->r + kf_vr_in;
  m->y = m->r + kf_vr_y;
  m->in_d2 = m->in_d1 + ni;
  m->in_t0 = m->in_d2 + ni;
  m->in_t = m->in_t0 + ni;
  m->y_fd = m->in_t + ni;
  m->rk_work = m->y_fd + 2 * ny;
  kfrt_set_start_values(m);

  if (fmuType == fmi2CoSimulation && !kfrt_cs_create(m)) {
    free_instance(m);
    return NULL;
  }
  kfrt_log(m, fmi2OK, KF_LOG_ALL, "fmi2Instantiate: %s (%s), kanefmu runtime %s",
           fmuType == fmi2CoSimulation ? "Co-Simulation" : "Model Exchange", kf_model_name,
           KF_RUNTIME_VERSION);
  return m;
}

void fmi2FreeInstance(fmi2Component c) {
  kf_inst* m = kfrt_enter(c, "fmi2FreeInstance", KF_LIVE_STATES);
  if (m) free_instance(m);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
  static const char fn[] = "fmi2SetDebugLogging";
  kf_inst* m = kfrt_enter(c, fn, KF_ANY_STATE);
  if (!m) return fmi2Error;
  unsigned all = (1u << KF_NLOG) - 1u;
  if (nCategories == 0) {
    m->log_mask = loggingOn ? all : 0u;
    return fmi2OK;
  }
  if (NULL_ARG(m, fn, categories)) return fmi2Error;
  /* check them all first: an unknown category changes nothing */
  unsigned bits = 0;
  for (size_t i = 0; i < nCategories; i++) {
    const char* cat = categories[i];
    int found = -1;
    for (int k = 0; cat && k < KF_NLOG; k++)
      if (strcmp(cat, kf_log_category_name(k)) == 0) found = k;
    if (found < 0) {
      kfrt_error(m, "%s: unknown log category \"%s\"", fn, cat ? cat : "(null)");
      return fmi2Error;
    }
    bits |= found == KF_LOG_ALL ? all : 1u << found;
  }
  m->log_mask = loggingOn ? (m->log_mask | bits) : (m->log_mask & ~bits);
  return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime) {
  static const char fn[] = "fmi2SetupExperiment";
  kf_inst* m = kfrt_enter(c, fn, KF_INSTANTIATED);
  if (!m) return fmi2Error;
  if (toleranceDefined && !(isfinite(tolerance) && tolerance > 0.0)) {
    kfrt_error(m, "%s: tolerance %g is not a positive number", fn, tolerance);
    return fmi2Error;
  }
  if (!isfinite(startTime)) {
    kfrt_error(m, "%s: startTime %g is not finite", fn, startTime);
    return fmi2Error;
  }
  if (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime)) {
    kfrt_error(m, "%s: stopTime %g is not a time at or after startTime %g", fn, stopTime,
               startTime);
    return fmi2Error;
  }
  m->tol_defined = toleranceDefined ? 1 : 0;
  m->rtol = toleranceDefined ? tolerance : kfrt_default_tolerance();
  m->start_time = startTime;
  m->stop_defined = stopTimeDefined ? 1 : 0;
  m->stop_time = stopTime;
  m->t = startTime;
  kfrt_touch(m);
  return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
  kf_inst* m = kfrt_enter(c, "fmi2EnterInitializationMode", KF_INSTANTIATED);
  if (!m) return fmi2Error;
  m->t = m->start_time;
  kfrt_touch(m);
  m->state = KF_INIT_MODE;
  return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  static const char fn[] = "fmi2ExitInitializationMode";
  kf_inst* m = kfrt_enter(c, fn, KF_INIT_MODE);
  if (!m) return fmi2Error;
  /* invalid parameters are reported here, while they can still be corrected */
  if (!kfrt_constants(m, fn)) return fmi2Error;
  if (m->type == fmi2ModelExchange) {
    m->state = KF_EVENT_MODE;
  } else {
    m->state = KF_STEP_COMPLETE;
    m->cv_reinit = 1;
    m->cv_inputs_only = 0;
    m->last_ok_time = m->t;
    m->last_step_status = fmi2OK;
    m->have_step = 0;
  }
  return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
  kf_inst* m = kfrt_enter(c, "fmi2Terminate",
                          KF_EVENT_MODE | KF_CT_MODE | KF_STEP_COMPLETE | KF_STEP_FAILED);
  if (!m) return fmi2Error;
  m->state = KF_TERMINATED;
  return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
  kf_inst* m = kfrt_enter(c, "fmi2Reset", KF_LIVE_STATES);
  if (!m) return fmi2Error;
  /* the logging settings stay; everything else is as after fmi2Instantiate. The CVODE memory
   * goes, since tolerance and solver may be set anew */
  kfrt_cs_forget(m);
  kfrt_set_start_values(m);
  m->state = KF_INSTANTIATED;
  return fmi2OK;
}

/* ---- variable access ------------------------------------------------------------------- */

#define GET_STATES                                                                      \
  (KF_INIT_MODE | KF_EVENT_MODE | KF_CT_MODE | KF_STEP_COMPLETE | KF_STEP_FAILED |     \
   KF_STEP_CANCELED | KF_TERMINATED | KF_ERROR)

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
  static const char fn[] = "fmi2GetReal";
  kf_inst* m = kfrt_enter(c, fn, GET_STATES);
  if (!m) return fmi2Error;
  if (nvr == 0) return fmi2OK;
  if (NULL_ARG(m, fn, vr) || NULL_ARG(m, fn, value)) return fmi2Error;
  int need_dx = 0, need_y = 0;
  for (size_t i = 0; i < nvr; i++) {
    unsigned v = vr[i];
    if (v > (unsigned)KF_VR_MAX_STEP) {
      kfrt_error(m, "%s: value reference %u is not a Real variable (0..%d)", fn, v,
                 KF_VR_MAX_STEP);
      return fmi2Error;
    }
    if (v >= (unsigned)kf_vr_dx && v < (unsigned)kf_vr_p) need_dx = 1;
    if (v >= (unsigned)kf_vr_y && v < (unsigned)kf_nreal) need_y = 1;
  }
  if (need_dx && !kfrt_eval_dx(m, fn)) return fmi2Error;
  if (need_y && !kfrt_eval_y(m, fn)) return fmi2Error;
  for (size_t i = 0; i < nvr; i++) value[i] = m->r[vr[i]];
  return fmi2OK;
}

/* which states may set a Real: states as start values; parameters (tunable) also in Event
 * Mode and between steps; inputs whenever the interface has them as inputs */
static int real_settable(const kf_inst* m, unsigned v) {
  const int s = m->state, me = m->type == fmi2ModelExchange;
  if (v < (unsigned)kf_vr_dx) return s & (KF_INSTANTIATED | KF_INIT_MODE);
  if (v < (unsigned)kf_vr_p) return 0;
  if (v < (unsigned)kf_vr_in || v == (unsigned)KF_VR_MAX_STEP)
    return s & (KF_INSTANTIATED | KF_INIT_MODE | (me ? KF_EVENT_MODE : KF_STEP_COMPLETE));
  if (v < (unsigned)kf_vr_y)
    return s & (KF_INSTANTIATED | KF_INIT_MODE |
                (me ? (KF_EVENT_MODE | KF_CT_MODE) : KF_STEP_COMPLETE));
  return 0;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
  static const char fn[] = "fmi2SetReal";
  kf_inst* m = kfrt_enter(c, fn,
                          KF_INSTANTIATED | KF_INIT_MODE | KF_EVENT_MODE | KF_CT_MODE |
                              KF_STEP_COMPLETE);
  if (!m) return fmi2Error;
  if (nvr == 0) return fmi2OK;
  if (NULL_ARG(m, fn, vr) || NULL_ARG(m, fn, value)) return fmi2Error;
  /* all or nothing: every element is checked before any is set */
  for (size_t i = 0; i < nvr; i++) {
    unsigned v = vr[i];
    if (v > (unsigned)KF_VR_MAX_STEP) {
      kfrt_error(m, "%s: value reference %u is not a Real variable (0..%d)", fn, v,
                 KF_VR_MAX_STEP);
      return fmi2Error;
    }
    if (!real_settable(m, v)) {
      kfrt_error(m, "%s: %s (vr %u) cannot be set in state %s", fn, kfrt_real_name(v), v,
                 kfrt_state_name(m->state));
      return fmi2Error;
    }
    if (!isfinite(value[i])) {
      kfrt_error(m, "%s: value %g for %s is not finite", fn, value[i], kfrt_real_name(v));
      return fmi2Error;
    }
    if (v == (unsigned)KF_VR_MAX_STEP && value[i] < 0.0) {
      kfrt_error(m, "%s: %s = %g is negative", fn, KF_MAX_STEP_NAME, value[i]);
      return fmi2Error;
    }
    if (v == (unsigned)KF_VR_MAX_STEP && value[i] > 0.0 && value[i] < KF_MAX_STEP_MIN) {
      kfrt_error(m, "%s: %s = %g is below the smallest step, %g s (0 means no limit)", fn,
                 KF_MAX_STEP_NAME, value[i], KF_MAX_STEP_MIN);
      return fmi2Error;
    }
  }
  for (size_t i = 0; i < nvr; i++) {
    unsigned v = vr[i];
    /* a value for an input replaces its polynomial (fmi2SetRealInputDerivatives) */
    if (m->in_poly && v >= (unsigned)kf_vr_in && v < (unsigned)kf_vr_y) {
      const int k = (int)v - kf_vr_in;
      if (m->in_d1[k] != 0.0 || m->in_d2[k] != 0.0) {
        m->in_d1[k] = m->in_d2[k] = 0.0;
        kfrt_touch(m);
        if (!m->cv_reinit) m->cv_inputs_only = 1;
        m->new_inputs = 1;
        m->cv_reinit = 1;
      }
    }
    /* an unchanged value (same bits) changes nothing: CVODE need not restart */
    if (memcmp(&m->r[v], &value[i], sizeof(double)) == 0) continue;
    m->r[v] = value[i];
    if (v == (unsigned)KF_VR_MAX_STEP) {
      /* CVODE applies a new largest step only at its next step size change, which may be
       * long in coming: a restart applies it at once */
      m->cv_maxstep_dirty = 1;
      m->cv_reinit = 1;
      m->cv_inputs_only = 0;
      continue;
    }
    if (v >= (unsigned)kf_vr_p && v < (unsigned)kf_vr_in) m->c_dirty = 1;
    kfrt_touch(m);
    /* CVODE restarts from the communication point with the new value; after a change of the
     * inputs alone its first Jacobian may be the last one (kf_rt_cs.c) */
    if (!m->cv_reinit) m->cv_inputs_only = 1;
    if (v < (unsigned)kf_vr_in || v >= (unsigned)kf_vr_y) m->cv_inputs_only = 0;
    else m->new_inputs = 1;
    m->cv_reinit = 1;
  }
  return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
  static const char fn[] = "fmi2GetInteger";
  kf_inst* m = kfrt_enter(c, fn, GET_STATES);
  if (!m) return fmi2Error;
  if (nvr == 0) return fmi2OK;
  if (NULL_ARG(m, fn, vr) || NULL_ARG(m, fn, value)) return fmi2Error;
  for (size_t i = 0; i < nvr; i++) {
    if (vr[i] != KF_IVR_SOLVER) {
      kfrt_error(m, "%s: value reference %u is not an Integer variable", fn, vr[i]);
      return fmi2Error;
    }
  }
  for (size_t i = 0; i < nvr; i++) value[i] = m->solver;
  return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
  static const char fn[] = "fmi2SetInteger";
  kf_inst* m =
      kfrt_enter(c, fn, KF_INSTANTIATED | KF_INIT_MODE | KF_EVENT_MODE | KF_STEP_COMPLETE);
  if (!m) return fmi2Error;
  if (nvr == 0) return fmi2OK;
  if (NULL_ARG(m, fn, vr) || NULL_ARG(m, fn, value)) return fmi2Error;
  for (size_t i = 0; i < nvr; i++) {
    if (vr[i] != KF_IVR_SOLVER) {
      kfrt_error(m, "%s: value reference %u is not an Integer variable", fn, vr[i]);
      return fmi2Error;
    }
    if (!(m->state & (KF_INSTANTIATED | KF_INIT_MODE))) {
      kfrt_error(m, "%s: %s is a fixed parameter and cannot be set in state %s", fn,
                 KF_SOLVER_NAME, kfrt_state_name(m->state));
      return fmi2Error;
    }
    if (value[i] < KF_SOLVER_BDF || value[i] > KF_SOLVER_RK4) {
      kfrt_error(m, "%s: %s = %d is not one of %d (BDF), %d (Adams), %d (automatic), "
                 "%d (explicit Runge-Kutta), %d (implicit Runge-Kutta), %d (fixed-step RK4)",
                 fn, KF_SOLVER_NAME, value[i], KF_SOLVER_BDF, KF_SOLVER_ADAMS, KF_SOLVER_AUTO,
                 KF_SOLVER_ERK, KF_SOLVER_DIRK, KF_SOLVER_RK4);
      return fmi2Error;
    }
  }
  for (size_t i = 0; i < nvr; i++) m->solver = value[i];
  return fmi2OK;
}

/* the model has no Boolean or String variables: any value reference is an error */
static fmi2Status no_variables(fmi2Component c, const char* fn, int mask,
                               const fmi2ValueReference vr[], size_t nvr, const void* value) {
  kf_inst* m = kfrt_enter(c, fn, mask);
  if (!m) return fmi2Error;
  if (nvr == 0) return fmi2OK;
  if (NULL_ARG(m, fn, vr) || NULL_ARG(m, fn, value)) return fmi2Error;
  kfrt_error(m, "%s: value reference %u: the model has no such variable", fn, vr[0]);
  return fmi2Error;
}

#define SET_STATES (KF_INSTANTIATED | KF_INIT_MODE | KF_EVENT_MODE | KF_STEP_COMPLETE)

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
  return no_variables(c, "fmi2GetBoolean", GET_STATES, vr, nvr, value);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
  return no_variables(c, "fmi2SetBoolean", SET_STATES, vr, nvr, value);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
  return no_variables(c, "fmi2GetString", GET_STATES, vr, nvr, value);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
  return no_variables(c, "fmi2SetString", SET_STATES, vr, nvr, value);
}

/* ---- directional derivatives ----------------------------------------------------------- */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
  static const char fn[] = "fmi2GetDirectionalDerivative";
  kf_inst* m = kfrt_enter(c, fn, GET_STATES);
  if (!m) return fmi2Error;
  if (nUnknown == 0) return fmi2OK;
  if (NULL_ARG(m, fn, vUnknown_ref) || NULL_ARG(m, fn, dvUnknown)) return fmi2Error;
  if (nKnown > 0 && (NULL_ARG(m, fn, vKnown_ref) || NULL_ARG(m, fn, dvKnown)))
    return fmi2Error;
  /* unknowns: derivatives or outputs; knowns: states or inputs */
  int need_f = 0, need_g = 0;
  for (size_t i = 0; i < nUnknown; i++) {
    unsigned v = vUnknown_ref[i];
    if (v >= (unsigned)kf_vr_dx && v < (unsigned)kf_vr_p) {
      need_f = 1;
    } else if (v >= (unsigned)kf_vr_y && v < (unsigned)kf_nreal) {
      need_g = 1;
    } else {
      kfrt_error(m, "%s: unknown vr %u (%s) is not a derivative or an output", fn, v,
                 kfrt_real_name(v));
      return fmi2Error;
    }
  }
  for (size_t j = 0; j < nKnown; j++) {
    unsigned v = vKnown_ref[j];
    int is_x = v < (unsigned)kf_vr_dx;
    int is_in = v >= (unsigned)kf_vr_in && v < (unsigned)kf_vr_y;
    if (!is_x && !is_in) {
      kfrt_error(m, "%s: known vr %u (%s) is not a state or an input", fn, v, kfrt_real_name(v));
      return fmi2Error;
    }
  }
  if (!kfrt_constants(m, fn)) return fmi2Error;
  const int nx = kf_nx, ny = kf_ny;
  const double* in = kfrt_inputs(m, m->t);
  if (need_f) kf_jac_derivatives(m->t, m->x, m->p, m->c, in, m->dfdx, m->dfdin);
  if (need_g) kf_jac_outputs(m->t, m->x, m->p, m->c, in, m->dydx, m->dydin);
  for (size_t i = 0; i < nUnknown; i++) {
    unsigned v = vUnknown_ref[i];
    int is_f = v < (unsigned)kf_vr_p;
    int row = is_f ? (int)v - kf_vr_dx : (int)v - kf_vr_y;
    int rows = is_f ? nx : ny;
    const double* jx = is_f ? m->dfdx : m->dydx;
    const double* ju = is_f ? m->dfdin : m->dydin;
    double s = 0.0;
    for (size_t j = 0; j < nKnown; j++) {
      unsigned k = vKnown_ref[j];
      double a = k < (unsigned)kf_vr_dx ? jx[row + rows * (int)k]
                                        : ju[row + rows * ((int)k - kf_vr_in)];
      if (!isfinite(a)) {
        kfrt_error(m, "%s: d %s / d %s is not finite (%g) at t = %.17g", fn, kfrt_real_name(v),
                   kfrt_real_name(k), a, m->t);
        return fmi2Error;
      }
      s += a * dvKnown[j];
    }
    dvUnknown[i] = s;
  }
  return fmi2OK;
}
