/* mb/formulate: Step 1 on the paper's spacecraft against its Table 2 (categories, composite
 * mass and mass center of the bus); Steps 2-3 on a planar double pendulum against its mass
 * matrix and accelerations worked out by hand; the elimination order of the mass-matrix solve
 * (a permutation whose fill, counted here on M's zero pattern, is the one reported and below
 * the natural order's); the listing names its sections */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "mb/mb.h"
#include "model/model.h"

static sym_env env_of(const mdl_model* m, double* p, const double* q, const double* u) {
  for (int k = 0; k < m->nparams; k++) p[k] = m->params[k].value;
  sym_env e;
  memset(&e, 0, sizeof e);
  e.v[SYM_PARAM] = p;
  e.v[SYM_COORD] = q;
  e.v[SYM_SPEED] = u;
  static const double zeros[64] = {0};
  e.v[SYM_INPUT] = zeros;
  return e;
}

static int body_index(const mb_system* s, const char* name) {
  for (int b = 0; b < s->nbodies; b++)
    if (!strcmp(s->bodies[b].name, name)) return b;
  return -1;
}

/* fill-in of eliminating a symmetric zero pattern in the given order (graph elimination) */
static int fill_of(int n, const char* nonzero, const int* order) {
  char* a = malloc((size_t)(n * n));
  memcpy(a, nonzero, (size_t)(n * n));
  char* done = calloc((size_t)n, 1);
  int fill = 0;
  for (int k = 0; k < n; k++) {
    int v = order[k];
    done[v] = 1;
    for (int i = 0; i < n; i++)
      for (int j = i + 1; j < n; j++)
        if (!done[i] && !done[j] && a[v * n + i] && a[v * n + j] && !a[i * n + j]) {
          a[i * n + j] = a[j * n + i] = 1;
          fill++;
        }
  }
  free(a);
  free(done);
  return fill;
}

static int speed_index(const mb_system* s, const char* name) {
  for (int i = 0; i < s->n; i++)
    if (!strcmp(s->u[i]->name, name)) return i;
  return -1;
}

/* The solve's choice of speeds: the bus's yaw rate with the clock's absolute spin (u_C + u_psi)
 * in place of its spin relative to the bus. Mc and fc are T^T M T and T^T f, formed here in
 * doubles from M and f; and the u' the solve gives satisfies M u' = f, at a state with every
 * coordinate and speed nonzero. */
static void check_combined_speeds(const mdl_model* m, const mb_system* s) {
  int n = s->n, psi = speed_index(s, "u_psi"), C = speed_index(s, "u_C"), found = 0;
  for (int c = 0; c < s->ncomb; c++)
    found |= s->comb[3 * c] == psi && s->comb[3 * c + 1] == C && s->comb[3 * c + 2] == -1;
  CHECK(psi >= 0 && C >= 0 && found);
  double p[64], q[10], u[10], M[100], f[10], Mc[100], fc[10];
  for (int k = 0; k < n; k++) {
    q[k] = 0.1 + 0.05 * k;
    u[k] = 0.3 - 0.07 * k;
  }
  sym_env e = env_of(m, p, q, u);
  for (int i = 0; i < n * n; i++) {
    M[i] = sym_eval(s->ctx, s->M[i], &e);
    Mc[i] = sym_eval(s->ctx, s->Mc[i], &e);
  }
  for (int i = 0; i < n; i++) {
    f[i] = sym_eval(s->ctx, s->f[i], &e);
    fc[i] = sym_eval(s->ctx, s->fc[i], &e);
  }
  /* T = T_1 T_2 ..., T_c = 1 + s e_j e_i^T; T^T M T and T^T f one combination at a time */
  for (int c = 0; c < s->ncomb; c++) {
    int i = s->comb[3 * c], j = s->comb[3 * c + 1], sg = s->comb[3 * c + 2];
    for (int k = 0; k < n; k++) M[k * n + i] += sg * M[k * n + j]; /* M T */
    for (int k = 0; k < n; k++) M[i * n + k] += sg * M[j * n + k]; /* T^T (M T) */
    f[i] += sg * f[j];
  }
  double scale = 0;
  for (int i = 0; i < n * n; i++) scale = fmax(scale, fabs(M[i]));
  for (int i = 0; i < n * n; i++) CHECK_NEAR(Mc[i], M[i], 1e-13 * scale);
  for (int i = 0; i < n; i++) CHECK_NEAR(fc[i], f[i], 1e-12 * (1 + fabs(f[i])));
  /* M u' = f with Kane's own M and f */
  double ud[10], r = 0, fmaxabs = 0;
  for (int i = 0; i < n; i++) ud[i] = sym_eval(s->ctx, s->udot[i], &e);
  for (int i = 0; i < n; i++) {
    double Mi = 0, fi = sym_eval(s->ctx, s->f[i], &e);
    for (int k = 0; k < n; k++) Mi += sym_eval(s->ctx, s->M[i * n + k], &e) * ud[k];
    r = fmax(r, fabs(Mi - fi));
    fmaxabs = fmax(fmaxabs, fabs(fi));
  }
  if (r > 1e-11 * fmaxabs) fprintf(stderr, "  M u' - f: %g (f up to %g)\n", r, fmaxabs);
  CHECK(fmaxabs > 0 && r <= 1e-11 * fmaxabs);
}

