#include <string.h>

#include "kf_model.h"
#include "kf_runtime_info.h"
#include "check.h"
#include "emit/vartable.h"

/* the sizes kf_model.h's layout macros read, for the model built below */
const int kf_nx = 4, kf_np = 2, kf_ni = 1, kf_ny = 2;

static int unit_is(const char* u, int kg, int m, int s, int A, int rad, double factor) {
  emit_base_unit b;
  if (!emit_unit_parse(&b, u)) return 0;
  return b.kg == kg && b.m == m && b.s == s && b.A == A && b.rad == rad && b.K == 0 && b.mol == 0 &&
         b.cd == 0 && fabs(b.factor - factor) <= 1e-12 * fabs(factor) && b.offset == 0.0;
}

static void test_units(void) {
  /* exponents from the definitions: N = kg.m/s2 */
  CHECK(unit_is("m", 0, 1, 0, 0, 0, 1));
  CHECK(unit_is("kg", 1, 0, 0, 0, 0, 1));
  CHECK(unit_is("s", 0, 0, 1, 0, 0, 1));
  CHECK(unit_is("rad", 0, 0, 0, 0, 1, 1));
  CHECK(unit_is("N", 1, 1, -2, 0, 0, 1));
  CHECK(unit_is("N.m", 1, 2, -2, 0, 0, 1));
  CHECK(unit_is("m/s", 0, 1, -1, 0, 0, 1));
  CHECK(unit_is("rad/s", 0, 0, -1, 0, 1, 1));
  CHECK(unit_is("kg.m2", 1, 2, 0, 0, 0, 1));
  CHECK(unit_is("m/s2", 0, 1, -2, 0, 0, 1));
  CHECK(unit_is("N.m.s/rad", 1, 2, -1, 0, -1, 1));
  CHECK(unit_is("N/m", 1, 0, -2, 0, 0, 1));
  CHECK(unit_is("N.s/m", 1, 0, -1, 0, 0, 1));
  CHECK(unit_is("s-1", 0, 0, -1, 0, 0, 1));
  CHECK(unit_is("1/s", 0, 0, -1, 0, 0, 1));
  CHECK(unit_is("1", 0, 0, 0, 0, 0, 1));
  CHECK(unit_is("V", 1, 2, -3, -1, 0, 1));
  CHECK(unit_is("N/(m.s)", 1, 0, -3, 0, 0, 1));
  /* prefixes and scaled units: 1 mm = 1e-3 m, 1 g = 1e-3 kg, 1 deg = pi/180 rad */
  CHECK(unit_is("mm", 0, 1, 0, 0, 0, 1e-3));
  CHECK(unit_is("km/h", 0, 1, -1, 0, 0, 1000.0 / 3600.0));
  CHECK(unit_is("g.cm2", 1, 2, 0, 0, 0, 1e-3 * 1e-4));
  CHECK(unit_is("deg/s", 0, 0, -1, 0, 1, acos(-1.0) / 180.0));
  /* unknown or malformed: no BaseUnit, not an error */
  emit_base_unit b;
  CHECK(!emit_unit_parse(&b, "furlong"));
  CHECK(!emit_unit_parse(&b, ""));
  CHECK(!emit_unit_parse(&b, "m/"));
  CHECK(!emit_unit_parse(&b, "m..s"));
  CHECK(!emit_unit_parse(&b, "m/s/s"));
  CHECK(!emit_unit_parse(&b, "mkg"));
  CHECK(!emit_unit_parse(&b, "m^2"));
  CHECK(!emit_unit_parse(&b, "N.m "));

  base_arena a;
  base_arena_init(&a);
  CHECK(strcmp(emit_unit_per_second(&a, "m"), "m/s") == 0);
  CHECK(strcmp(emit_unit_per_second(&a, "m/s"), "m/s2") == 0);
  CHECK(strcmp(emit_unit_per_second(&a, "rad/s2"), "rad/s3") == 0);
  CHECK(strcmp(emit_unit_per_second(&a, "N/m"), "N/(m.s)") == 0);
  CHECK(emit_unit_per_second(&a, NULL) == NULL);
  /* the derived unit means what it says: d/dt of N/m parses as N/m/s */
  CHECK(unit_is(emit_unit_per_second(&a, "N/m"), 1, 0, -3, 0, 0, 1));
  CHECK(strcmp(emit_identifier(&a, "double pendulum-2"), "double_pendulum_2") == 0);
  CHECK(strcmp(emit_identifier(&a, "2link"), "_2link") == 0);
  base_arena_free(&a);
}

