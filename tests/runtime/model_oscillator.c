/* model_oscillator.c -- a hand-written linear model behind kf_model.h with a closed-form
 * solution, for the runtime's accuracy and event tests.
 *
 * A damped oscillator whose stiffness differs on the two sides of x = 0 (one event
 * indicator, z = x), forced by an input F:
 *
 *   x' = v
 *   v' = F - 2 zeta w v - w^2 x,   w = x > 0 ? w_pos : w_neg
 *
 * With w_pos = w_neg it is the plain damped oscillator. Past t = t_nan the derivatives are
 * NaN: the tests use it to provoke a non-finite model in the middle of a step.
 * outputs: x, v.
 */
#include <math.h>

#include "kf_model.h"

const int kf_nx = 2;
const int kf_np = 4;
const int kf_ni = 1;
const int kf_ny = 2;
const int kf_nc = 2;
/* built with KF_OSC_NO_EVENTS the indicator is left out (w_pos = w_neg then, as the tests
 * use it): a model without events, whose new-input steps the runtime's own Runge-Kutta loop
 * takes (kf_rt_cs.c) */
#ifdef KF_OSC_NO_EVENTS
const int kf_nz = 0;
#else
const int kf_nz = 1;
#endif

const char kf_guid[] = "{6b616e65-666d-7500-0000-6f7363696c6c}";
const char kf_model_name[] = "oscillator";

const double kf_x_start[] = {1.0, 0.0};
const double kf_x_nominal[] = {1.0, 1.0};
const double kf_default_tolerance = 1e-6;
/* w_pos, w_neg, zeta, t_nan */
const double kf_p_start[] = {2.0, 2.0, 0.0, 1e30};
const double kf_in_start[] = {0.0};
const char* const kf_real_names[] = {"x",     "v",    "der(x)", "der(v)", "w_pos",
                                     "w_neg", "zeta", "t_nan",  "F",      "y_x", "y_v"};

int kf_constants(const double* p, double* c) {
  if (!(p[0] > 0.0) || !(p[1] > 0.0) || !(p[2] >= 0.0)) return 2;
  c[0] = p[0] * p[0];
  c[1] = p[1] * p[1];
  return 0;
}

void kf_derivatives(double t, const double* x, const double* p, const double* c,
                    const double* in, double* dx) {
  int pos = x[0] > 0.0;
  double w = pos ? p[0] : p[1], w2 = pos ? c[0] : c[1];
  dx[0] = x[1];
  dx[1] = in[0] - 2.0 * p[2] * w * x[1] - w2 * x[0];
  if (t > p[3]) dx[1] = NAN;
}

void kf_outputs(double t, const double* x, const double* p, const double* c, const double* in,
                double* y) {
  (void)t;
  (void)p;
  (void)c;
  (void)in;
  y[0] = x[0];
  y[1] = x[1];
}

void kf_event_indicators(double t, const double* x, const double* p, const double* c,
                         const double* in, double* z) {
  (void)t;
  (void)p;
  (void)c;
  (void)in;
  z[0] = x[0];
}

/* no states' manifold to project onto, no singular attitudes (kf_model.h) */
const int kf_nm = 0;
const double kf_margin_low = 0.0;
const char* const kf_margin_what[] = {0};
int kf_project(double* x, double tol) {
  (void)x;
  (void)tol;
  return 0;
}
void kf_margins(const double* x, double* margin) {
  (void)x;
  (void)margin;
}

void kf_jac_derivatives(double t, const double* x, const double* p, const double* c,
                        const double* in, double* dfdx, double* dfdin) {
  (void)t;
  (void)in;
  int pos = x[0] > 0.0;
  double w = pos ? p[0] : p[1], w2 = pos ? c[0] : c[1];
  dfdx[0] = 0.0;
  dfdx[1] = -w2;
  dfdx[2] = 1.0;
  dfdx[3] = -2.0 * p[2] * w;
  dfdin[0] = 0.0;
  dfdin[1] = 1.0;
}

void kf_jac_outputs(double t, const double* x, const double* p, const double* c,
                    const double* in, double* dydx, double* dydin) {
  (void)t;
  (void)x;
  (void)p;
  (void)c;
  (void)in;
  dydx[0] = 1.0;
  dydx[1] = 0.0;
  dydx[2] = 0.0;
  dydx[3] = 1.0;
  dydin[0] = 0.0;
  dydin[1] = 0.0;
}
