/* emit/cgen: the generated model.c for a pendulum with a spring, a damper, a torque input and a
 * piecewise stop, compiled with a driver and run: derivatives, outputs, event indicators and
 * Jacobians against the pendulum's equations worked out by hand here (not by the generator);
 * the ModelStructure dependencies it fills in; the op counts it reports; and the same bytes
 * (and guid) from two independent runs */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "emit/cgen.h"
#include "model/model.h"

/* theta about N.y; the bob at (0, 0, -L) in the arm frame, gravity -g N.z; a spring k and a
 * damper c at the pivot; the input torque T; a stop torque -K (theta - 1) beyond theta = 1 */
static const char* const MODEL =
    "<model name='spring_pendulum'>\n"
    "  <parameter name='m' value='2'/>\n"
    "  <parameter name='L' value='0.75'/>\n"
    "  <parameter name='g' value='9.81'/>\n"
    "  <parameter name='k' value='3'/>\n"
    "  <parameter name='c' value='0.4'/>\n"
    "  <parameter name='K' value='50'/>\n"
    "  <input name='T' start='0.5'/>\n"
    "  <gravity vector='-g*N.z'/>\n"
    "  <body name='arm' parent='N' mass='m' cm='0, 0, -L' inertia='0, 0, 0, 0, 0, 0'>\n"
    "    <rotation dofs='theta' axes='2'/>\n"
    "  </body>\n"
    "  <moment name='drive' body='arm' vector='(T - k*q_theta - c*u_theta)*arm.y' reaction='N'/>\n"
    "  <moment name='stop' body='arm' vector='if(q_theta &gt; 1, -K*(q_theta - 1), 0)*arm.y'\n"
    "          reaction='N'/>\n"
    "  <output name='angle' value='q_theta'/>\n"
    "  <output name='bob_x' value='dot(pos(arm.cm), N.x)'/>\n"
    "  <output name='push' value='2*T'/>\n"
    "</model>\n";

enum { NP = 6 };
static const double P[NP] = {2, 0.75, 9.81, 3, 0.4, 50}; /* m L g k c K */

/* the pendulum by hand: m L^2 theta'' = T - k theta - c w - m g L sin(theta) - stop */
static double accel(double th, double w, double T) {
  double m = P[0], L = P[1], g = P[2], k = P[3], c = P[4], K = P[5];
  double stop = th > 1 ? K * (th - 1) : 0.0;
  return (T - k * th - c * w - m * g * L * sin(th) - stop) / (m * L * L);
}

typedef struct {
  mdl_model* m;
  mb_system* s;
  base_arena arena;
  emit_vartable t;
  base_buf code;
  char guid[39];
  emit_cgen_stats st;
} generated;

static int generate(generated* g) {
  memset(g, 0, sizeof *g);
  base_diags d = {0};
  g->m = mdl_read_string(MODEL, "spring.xml", &d);
  CHECK(g->m != NULL && d.nerrors == 0);
  g->s = g->m ? mb_formulate(g->m, &d) : NULL;
  CHECK(g->s != NULL);
  if (!g->s) {
    base_diags_print(&d, stderr);
    base_diags_free(&d);
    return 0;
  }
  base_arena_init(&g->arena);
  emit_vartable_for_model(&g->t, &g->arena, g->s, "test");
  CHECK(emit_model_c(&g->code, &d, g->s, &g->t, g->guid, &g->st) == BASE_OK);
  CHECK(d.nerrors == 0);
  base_diags_free(&d);
  return g->code.data != NULL;
}

static void release(generated* g) {
  base_buf_free(&g->code);
  base_arena_free(&g->arena);
  mb_free(g->s);
  mdl_free(g->m);
}

