/* kf_rt_me.c -- the Model Exchange functions. The importer integrates; the runtime evaluates
 * the model at the time and states it is given. The model has no discrete states (a piecewise
 * expression is evaluated from the continuous states directly), so an event needs no update:
 * it only tells the importer's integrator to restart. */
#include <math.h>
#include <string.h>

#include "kf_rt.h"

#define ME (KF_ONLY_ME)

static int check_size(kf_inst* m, const char* fn, const char* what, size_t got, int want) {
  if (got != (size_t)want) {
    kfrt_error(m, "%s: %s is %zu, the model has %d", fn, what, got, want);
    return 0;
  }
  return 1;
}

fmi2Status fmi2EnterEventMode(fmi2Component c) {
  kf_inst* m = kfrt_enter(c, "fmi2EnterEventMode", ME | KF_EVENT_MODE | KF_CT_MODE);
  if (!m) return fmi2Error;
  if (m->state == KF_CT_MODE && kfrt_log_on(m, KF_LOG_EVENTS))
    kfrt_log(m, fmi2OK, KF_LOG_EVENTS, "fmi2EnterEventMode: event at t = %.17g", m->t);
  m->state = KF_EVENT_MODE;
  return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo* eventInfo) {
  static const char fn[] = "fmi2NewDiscreteStates";
  kf_inst* m = kfrt_enter(c, fn, ME | KF_EVENT_MODE);
  if (!m) return fmi2Error;
  if (!eventInfo) {
    kfrt_error(m, "%s: eventInfo is NULL", fn);
    return fmi2Error;
  }
  eventInfo->newDiscreteStatesNeeded = fmi2False;
  eventInfo->terminateSimulation = fmi2False;
  eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
  eventInfo->valuesOfContinuousStatesChanged = fmi2False;
  eventInfo->nextEventTimeDefined = fmi2False;
  eventInfo->nextEventTime = 0.0;
  return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
  kf_inst* m = kfrt_enter(c, "fmi2EnterContinuousTimeMode", ME | KF_EVENT_MODE);
  if (!m) return fmi2Error;
  m->state = KF_CT_MODE;
  return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean* enterEventMode,
                                       fmi2Boolean* terminateSimulation) {
  static const char fn[] = "fmi2CompletedIntegratorStep";
  (void)noSetFMUStatePriorToCurrentPoint;
  kf_inst* m = kfrt_enter(c, fn, ME | KF_CT_MODE);
  if (!m) return fmi2Error;
  if (!enterEventMode || !terminateSimulation) {
    kfrt_error(m, "%s: enterEventMode or terminateSimulation is NULL", fn);
    return fmi2Error;
  }
  *enterEventMode = fmi2False;
  *terminateSimulation = fmi2False;
  kfrt_check_margins(m, fn);
  return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
  static const char fn[] = "fmi2SetTime";
  kf_inst* m = kfrt_enter(c, fn, ME | KF_EVENT_MODE | KF_CT_MODE);
  if (!m) return fmi2Error;
  if (!isfinite(time)) {
    kfrt_error(m, "%s: time %g is not finite", fn, time);
    return fmi2Error;
  }
  /* no stopTime check here: variable-step integrators (fmpy's CVODE among them) evaluate
   * the model past the end and interpolate back; only fmi2DoStep enforces stopTime */
  if (time != m->t) {
    m->t = time;
    kfrt_touch(m);
  }
  return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
  static const char fn[] = "fmi2SetContinuousStates";
  kf_inst* m = kfrt_enter(c, fn, ME | KF_CT_MODE);
  if (!m) return fmi2Error;
  if (!check_size(m, fn, "nx", nx, kf_nx)) return fmi2Error;
  if (nx == 0) return fmi2OK;
  if (!x) {
    kfrt_error(m, "%s: x is NULL", fn);
    return fmi2Error;
  }
  int bad;
  if (!kfrt_all_finite(x, kf_nx, &bad)) {
    kfrt_error(m, "%s: state %s = %g is not finite", fn, kf_real_names[kf_vr_x + bad], x[bad]);
    return fmi2Error;
  }
  memcpy(m->x, x, nx * sizeof(double));
  kfrt_touch(m);
  return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
  static const char fn[] = "fmi2GetDerivatives";
  kf_inst* m = kfrt_enter(c, fn, ME | KF_EVENT_MODE | KF_CT_MODE | KF_TERMINATED | KF_ERROR);
  if (!m) return fmi2Error;
  if (!check_size(m, fn, "nx", nx, kf_nx)) return fmi2Error;
  if (nx == 0) return fmi2OK;
  if (!derivatives) {
    kfrt_error(m, "%s: derivatives is NULL", fn);
    return fmi2Error;
  }
  /* a non-finite derivative is reported, never handed out */
  if (!kfrt_eval_dx(m, fn)) return fmi2Error;
  memcpy(derivatives, m->dx, nx * sizeof(double));
  return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
  static const char fn[] = "fmi2GetEventIndicators";
  kf_inst* m = kfrt_enter(c, fn,
                          ME | KF_INIT_MODE | KF_EVENT_MODE | KF_CT_MODE | KF_TERMINATED |
                              KF_ERROR);
  if (!m) return fmi2Error;
  if (!check_size(m, fn, "ni", ni, kf_nz)) return fmi2Error;
  if (ni == 0) return fmi2OK;
  if (!eventIndicators) {
    kfrt_error(m, "%s: eventIndicators is NULL", fn);
    return fmi2Error;
  }
  if (!kfrt_eval_z(m, fn)) return fmi2Error;
  memcpy(eventIndicators, m->z, ni * sizeof(double));
  return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
  static const char fn[] = "fmi2GetContinuousStates";
  kf_inst* m = kfrt_enter(c, fn,
                          ME | KF_INIT_MODE | KF_EVENT_MODE | KF_CT_MODE | KF_TERMINATED |
                              KF_ERROR);
  if (!m) return fmi2Error;
  if (!check_size(m, fn, "nx", nx, kf_nx)) return fmi2Error;
  if (nx == 0) return fmi2OK;
  if (!x) {
    kfrt_error(m, "%s: x is NULL", fn);
    return fmi2Error;
  }
  memcpy(x, m->x, nx * sizeof(double));
  return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
  static const char fn[] = "fmi2GetNominalsOfContinuousStates";
  kf_inst* m = kfrt_enter(c, fn,
                          ME | KF_INSTANTIATED | KF_EVENT_MODE | KF_CT_MODE | KF_TERMINATED |
                              KF_ERROR);
  if (!m) return fmi2Error;
  if (!check_size(m, fn, "nx", nx, kf_nx)) return fmi2Error;
  if (nx == 0) return fmi2OK;
  if (!x_nominal) {
    kfrt_error(m, "%s: x_nominal is NULL", fn);
    return fmi2Error;
  }
  for (int i = 0; i < kf_nx; i++)
    x_nominal[i] = kf_x_nominal[i] != 0.0 ? fabs(kf_x_nominal[i]) : 1.0;
  return fmi2OK;
}
