/* mb/eval: the model's kinematic functions pos, vel and angvel, and dot, cross, mag over them,
 * as the formalism evaluates them in a model's outputs, against a pendulum's kinematics worked
 * out by hand: the bob at (-L sin q, 0, -L cos q), its velocity, the arm's angular velocity */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "mb/mb.h"
#include "model/model.h"

static const char* const MODEL =
    "<model name='kin'>\n"
    "  <parameter name='L' value='0.6'/>\n"
    "  <body name='arm' parent='N' mass='1' cm='0, 0, -L' inertia='0, 0, 0, 0, 0, 0'>\n"
    "    <rotation dofs='q' axes='2'/>\n"
    "  </body>\n"
    "  <output name='px' value='dot(pos(arm.cm), N.x)'/>\n"
    "  <output name='pz' value='dot(pos(arm.cm), N.z)'/>\n"
    "  <output name='vx' value='dot(vel(arm.cm), N.x)'/>\n"
    "  <output name='vz' value='dot(vel(arm.cm), N.z)'/>\n"
    "  <output name='w' value='dot(angvel(arm), N.y)'/>\n"
    "  <output name='r' value='mag(pos(arm.cm))'/>\n"
    "  <output name='h' value='dot(cross(pos(arm.cm), vel(arm.cm)), N.y)'/>\n"
    "  <output name='ax' value='dot(arm.x, N.x)'/>\n"
    "</model>\n";

int main(void) {
  base_diags d = {0};
  mdl_model* m = mdl_read_string(MODEL, "kin.xml", &d);
  mb_system* s = m ? mb_formulate(m, &d) : NULL;
  CHECK(s != NULL && d.nerrors == 0);
  if (!s) {
    base_diags_print(&d, stderr);
    base_diags_free(&d);
    mdl_free(m);
    CHECK_DONE();
  }
  CHECK(m->noutputs == 8);
  const double L = 0.6;
  static const double X[][2] = {{0.0, 1.0}, {0.4, -2.0}, {2.5, 0.3}, {-1.2, 0.0}};
  for (size_t k = 0; k < sizeof X / sizeof *X; k++) {
    double q = X[k][0], u = X[k][1], p[1] = {L}, in[1] = {0};
    sym_env e;
    memset(&e, 0, sizeof e);
    e.v[SYM_PARAM] = p;
    e.v[SYM_COORD] = &X[k][0];
    e.v[SYM_SPEED] = &X[k][1];
    e.v[SYM_INPUT] = in;
    double y[8];
    sym_eval_many(s->ctx, 8, s->outputs, &e, y);
    /* a positive turn about N.y takes -L N.z toward -N.x */
    CHECK_NEAR(y[0], -L * sin(q), 1e-15);
    CHECK_NEAR(y[1], -L * cos(q), 1e-15);
    CHECK_NEAR(y[2], -L * cos(q) * u, 1e-15);
    CHECK_NEAR(y[3], L * sin(q) * u, 1e-15);
    CHECK_NEAR(y[4], u, 1e-15);
    CHECK_NEAR(y[5], L, 1e-15);
    CHECK_NEAR(y[6], L * L * u, 1e-15); /* r x v about y: the angular momentum per unit mass */
    CHECK_NEAR(y[7], cos(q), 1e-15);
  }
  mb_free(s);
  mdl_free(m);
  base_diags_free(&d);
  CHECK_DONE();
}