static const char* const DRIVER =
    "#include <stdio.h>\n"
    "#include \"kf_model.h\"\n"
    "int main(void) {\n"
    "  double p[6], x[2], in[1], c[64], dx[2], y[3], z[4], fx[4], fu[2], yx[6], yu[3];\n"
    "  for (int i = 0; i < 6; i++) if (scanf(\"%lf\", &p[i]) != 1) return 2;\n"
    "  if (kf_constants(p, c)) return 3;\n"
    "  while (scanf(\"%lf %lf %lf\", &x[0], &x[1], &in[0]) == 3) {\n"
    "    kf_derivatives(0.0, x, p, c, in, dx);\n"
    "    kf_outputs(0.0, x, p, c, in, y);\n"
    "    kf_event_indicators(0.0, x, p, c, in, z);\n"
    "    kf_jac_derivatives(0.0, x, p, c, in, fx, fu);\n"
    "    kf_jac_outputs(0.0, x, p, c, in, yx, yu);\n"
    "    printf(\"%.17g %.17g %.17g %.17g %.17g %.17g\\n\", dx[0], dx[1], y[0], y[1], y[2], z[0]);\n"
    "    printf(\"%.17g %.17g %.17g %.17g %.17g %.17g\\n\", fx[0], fx[1], fx[2], fx[3], fu[0], fu[1]);\n"
    "    printf(\"%.17g %.17g %.17g %.17g %.17g %.17g\\n\", yx[0], yx[1], yx[3], yu[0], yu[1], yu[2]);\n"
    "  }\n"
    "  printf(\"%d %d %d %d %d %s\\n\", kf_nx, kf_np, kf_ni, kf_ny, kf_nz, kf_model_name);\n"
    "  return 0;\n"
    "}\n";

static int write_file(const char* path, const char* text) {
  FILE* f = fopen(path, "w");
  if (!f) return 0;
  fputs(text, f);
  return fclose(f) == 0;
}

static void test_compiled(const generated* g) {
  char dir[] = "/tmp/kf_cgen_XXXXXX";
  if (!mkdtemp(dir)) {
    CHECK(!"mkdtemp failed");
    return;
  }
  char model_c[200], driver_c[200], exe[200], in[200], out[200], cmd[1400];
  snprintf(model_c, sizeof model_c, "%s/model.c", dir);
  snprintf(driver_c, sizeof driver_c, "%s/driver.c", dir);
  snprintf(exe, sizeof exe, "%s/driver", dir);
  snprintf(in, sizeof in, "%s/in.txt", dir);
  snprintf(out, sizeof out, "%s/out.txt", dir);
  CHECK(write_file(model_c, g->code.data) && write_file(driver_c, DRIVER));
  /* tests run from the repo root: the runtime's header is templates/kf_model.h */
  snprintf(cmd, sizeof cmd,
           "cc -std=c11 -O1 -Wall -Wextra -Wpedantic -Werror -Itemplates -o %s %s %s -lm", exe,
           model_c, driver_c);
  int rc = system(cmd);
  CHECK(rc == 0);
  /* states on both sides of the stop, rates and inputs of both signs */
  static const double X[][3] = {{0.3, -1.2, 0.5}, {-2.0, 0.7, -1.0}, {1.4, 2.0, 0.0},
                                {0.999, 0.1, 3.0}, {1.001, -0.3, -0.2}};
  enum { NX = sizeof X / sizeof *X };
  FILE* f = fopen(in, "w");
  CHECK(f != NULL);
  if (!f || rc) {
    if (f) fclose(f);
    return;
  }
  for (int i = 0; i < NP; i++) fprintf(f, "%.17g\n", P[i]);
  for (int k = 0; k < NX; k++) fprintf(f, "%.17g %.17g %.17g\n", X[k][0], X[k][1], X[k][2]);
  fclose(f);
  snprintf(cmd, sizeof cmd, "%s < %s > %s", exe, in, out);
  CHECK(system(cmd) == 0);
  f = fopen(out, "r");
  CHECK(f != NULL);
  if (!f) return;
  for (int k = 0; k < NX; k++) {
    double th = X[k][0], w = X[k][1], T = X[k][2], v[18];
    int got = 0;
    for (int i = 0; i < 18; i++) got += fscanf(f, "%lf", &v[i]);
    CHECK(got == 18);
    double m = P[0], L = P[1], g0 = P[2], kk = P[3], c = P[4], K = P[5], I = m * L * L;
    /* q' = u, u' = the hand-derived acceleration */
    CHECK_NEAR(v[0], w, 1e-15);
    CHECK_NEAR(v[1], accel(th, w, T), 1e-13);
    /* outputs: the angle, the bob's x (a positive turn about N.y takes -L N.z toward -N.x),
     * twice the input */
    CHECK_NEAR(v[2], th, 1e-15);
    CHECK_NEAR(v[3], -L * sin(th), 1e-14);
    CHECK_NEAR(v[4], 2 * T, 1e-15);
    /* the stop's indicator changes sign at theta = 1 */
    CHECK((v[5] > 0) == (th > 1) && fabs(v[5]) > 0);
    /* Jacobians, column-major: d(q', u')/d(q, u) and d(q', u')/dT */
    double stop_k = th > 1 ? K : 0.0;
    CHECK_NEAR(v[6], 0.0, 1e-15);                                   /* dq'/dq */
    CHECK_NEAR(v[7], (-kk - m * g0 * L * cos(th) - stop_k) / I, 1e-13); /* du'/dq */
    CHECK_NEAR(v[8], 1.0, 1e-15);                                   /* dq'/du */
    CHECK_NEAR(v[9], -c / I, 1e-13);                                /* du'/du */
    CHECK_NEAR(v[10], 0.0, 1e-15);                                  /* dq'/dT */
    CHECK_NEAR(v[11], 1.0 / I, 1e-13);                              /* du'/dT */
    CHECK_NEAR(v[12], 1.0, 1e-15);                                  /* d angle/dq */
    CHECK_NEAR(v[13], -L * cos(th), 1e-14);                         /* d bob_x/dq */
    CHECK_NEAR(v[14], 0.0, 1e-15);                                  /* d push/dq */
    CHECK_NEAR(v[15], 0.0, 1e-15);                                  /* d angle/dT */
    CHECK_NEAR(v[16], 0.0, 1e-15);                                  /* d bob_x/dT */
    CHECK_NEAR(v[17], 2.0, 1e-15);                                  /* d push/dT */
  }
  int nx = 0, np = 0, ni = 0, ny = 0, nz = 0;
  char name[64] = "";
  CHECK(fscanf(f, "%d %d %d %d %d %63[^\n]", &nx, &np, &ni, &ny, &nz, name) == 6);
  CHECK(nx == 2 && np == NP && ni == 1 && ny == 3 && nz == 1);
  CHECK(strcmp(name, "spring_pendulum") == 0);
  fclose(f);
  remove(model_c);
  remove(driver_c);
  remove(exe);
  remove(in);
  remove(out);
  rmdir(dir);
}

