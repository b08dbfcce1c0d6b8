/* pd_controller.c -- the spacecraft's pointing controller as a model behind kf_model.h, for the
 * co-simulation tests (tests/cosim/): packaged with tests/fmu/fmu_pack.c into an FMU with the
 * same runtime as a generated model.
 *
 * No states (nx = 0): the outputs are a direct function of the inputs,
 *
 *   Tclock  = Kp_clock  (clock_setpoint  - clock_angle)  + Kd_clock  (0 - clock_rate)
 *   Tcamera = Kp_camera (camera_setpoint - camera_angle) + Kd_camera (0 - camera_rate)
 *
 * the PD law of models/satellite/README.md (3500 N.m/rad, 20 N.m.s/rad) with constant
 * set-points (parameters) and zero rate set-points.
 */
#include "kf_model.h"

const int kf_nx = 0;
const int kf_np = 6;
const int kf_ni = 4;
const int kf_ny = 2;
const int kf_nc = 0;
const int kf_nz = 0;

const char kf_guid[] = "{6b616e65-666d-7500-0000-706463746c30}";
const char kf_model_name[] = "pd_controller";

/* C has no empty arrays: the unused blocks hold one element */
const double kf_x_start[] = {0.0};
const double kf_x_nominal[] = {1.0};
const double kf_default_tolerance = 1e-6;
/* Kp_clock, Kd_clock, Kp_camera, Kd_camera, clock_setpoint, camera_setpoint */
const double kf_p_start[] = {3500.0, 20.0, 3500.0, 20.0, 0.0, 0.0};
const double kf_in_start[] = {0.0, 0.0, 0.0, 0.0};
const char* const kf_real_names[] = {
    "Kp_clock",    "Kd_clock",   "Kp_camera",    "Kd_camera",   "clock_setpoint", "camera_setpoint",
    "clock_angle", "clock_rate", "camera_angle", "camera_rate", "Tclock",         "Tcamera"};

int kf_constants(const double* p, double* c) {
  (void)c;
  /* a negative gain would make the loop unstable by design: refuse it */
  for (int i = 0; i < 4; i++)
    if (!(p[i] >= 0.0)) return 1;
  return 0;
}

void kf_derivatives(double t, const double* x, const double* p, const double* c, const double* in,
                    double* dx) {
  (void)t, (void)x, (void)p, (void)c, (void)in, (void)dx;
}

void kf_outputs(double t, const double* x, const double* p, const double* c, const double* in,
                double* y) {
  (void)t, (void)x, (void)c;
  y[0] = p[0] * (p[4] - in[0]) - p[1] * in[1];
  y[1] = p[2] * (p[5] - in[2]) - p[3] * in[3];
}

void kf_event_indicators(double t, const double* x, const double* p, const double* c,
                         const double* in, double* z) {
  (void)t, (void)x, (void)p, (void)c, (void)in, (void)z;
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
  (void)t, (void)x, (void)p, (void)c, (void)in, (void)dfdx, (void)dfdin;
}

/* dydin is 2 x 4, column-major */
void kf_jac_outputs(double t, const double* x, const double* p, const double* c, const double* in,
                    double* dydx, double* dydin) {
  (void)t, (void)x, (void)c, (void)in, (void)dydx;
  for (int i = 0; i < 8; i++) dydin[i] = 0.0;
  dydin[0 + 2 * 0] = -p[0];
  dydin[0 + 2 * 1] = -p[1];
  dydin[1 + 2 * 2] = -p[2];
  dydin[1 + 2 * 3] = -p[3];
}