/* a two-dof model in kf_model.h order */
static void build(emit_vartable* t, base_arena* a) {
  emit_vartable_init(t, a, "two link", NULL, "9.9.9");
  emit_vartable_add_state(t, "q_a", "rad", "angle a", 0.5);
  emit_vartable_add_state(t, "q_b", "m", NULL, -1.0);
  emit_vartable_add_state(t, "u_a", "rad/s", NULL, 0.0);
  emit_vartable_add_state(t, "u_b", "m/s", NULL, 0.0);
  emit_vartable_add_derivatives(t);
  emit_vartable_add_parameter(t, "m", "kg", "mass", 2.0);
  emit_vartable_add_parameter(t, "k", "N/m", "stiffness", 10.0);
  emit_vartable_add_input(t, "torque", "N.m", NULL, 0.0);
  emit_vartable_add_output(t, "tip_x", "m", NULL);
  emit_vartable_add_output(t, "energy", "J", NULL);
  emit_vartable_add_runtime_settings(t);
}

static void test_layout(void) {
  base_arena a;
  base_arena_init(&a);
  emit_vartable t;
  build(&t, &a);
  CHECK(strcmp(t.model_identifier, "two_link") == 0);
  CHECK(strcmp(t.generation_tool, "kanefmu 9.9.9") == 0);
  CHECK(t.nx == kf_nx && t.np == kf_np && t.ni == kf_ni && t.ny == kf_ny);
  CHECK(t.nvars == 2 * kf_nx + kf_np + kf_ni + kf_ny + 2);
  CHECK(!t.error);
  /* value references are kf_model.h's */
  for (int k = 0; k < kf_nx; k++) {
    int s = emit_vartable_find(&t, (const char*[]){"q_a", "q_b", "u_a", "u_b"}[k]);
    CHECK(s >= 0 && t.vars[s].vr == (unsigned)(kf_vr_x + k));
    CHECK(t.vars[s].kind == EMIT_KIND_STATE && t.vars[s].initial == EMIT_INIT_EXACT);
    base_buf n = {0};
    base_buf_printf(&n, "der(%s)", t.vars[s].name);
    int d = emit_vartable_find(&t, n.data);
    base_buf_free(&n);
    CHECK(d >= 0 && t.vars[d].vr == (unsigned)(kf_vr_dx + k) && t.vars[d].derivative_of == s);
    CHECK(d >= 0 && t.vars[d].initial == EMIT_INIT_CALCULATED && !t.vars[d].has_start);
  }
  int der_qa = emit_vartable_find(&t, "der(q_a)");
  CHECK(der_qa >= 0 && strcmp(t.vars[der_qa].unit, "rad/s") == 0);
  int der_ub = emit_vartable_find(&t, "der(u_b)");
  CHECK(der_ub >= 0 && strcmp(t.vars[der_ub].unit, "m/s2") == 0);
  int k = emit_vartable_find(&t, "k");
  CHECK(k >= 0 && t.vars[k].vr == (unsigned)(kf_vr_p + 1) && t.vars[k].start == 10.0);
  emit_variability pv;
  CHECK(emit_variability_parse(&pv, KF_PARAMETER_VARIABILITY));
  CHECK(k >= 0 && t.vars[k].causality == EMIT_CAUS_PARAMETER && t.vars[k].variability == pv);
  int in = emit_vartable_find(&t, "torque");
  CHECK(in >= 0 && t.vars[in].vr == (unsigned)kf_vr_in && t.vars[in].initial == EMIT_INIT_NONE);
  int y = emit_vartable_find(&t, "energy");
  CHECK(y >= 0 && t.vars[y].vr == (unsigned)(kf_vr_y + 1) && !t.vars[y].has_start);
  int ms = emit_vartable_find(&t, KF_MAX_STEP_NAME);
  CHECK(ms >= 0 && t.vars[ms].type == EMIT_REAL && t.vars[ms].vr == (unsigned)KF_VR_MAX_STEP);
  int sv = emit_vartable_find(&t, KF_SOLVER_NAME);
  CHECK(sv >= 0 && t.vars[sv].type == EMIT_INTEGER && t.vars[sv].vr == KF_IVR_SOLVER);
  base_diags d = {0};
  CHECK(emit_vartable_check(&d, &t) == BASE_OK);
  CHECK(d.nerrors == 0);
  base_diags_free(&d);

  /* units: every distinct string once, in order of first use */
  emit_vartable_collect_units(&t);
  const char* want[] = {"rad", "m", "rad/s", "m/s", "rad/s2", "m/s2", "kg", "N/m", "N.m", "J", "s"};
  CHECK(t.nunits == (int)(sizeof want / sizeof want[0]));
  for (int i = 0; i < t.nunits && i < (int)(sizeof want / sizeof want[0]); i++)
    CHECK(strcmp(t.units[i].name, want[i]) == 0 && t.units[i].has_base);

  /* dependencies are sorted and deduplicated */
  int deps[] = {in, 0, 2, 0};
  emit_vartable_set_deps(&t, y, 4, deps);
  CHECK(t.vars[y].has_deps && t.vars[y].ndeps == 3);
  CHECK(t.vars[y].deps[0] == 0 && t.vars[y].deps[1] == 2 && t.vars[y].deps[2] == in);
  emit_vartable_set_deps(&t, der_qa, 0, NULL);
  CHECK(t.vars[der_qa].has_deps && t.vars[der_qa].ndeps == 0);

  /* the header spells every value reference */
  base_buf h = {0};
  emit_vartable_write_header(&h, &t);
  base_buf want_line = {0};
  base_buf_printf(&want_line, "#define KF_VAR_der_u_b %du", kf_vr_dx + 3);
  CHECK(strstr(h.data, want_line.data) != NULL);
  CHECK(strstr(h.data, "#define KF_MODEL_NX 4\n") != NULL);
  base_buf_free(&want_line);
  base_buf_free(&h);

  /* out of order: a state after the parameters */
  CHECK(emit_vartable_add_state(&t, "late", NULL, NULL, 0.0) == -1);
  CHECK(t.error);
  base_diags d2 = {0};
  CHECK(emit_vartable_check(&d2, &t) != BASE_OK);
  base_diags_free(&d2);
  base_arena_free(&a);
}