/* the dependency list of the named variable, as names joined by spaces */
static void deps_are(const emit_vartable* t, const char* var, const char* want) {
  int i = emit_vartable_find(t, var);
  CHECK(i >= 0);
  if (i < 0) return;
  const emit_var* v = &t->vars[i];
  char got[400] = "";
  CHECK(v->has_deps);
  for (int k = 0; k < v->ndeps; k++) {
    if (k) strcat(got, " ");
    strcat(got, t->vars[v->deps[k]].name);
  }
  if (strcmp(got, want) != 0) fprintf(stderr, "  deps of %s: '%s', expected '%s'\n", var, got, want);
  CHECK(strcmp(got, want) == 0);
}

static void test_table(const generated* g) {
  /* what each unknown reaches: states, parameters and inputs, in table order */
  deps_are(&g->t, "der(q_theta)", "u_theta");
  deps_are(&g->t, "der(u_theta)", "q_theta u_theta m L g k c K T");
  deps_are(&g->t, "angle", "q_theta");
  deps_are(&g->t, "bob_x", "q_theta L");
  deps_are(&g->t, "push", "T");
  CHECK(g->t.n_event_indicators == 1);
  /* the counts it reports are those of the derivatives alone */
  sym_opcount k = emit_count_derivatives(g->s);
  CHECK(k.adds == g->st.derivatives.adds && k.muls == g->st.derivatives.muls &&
        k.divs == g->st.derivatives.divs && k.funs == g->st.derivatives.funs);
  CHECK(g->st.nz == 1);
  CHECK(g->st.derivatives.funs >= 1); /* sin(theta) is computed per step */
}

int main(void) {
  generated a, b;
  int ok = generate(&a);
  int ok2 = generate(&b);
  if (ok && ok2) {
    /* deterministic: two independent runs give the same bytes and the same guid */
    CHECK(a.code.len == b.code.len && memcmp(a.code.data, b.code.data, a.code.len) == 0);
    CHECK(strcmp(a.guid, b.guid) == 0 && strstr(a.code.data, a.guid) != NULL);
    test_compiled(&a);
    test_table(&a);
  }
  if (ok) release(&a);
  if (ok2) release(&b);
  CHECK_DONE();
}
