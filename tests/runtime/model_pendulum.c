/* model_pendulum.c -- a hand-written model behind kf_model.h, for the runtime's tests.
 *
 * A damped pendulum, angle q and rate u, driven by a torque tau at the pivot, with a stop at
 * q_stop that pushes back with stiffness k_stop (a piecewise force: one event indicator).
 *
 *   q' = u
 *   u' = -(g/L) sin q - d u + tau / L^2 - (q > q_stop ? k_stop (q - q_stop) : 0)
 *
 * outputs: angle = q, x = L sin q (horizontal position of the bob). L = 0 is accepted by
 * kf_constants on purpose: g/L is then infinite and the derivatives are not finite, which is
 * how the tests provoke a non-finite model; L < 0 is rejected.
 */
#include <math.h>

#include "kf_model.h"

const int kf_nx = 2;
const int kf_np = 5;
const int kf_ni = 1;
const int kf_ny = 2;
const int kf_nc = 2;
const int kf_nz = 1;

const char kf_guid[] = "{6b616e65-666d-7500-0000-70656e64756c}";
const char kf_model_name[] = "pendulum";

const double kf_x_start[] = {0.3, 3.0};
const double kf_x_nominal[] = {1.0, 1.0};
const double kf_default_tolerance = 1e-6;
/* L, d, g, q_stop, k_stop */
const double kf_p_start[] = {1.0, 0.1, 9.81, 0.8, 500.0};
const double kf_in_start[] = {0.0};
const char* const kf_real_names[] = {"q",  "u", "der(q)", "der(u)", "L",     "d",
                                     "g",  "q_stop", "k_stop", "tau", "angle", "x"};

int kf_constants(const double* p, double* c) {
  if (!(p[0] >= 0.0)) return 1;
  c[0] = p[2] / p[0];
  c[1] = 1.0 / (p[0] * p[0]);
  return 0;
}

void kf_derivatives(double t, const double* x, const double* p, const double* c,
                    const double* in, double* dx) {
  (void)t;
  double z = x[0] - p[3];
  double stop = z > 0.0 ? -p[4] * z : 0.0;
  dx[0] = x[1];
  dx[1] = -c[0] * sin(x[0]) - p[1] * x[1] + c[1] * in[0] + stop;
}

void kf_outputs(double t, const double* x, const double* p, const double* c, const double* in,
                double* y) {
  (void)t;
  (void)c;
  (void)in;
  y[0] = x[0];
  y[1] = p[0] * sin(x[0]);
}

void kf_event_indicators(double t, const double* x, const double* p, const double* c,
                         const double* in, double* z) {
  (void)t;
  (void)c;
  (void)in;
  z[0] = x[0] - p[3];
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
  double z = x[0] - p[3];
  dfdx[0] = 0.0;
  dfdx[1] = -c[0] * cos(x[0]) - (z > 0.0 ? p[4] : 0.0);
  dfdx[2] = 1.0;
  dfdx[3] = -p[1];
  dfdin[0] = 0.0;
  dfdin[1] = c[1];
}

void kf_jac_outputs(double t, const double* x, const double* p, const double* c,
                    const double* in, double* dydx, double* dydin) {
  (void)t;
  (void)c;
  (void)in;
  dydx[0] = 1.0;
  dydx[1] = p[0] * cos(x[0]);
  dydx[2] = 0.0;
  dydx[3] = 0.0;
  dydin[0] = 0.0;
  dydin[1] = 0.0;
}