static void test_spacecraft(void) {
  base_diags d = {0};
  mdl_model* m = mdl_read_file("models/satellite/satellite.xml", &d);
  CHECK(m != NULL);
  mb_system* s = m ? mb_formulate(m, &d) : NULL;
  CHECK(s != NULL && d.nerrors == 0);
  if (!s) {
    base_diags_print(&d, stderr);
    base_diags_free(&d);
    mdl_free(m);
    return;
  }
  CHECK(s->n == 10);
  /* Table 2: translation and rotation categories */
  static const struct {
    const char* name;
    mb_trans_cat tr;
    mb_rot_cat rot;
  } table2[] = {{"bus", MB_TR_NONRECURSIVE, MB_ROT_NONRECURSIVE},
                {"clock", MB_TR_FIXED, MB_ROT_ROTOR},
                {"camera", MB_TR_RECURSIVE, MB_ROT_RECURSIVE},
                {"flex", MB_TR_FIXED, MB_ROT_ROTOR},
                {"boom", MB_TR_RECURSIVE, MB_ROT_RECURSIVE}};
  for (size_t i = 0; i < sizeof table2 / sizeof *table2; i++) {
    int b = body_index(s, table2[i].name);
    CHECK(b >= 0);
    if (b < 0) continue;
    if (s->bodies[b].trans_cat != table2[i].tr || s->bodies[b].rot_cat != table2[i].rot)
      fprintf(stderr, "  %s: categories %d %d\n", table2[i].name, s->bodies[b].trans_cat,
              s->bodies[b].rot_cat);
    CHECK(s->bodies[b].trans_cat == table2[i].tr);
    CHECK(s->bodies[b].rot_cat == table2[i].rot);
  }
  /* the clock's mass is lumped into the bus: M_B + M_C, mass center (0, 0, -P1) with
   * P1 = L2 M_C / (M_B + M_C), the clock's mass center 0.75 m below the bus's */
  int bus = body_index(s, "bus"), clock = body_index(s, "clock");
  double p[64], q[10] = {0}, u[10] = {0};
  sym_env e = env_of(m, p, q, u);
  if (bus >= 0 && clock >= 0) {
    CHECK(s->bodies[clock].fixed_into == bus);
    CHECK_NEAR(sym_eval(s->ctx, s->bodies[bus].composite_mass, &e), 410 + 6.8, 1e-14);
    CHECK_NEAR(sym_eval(s->ctx, s->bodies[bus].composite_cm[0], &e), 0.0, 1e-15);
    CHECK_NEAR(sym_eval(s->ctx, s->bodies[bus].composite_cm[1], &e), 0.0, 1e-15);
    CHECK_NEAR(sym_eval(s->ctx, s->bodies[bus].composite_cm[2], &e), -0.75 * 6.8 / 416.8, 1e-15);
  }

  /* the elimination order: a permutation; its fill counted on M's pattern is the reported one,
   * and less than the natural order gives */
  int n = s->n;
  char seen[10] = {0}, nonzero[100];
  int perm = 1, natural[10];
  for (int k = 0; k < n; k++) {
    natural[k] = k;
    if (s->order[k] < 0 || s->order[k] >= n || seen[s->order[k]]++) perm = 0;
  }
  CHECK(perm);
  int zeros = 0;
  for (int i = 0; i < n * n; i++) {
    zeros += sym_is_zero(s->M[i]);
    nonzero[i] = !sym_is_zero(s->Mc[i]); /* the fill is that of the matrix factored */
  }
  CHECK(zeros == s->nzeros && zeros > 0);
  if (perm) {
    int f = fill_of(n, nonzero, s->order), f0 = fill_of(n, nonzero, natural);
    if (f != s->fill || f >= f0) fprintf(stderr, "  fill %d (reported %d), natural %d\n", f, s->fill, f0);
    CHECK(f == s->fill);
    CHECK(f < f0); /* the spacecraft's M: 2 fill-ins in minimum-degree order, 5 in the natural */
  }
  check_combined_speeds(m, s);
  mb_free(s);
  mdl_free(m);
  base_diags_free(&d);
}