/* each broken table is rejected with an error naming the variable */
static void expect_rejected(emit_vartable* t, const char* what) {
  base_diags d = {0};
  CHECK(emit_vartable_check(&d, t) != BASE_OK);
  CHECK(d.nerrors == 1 && d.n == 1 && strstr(d.items[0].msg, what) != NULL);
  if (d.n && !strstr(d.items[0].msg, what)) fprintf(stderr, "  message: %s\n", d.items[0].msg);
  base_diags_free(&d);
}

static void test_rules(void) {
  base_arena a;
  base_arena_init(&a);
  emit_vartable t;

  build(&t, &a);
  t.vars[emit_vartable_find(&t, "torque")].initial = EMIT_INIT_EXACT;
  expect_rejected(&t, "torque");

  build(&t, &a);
  int y = emit_vartable_find(&t, "tip_x");
  t.vars[y].has_start = 1; /* calculated with a start */
  expect_rejected(&t, "tip_x");

  build(&t, &a);
  t.vars[emit_vartable_find(&t, "m")].has_start = 0; /* parameter without start */
  expect_rejected(&t, "'m'");

  build(&t, &a);
  t.vars[emit_vartable_find(&t, KF_SOLVER_NAME)].variability = EMIT_VARI_CONTINUOUS;
  expect_rejected(&t, KF_SOLVER_NAME);

  build(&t, &a);
  t.vars[emit_vartable_find(&t, "m")].variability = EMIT_VARI_CONTINUOUS; /* parameter */
  expect_rejected(&t, "'m'");

  build(&t, &a);
  t.vars[emit_vartable_find(&t, "q_b")].name = "q_a";
  expect_rejected(&t, "q_a");

  build(&t, &a);
  t.vars[emit_vartable_find(&t, "energy")].vr = t.vars[emit_vartable_find(&t, "tip_x")].vr;
  expect_rejected(&t, "same value reference");

  /* a dependency on an output, which is not a known */
  build(&t, &a);
  int dep = emit_vartable_find(&t, "tip_x");
  emit_vartable_set_deps(&t, emit_vartable_find(&t, "energy"), 1, &dep);
  expect_rejected(&t, "tip_x");

  /* a dependency out of range */
  build(&t, &a);
  dep = 1000;
  emit_vartable_set_deps(&t, emit_vartable_find(&t, "energy"), 1, &dep);
  expect_rejected(&t, "energy");

  /* the independent variable: no initial, no start */
  build(&t, &a);
  emit_var v = {0};
  v.name = "time";
  v.vr = 999;
  v.type = EMIT_REAL;
  v.causality = EMIT_CAUS_INDEPENDENT;
  v.variability = EMIT_VARI_CONTINUOUS;
  v.derivative_of = -1;
  int ti = emit_vartable_add(&t, &v);
  base_diags d = {0};
  CHECK(emit_vartable_check(&d, &t) == BASE_OK);
  base_diags_free(&d);
  t.vars[ti].has_start = 1;
  expect_rejected(&t, "time");

  /* the legal combinations of the standard's table all pass, a sample of illegal ones fail */
  build(&t, &a);
  int li = emit_vartable_find(&t, "energy");
  struct {
    emit_causality c;
    emit_variability v;
    emit_initial i;
    int ok;
  } combos[] = {
      {EMIT_CAUS_OUTPUT, EMIT_VARI_CONSTANT, EMIT_INIT_EXACT, 1},
      {EMIT_CAUS_OUTPUT, EMIT_VARI_DISCRETE, EMIT_INIT_APPROX, 1},
      {EMIT_CAUS_LOCAL, EMIT_VARI_TUNABLE, EMIT_INIT_CALCULATED, 1},
      {EMIT_CAUS_LOCAL, EMIT_VARI_CONSTANT, EMIT_INIT_EXACT, 1},
      {EMIT_CAUS_CALCULATED_PARAMETER, EMIT_VARI_FIXED, EMIT_INIT_APPROX, 1},
      {EMIT_CAUS_OUTPUT, EMIT_VARI_FIXED, EMIT_INIT_CALCULATED, 0},
      {EMIT_CAUS_OUTPUT, EMIT_VARI_TUNABLE, EMIT_INIT_EXACT, 0},
      {EMIT_CAUS_LOCAL, EMIT_VARI_FIXED, EMIT_INIT_EXACT, 0},
      {EMIT_CAUS_LOCAL, EMIT_VARI_CONSTANT, EMIT_INIT_CALCULATED, 0},
      {EMIT_CAUS_CALCULATED_PARAMETER, EMIT_VARI_CONTINUOUS, EMIT_INIT_CALCULATED, 0},
      {EMIT_CAUS_CALCULATED_PARAMETER, EMIT_VARI_FIXED, EMIT_INIT_EXACT, 0},
      {EMIT_CAUS_PARAMETER, EMIT_VARI_CONSTANT, EMIT_INIT_EXACT, 0},
      {EMIT_CAUS_INPUT, EMIT_VARI_FIXED, EMIT_INIT_NONE, 0},
      {EMIT_CAUS_LOCAL, EMIT_VARI_CONTINUOUS, EMIT_INIT_NONE, 0},
  };
  for (size_t i = 0; i < sizeof combos / sizeof combos[0]; i++) {
    t.vars[li].causality = combos[i].c;
    t.vars[li].variability = combos[i].v;
    t.vars[li].initial = combos[i].i;
    t.vars[li].has_start = combos[i].i != EMIT_INIT_CALCULATED;
    base_diags dd = {0};
    int ok = emit_vartable_check(&dd, &t) == BASE_OK;
    if (ok != combos[i].ok) fprintf(stderr, "combination %zu: got %d\n", i, ok);
    CHECK(ok == combos[i].ok);
    base_diags_free(&dd);
  }
  base_arena_free(&a);
}

int main(void) {
  test_units();
  test_layout();
  test_rules();
  CHECK_DONE();
}
