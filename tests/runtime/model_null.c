/* model_null.c -- the smallest model behind kf_model.h: one state that does not move
 * (x' = 0), nothing else. The benchmark steps it to measure what fmi2DoStep costs by itself. */
#include "kf_model.h"

const int kf_nx = 1;
const int kf_np = 0;
const int kf_ni = 0;
const int kf_ny = 0;
const int kf_nc = 0;
const int kf_nz = 0;

const char kf_guid[] = "{6b616e65-666d-7500-0000-6e756c6c0000}";
const char kf_model_name[] = "null";

/* C has no empty arrays: the unused blocks hold one element */
const double kf_x_start[] = {1.0};
const double kf_x_nominal[] = {1.0};
const double kf_default_tolerance = 1e-6;
const double kf_p_start[] = {0.0};
const double kf_in_start[] = {0.0};
const char* const kf_real_names[] = {"x", "der(x)"};

int kf_constants(const double* p, double* c) {
  (void)p;
  (void)c;
  return 0;
}

void kf_derivatives(double t, const double* x, const double* p, const double* c,
                    const double* in, double* dx) {
  (void)t;
  (void)x;
  (void)p;
  (void)c;
  (void)in;
  dx[0] = 0.0;
}

void kf_outputs(double t, const double* x, const double* p, const double* c, const double* in,
                double* y) {
  (void)t;
  (void)x;
  (void)p;
  (void)c;
  (void)in;
  (void)y;
}

void kf_event_indicators(double t, const double* x, const double* p, const double* c,
                         const double* in, double* z) {
  (void)t;
  (void)x;
  (void)p;
  (void)c;
  (void)in;
  (void)z;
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
  (void)x;
  (void)p;
  (void)c;
  (void)in;
  (void)dfdin;
  dfdx[0] = 0.0;
}

void kf_jac_outputs(double t, const double* x, const double* p, const double* c,
                    const double* in, double* dydx, double* dydin) {
  (void)t;
  (void)x;
  (void)p;
  (void)c;
  (void)in;
  (void)dydx;
  (void)dydin;
}