/* two links hinged about y, point masses at their ends, the second angle relative to the first */
static const char* const DOUBLE =
    "<model name='double'>\n"
    "  <parameter name='m1' value='1.5'/> <parameter name='m2' value='0.7'/>\n"
    "  <parameter name='L1' value='0.8'/> <parameter name='L2' value='0.5'/>\n"
    "  <parameter name='g' value='9.81'/>\n"
    "  <gravity vector='-g*N.z'/>\n"
    "  <body name='a' parent='N' mass='m1' cm='0, 0, -L1' inertia='0, 0, 0, 0, 0, 0'>\n"
    "    <rotation dofs='t1' axes='2'/>\n"
    "  </body>\n"
    "  <body name='b' parent='a' joint='0, 0, -L1' mass='m2' cm='0, 0, -L2'\n"
    "        inertia='0, 0, 0, 0, 0, 0'>\n"
    "    <rotation dofs='t2' axes='2'/>\n"
    "  </body>\n"
    "</model>\n";

static void test_double_pendulum(void) {
  base_diags d = {0};
  mdl_model* m = mdl_read_string(DOUBLE, "double.xml", &d);
  CHECK(m != NULL);
  mb_system* s = m ? mb_formulate(m, &d) : NULL;
  CHECK(s != NULL && s->n == 2);
  if (!s || s->n != 2) {
    base_diags_print(&d, stderr);
    base_diags_free(&d);
    mb_free(s);
    mdl_free(m);
    return;
  }
  const double m1 = 1.5, m2 = 0.7, L1 = 0.8, L2 = 0.5, g = 9.81;
  static const double Q[][2] = {{0.3, -0.4}, {2.0, 1.1}, {-1.0, 0.0}};
  for (size_t k = 0; k < sizeof Q / sizeof *Q; k++) {
    double t1 = Q[k][0], t2 = Q[k][1], p[8], q[2] = {t1, t2}, u[2] = {0, 0};
    sym_env e = env_of(m, p, q, u);
    double c2 = cos(t2);
    double M11 = m1 * L1 * L1 + m2 * (L1 * L1 + L2 * L2 + 2 * L1 * L2 * c2);
    double M12 = m2 * (L2 * L2 + L1 * L2 * c2), M22 = m2 * L2 * L2;
    CHECK_NEAR(sym_eval(s->ctx, s->M[0], &e), M11, 1e-13);
    CHECK_NEAR(sym_eval(s->ctx, s->M[1], &e), M12, 1e-13);
    CHECK_NEAR(sym_eval(s->ctx, s->M[2], &e), M12, 1e-13);
    CHECK_NEAR(sym_eval(s->ctx, s->M[3], &e), M22, 1e-13);
    /* at rest, u' = M^-1 Q with the gravity torques Q */
    double Q1 = -(m1 * g * L1 * sin(t1) + m2 * g * (L1 * sin(t1) + L2 * sin(t1 + t2)));
    double Q2 = -m2 * g * L2 * sin(t1 + t2);
    double det = M11 * M22 - M12 * M12;
    CHECK_NEAR(sym_eval(s->ctx, s->udot[0], &e), (M22 * Q1 - M12 * Q2) / det, 1e-12);
    CHECK_NEAR(sym_eval(s->ctx, s->udot[1], &e), (M11 * Q2 - M12 * Q1) / det, 1e-12);
    CHECK_NEAR(sym_eval(s->ctx, s->qdot[0], &e), 0.0, 1e-15);
  }
  /* q' = u for hinges */
  double p[8], q[2] = {0.2, 0.1}, u[2] = {1.25, -0.5};
  sym_env e = env_of(m, p, q, u);
  CHECK_NEAR(sym_eval(s->ctx, s->qdot[0], &e), 1.25, 1e-15);
  CHECK_NEAR(sym_eval(s->ctx, s->qdot[1], &e), -0.5, 1e-15);

  /* the listing names its sections and the model's coordinates */
  base_buf b = {0};
  mb_listing(&b, s);
  CHECK(b.data != NULL);
  if (b.data) CHECK(strstr(b.data, "q_t1") != NULL || strstr(b.data, "t1") != NULL);
  base_buf_free(&b);
  mb_free(s);
  mdl_free(m);
  base_diags_free(&d);
}

/* a free body with Euler parameters: nq = n + 1, e' = E(e) w / 2 of the raw parameters, the
 * angles q_<dof> of e/|e|, no singular margins; with angles, one margin |cos q2| */
static void test_euler_parameters(void) {
  static const char* const text[2] = {
      "<model name='e'><body name='B' parent='N' mass='1' inertia='1, 2, 3, 0, 0, 0'>"
      "<rotation dofs='a b c' axes='1 2 3' coordinates='euler'/></body>"
      "<output name='ya' value='q_a'/><output name='yb' value='q_b'/>"
      "<output name='yc' value='q_c'/></model>",
      "<model name='e'><body name='B' parent='N' mass='1' inertia='1, 2, 3, 0, 0, 0'>"
      "<rotation dofs='a b c' axes='1 2 3'/></body></model>"};
  for (int v = 0; v < 2; v++) {
    base_diags d = {0};
    mdl_model* m = mdl_read_string(text[v], "e.xml", &d);
    mb_system* s = m ? mb_formulate(m, &d) : NULL;
    CHECK(s != NULL);
    if (!s) {
      base_diags_print(&d, stderr);
      base_diags_free(&d);
      mdl_free(m);
      continue;
    }
    CHECK(s->n == 3 && s->nq == (v == 0 ? 4 : 3) && s->nsing == v);
    /* |e| = 2, attitude: 0.3 about axis 1, then 0.2 about 2, then -0.1 about 3 */
    double ang[3] = {0.3, 0.2, -0.1}, e[4], p[1], u[3] = {0.5, -0.7, 0.9};
    mdl_euler_from_angles((const int[]){1, 2, 3}, ang, e);
    for (int k = 0; k < 4; k++) e[k] *= 2.0;
    sym_env env = env_of(m, p, v == 0 ? e : ang, u);
    if (v == 0) {
      double want[4] = {-(e[1] * u[0] + e[2] * u[1] + e[3] * u[2]) / 2,
                        (e[0] * u[0] + e[2] * u[2] - e[3] * u[1]) / 2,
                        (e[0] * u[1] + e[3] * u[0] - e[1] * u[2]) / 2,
                        (e[0] * u[2] + e[1] * u[1] - e[2] * u[0]) / 2};
      for (int k = 0; k < 4; k++) CHECK_NEAR(sym_eval(s->ctx, s->qdot[k], &env), want[k], 1e-15);
      for (int k = 0; k < 3; k++) CHECK_NEAR(sym_eval(s->ctx, s->outputs[k], &env), ang[k], 1e-15);
    } else {
      CHECK_NEAR(sym_eval(s->ctx, s->sing[0], &env), cos(0.2), 1e-15);
    }
    /* Euler's equations: u1' = (I2 - I3) u2 u3 / I1 */
    CHECK_NEAR(sym_eval(s->ctx, s->udot[0], &env), (2.0 - 3.0) * u[1] * u[2] / 1.0, 1e-14);
    mb_free(s);
    mdl_free(m);
    base_diags_free(&d);
  }
}

int main(void) {
  test_euler_parameters();
  test_spacecraft();
  test_double_pendulum();
  CHECK_DONE();
}
