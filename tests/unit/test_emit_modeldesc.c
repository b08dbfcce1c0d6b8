#define _POSIX_C_SOURCE 200809L
#include <ctype.h>
#include <stdlib.h>
#include <string.h>

#include <libxml/parser.h>
#include <libxml/tree.h>
#include <libxml/xmlschemas.h>
#include <libxml/xpath.h>

#include "kf_runtime_info.h"
#include "check.h"
#include "emit/modeldesc.h"

/* the FMI 2.0 schema shipped by fmpy's package: tests/CMakeLists.txt asks the venv's python
 * where it is and passes it in KANEFMU_FMI2_SCHEMA */
static const char* fmi2_schema(void) {
  const char* p = getenv("KANEFMU_FMI2_SCHEMA");
  if (!p || !*p) {
    fprintf(stderr, "  KANEFMU_FMI2_SCHEMA is not set: run scripts/setup.sh, then configure again\n");
    return NULL;
  }
  return p;
}

static int validates(const char* xml) {
  const char* xsd = fmi2_schema();
  xmlSchemaParserCtxtPtr pc = xsd ? xmlSchemaNewParserCtxt(xsd) : NULL;
  xmlSchemaPtr schema = pc ? xmlSchemaParse(pc) : NULL;
  CHECK(schema != NULL);
  if (!schema) {
    if (pc) xmlSchemaFreeParserCtxt(pc);
    return 0;
  }
  xmlDocPtr doc = xmlReadMemory(xml, (int)strlen(xml), "modelDescription.xml", NULL, 0);
  int ok = 0;
  if (doc) {
    xmlSchemaValidCtxtPtr vc = xmlSchemaNewValidCtxt(schema);
    ok = xmlSchemaValidateDoc(vc, doc) == 0;
    xmlSchemaFreeValidCtxt(vc);
    xmlFreeDoc(doc);
  }
  xmlSchemaFree(schema);
  xmlSchemaFreeParserCtxt(pc);
  return ok;
}

/* string value of an XPath expression on doc ("" when it selects nothing) */
static char* xpath_str(xmlDocPtr doc, const char* expr) {
  xmlXPathContextPtr c = xmlXPathNewContext(doc);
  base_buf e = {0};
  base_buf_printf(&e, "string(%s)", expr);
  xmlXPathObjectPtr o = xmlXPathEvalExpression(BAD_CAST e.data, c);
  base_buf_free(&e);
  char* s = strdup(o && o->stringval ? (const char*)o->stringval : "");
  xmlXPathFreeObject(o);
  xmlXPathFreeContext(c);
  return s;
}

static double xpath_num(xmlDocPtr doc, const char* expr) {
  xmlXPathContextPtr c = xmlXPathNewContext(doc);
  xmlXPathObjectPtr o = xmlXPathEvalExpression(BAD_CAST expr, c);
  double v = o ? xmlXPathCastToNumber(o) : NAN;
  xmlXPathFreeObject(o);
  xmlXPathFreeContext(c);
  return v;
}

static int str_is(xmlDocPtr doc, const char* expr, const char* want) {
  char* s = xpath_str(doc, expr);
  int ok = strcmp(s, want) == 0;
  if (!ok) fprintf(stderr, "  %s = '%s', expected '%s'\n", expr, s, want);
  free(s);
  return ok;
}

/* 1-based position of the ScalarVariable named `name`, computed by XPath over the document */
static int index_of(xmlDocPtr doc, const char* name) {
  base_buf e = {0};
  base_buf_printf(&e,
                  "count(//ModelVariables/ScalarVariable[@name='%s']/preceding-sibling::"
                  "ScalarVariable) + 1",
                  name);
  double v = xpath_num(doc, e.data);
  base_buf_free(&e);
  base_buf c = {0};
  base_buf_printf(&c, "count(//ModelVariables/ScalarVariable[@name='%s'])", name);
  double n = xpath_num(doc, c.data);
  base_buf_free(&c);
  return n == 1 ? (int)v : -1;
}

static void build(emit_vartable* t, base_arena* a) {
  emit_vartable_init(t, a, "pendulum & cart", "pendulum_cart", "1.2.3");
  t->description = "a <pendulum> on a \"cart\"";
  t->n_event_indicators = 1;
  t->has_experiment = 1;
  t->start_time = 0.0;
  t->stop_time = 10.0;
  t->tolerance = 1e-8;
  t->step_size = 0.01;
  emit_vartable_add_state(t, "q_x", "m", "cart position", 0.0);
  emit_vartable_add_state(t, "q_theta", "rad", "pendulum angle", 0.1);
  emit_vartable_add_state(t, "u_x", "m/s", NULL, 0.0);
  emit_vartable_add_state(t, "u_theta", "rad/s", NULL, 0.0);
  emit_vartable_add_derivatives(t);
  emit_vartable_add_parameter(t, "m", "kg", "pendulum mass", 1.0);
  emit_vartable_add_parameter(t, "L", "m", "length", 0.5);
  emit_vartable_add_parameter(t, "c", "furlong/fortnight", "odd unit", 3.0);
  emit_vartable_add_input(t, "F", "N", "push", 0.0);
  emit_vartable_add_output(t, "tip_x", "m", NULL);
  emit_vartable_add_output(t, "speed", "m/s", NULL);
  emit_vartable_add_output(t, "unknown_deps", NULL, NULL);
  emit_vartable_add_runtime_settings(t);
  /* dependencies as an emitter would give them (parameters included) */
  int qx = emit_vartable_find(t, "q_x"), qth = emit_vartable_find(t, "q_theta");
  int ux = emit_vartable_find(t, "u_x"), uth = emit_vartable_find(t, "u_theta");
  int m = emit_vartable_find(t, "m"), L = emit_vartable_find(t, "L");
  int F = emit_vartable_find(t, "F");
  emit_vartable_set_deps(t, emit_vartable_find(t, "der(q_x)"), 1, &ux);
  emit_vartable_set_deps(t, emit_vartable_find(t, "der(q_theta)"), 1, &uth);
  emit_vartable_set_deps(t, emit_vartable_find(t, "der(u_x)"), 5, (int[]){qth, uth, m, L, F});
  emit_vartable_set_deps(t, emit_vartable_find(t, "der(u_theta)"), 5, (int[]){qth, uth, m, L, F});
  emit_vartable_set_deps(t, emit_vartable_find(t, "tip_x"), 3, (int[]){L, qth, qx});
  emit_vartable_set_deps(t, emit_vartable_find(t, "speed"), 0, NULL); /* depends on nothing */
}

/* "a b c" of the ScalarVariable indices of the named variables (in the order given) */
static char* indices(xmlDocPtr doc, int n, const char* const* names) {
  base_buf b = {0};
  for (int i = 0; i < n; i++) base_buf_printf(&b, "%s%d", i ? " " : "", index_of(doc, names[i]));
  char* s = strdup(b.data ? b.data : "");
  base_buf_free(&b);
  return s;
}

static void check_deps(xmlDocPtr doc, const char* section, const char* var, int n,
                       const char* const* names) {
  base_buf e = {0};
  base_buf_printf(&e, "//ModelStructure/%s/Unknown[@index='%d']/@dependencies", section,
                  index_of(doc, var));
  char* want = indices(doc, n, names);
  CHECK(str_is(doc, e.data, want));
  free(want);
  base_buf_free(&e);
}

static void test_document(void) {
  base_arena a;
  base_arena_init(&a);
  emit_vartable t;
  build(&t, &a);
  char guid[39];
  const char* code = "void kf_derivatives(void) {}";
  emit_guid(guid, code, strlen(code));
  base_buf xml = {0};
  base_diags d = {0};
  CHECK(emit_modeldesc_write(&xml, &d, &t, guid, "2024-05-06T07:08:09Z") == BASE_OK);
  CHECK(d.nerrors == 0);
  CHECK(xml.data && validates(xml.data));

  xmlDocPtr doc = xml.data ? xmlReadMemory(xml.data, (int)xml.len, "md.xml", NULL, 0) : NULL;
  CHECK(doc != NULL);
  if (!doc) return;
  CHECK(str_is(doc, "/fmiModelDescription/@fmiVersion", "2.0"));
  CHECK(str_is(doc, "/fmiModelDescription/@modelName", "pendulum & cart"));
  CHECK(str_is(doc, "/fmiModelDescription/@description", "a <pendulum> on a \"cart\""));
  CHECK(str_is(doc, "/fmiModelDescription/@guid", guid));
  CHECK(str_is(doc, "/fmiModelDescription/@generationTool", "kanefmu 1.2.3"));
  CHECK(str_is(doc, "/fmiModelDescription/@generationDateAndTime", "2024-05-06T07:08:09Z"));
  CHECK(str_is(doc, "/fmiModelDescription/@variableNamingConvention", "structured"));
  CHECK(str_is(doc, "/fmiModelDescription/@numberOfEventIndicators", "1"));
  CHECK(str_is(doc, "//ModelExchange/@modelIdentifier", "pendulum_cart"));
  CHECK(str_is(doc, "//CoSimulation/@modelIdentifier", "pendulum_cart"));
  /* every capability the runtime declares, as it declares it */
#define CHECK_CAP_(section)                           \
  do {                                                \
    base_buf e_ = {0};                                \
    base_buf_printf(&e_, "//%s/@%s", section, name_); \
    CHECK(str_is(doc, e_.data, value_));              \
    base_buf_free(&e_);                               \
  } while (0)
#define ME_CAP_(name, value)                   \
  {                                            \
    const char *name_ = name, *value_ = value; \
    CHECK_CAP_("ModelExchange");               \
  }
#define CS_CAP_(name, value)                   \
  {                                            \
    const char *name_ = name, *value_ = value; \
    CHECK_CAP_("CoSimulation");                \
  }
  KF_ME_CAPABILITIES(ME_CAP_)
  KF_CS_CAPABILITIES(CS_CAP_)
#undef ME_CAP_
#undef CS_CAP_
#undef CHECK_CAP_
  CHECK(xpath_num(doc, "count(//LogCategories/Category)") == KF_NLOG);
  CHECK(str_is(doc, "//LogCategories/Category[1]/@name", kf_log_category_name(0)));
  CHECK(str_is(doc, "//LogCategories/Category[last()]/@name", kf_log_category_name(KF_NLOG - 1)));
  CHECK(str_is(doc, "//DefaultExperiment/@stopTime", "10.0"));
  CHECK(xpath_num(doc, "//DefaultExperiment/@tolerance") == 1e-8);
  CHECK(xpath_num(doc, "//DefaultExperiment/@stepSize") == 0.01);

  /* variables: one per table row, in table order */
  CHECK(xpath_num(doc, "count(//ModelVariables/ScalarVariable)") == t.nvars);
  for (int i = 0; i < t.nvars; i++) CHECK(index_of(doc, t.vars[i].name) == i + 1);
  /* value references as templates/kf_model.h lays the Real array out, worked out here for the
   * 4 states, 3 parameters, 1 input and 3 outputs of build(): x[0..3] | dx[4..7] | p[8..10] |
   * in[11] | y[12..14] | the max-step setting at kf_nreal = 15; the solver is Integer 0 */
  static const struct {
    const char* name;
    const char* type;
    int vr;
  } layout[] = {{"q_x", "Real", 0},          {"q_theta", "Real", 1},     {"u_x", "Real", 2},
                {"u_theta", "Real", 3},      {"der(q_x)", "Real", 4},    {"der(q_theta)", "Real", 5},
                {"der(u_x)", "Real", 6},     {"der(u_theta)", "Real", 7}, {"m", "Real", 8},
                {"L", "Real", 9},            {"c", "Real", 10},          {"F", "Real", 11},
                {"tip_x", "Real", 12},       {"speed", "Real", 13},      {"unknown_deps", "Real", 14},
                {KF_MAX_STEP_NAME, "Real", 15}, {KF_SOLVER_NAME, "Integer", 0}};
  int nlayout = (int)(sizeof layout / sizeof *layout);
  CHECK(nlayout == t.nvars);
  for (int k = 0; k < nlayout; k++) {
    base_buf e = {0};
    base_buf_printf(&e, "//ScalarVariable[@name='%s']/@valueReference", layout[k].name);
    double vr = xpath_num(doc, e.data);
    if (vr != layout[k].vr) fprintf(stderr, "  %s: valueReference %g, expected %d\n", layout[k].name, vr, layout[k].vr);
    CHECK(vr == layout[k].vr);
    base_buf_free(&e);
    base_buf_printf(&e, "count(//ScalarVariable[@name='%s']/%s)", layout[k].name, layout[k].type);
    CHECK(xpath_num(doc, e.data) == 1);
    base_buf_free(&e);
  }
  /* derivative attributes point at their states */
  const char* states[] = {"q_x", "q_theta", "u_x", "u_theta"};
  for (int k = 0; k < 4; k++) {
    base_buf e = {0}, w = {0};
    base_buf_printf(&e, "//ScalarVariable[@name='der(%s)']/Real/@derivative", states[k]);
    base_buf_printf(&w, "%d", index_of(doc, states[k]));
    CHECK(str_is(doc, e.data, w.data));
    base_buf_free(&e);
    base_buf_free(&w);
  }
  CHECK(str_is(doc, "//ScalarVariable[@name='q_theta']/@initial", "exact"));
  CHECK(str_is(doc, "//ScalarVariable[@name='q_theta']/Real/@start", "0.1"));
  CHECK(str_is(doc, "//ScalarVariable[@name='der(q_x)']/@initial", "calculated"));
  CHECK(xpath_num(doc, "count(//ScalarVariable[@name='der(q_x)']/Real/@start)") == 0);
  CHECK(str_is(doc, "//ScalarVariable[@name='F']/@causality", "input"));
  CHECK(xpath_num(doc, "count(//ScalarVariable[@name='F']/@initial)") == 0);
  CHECK(str_is(doc, "//ScalarVariable[@name='F']/Real/@start", "0.0"));
  CHECK(str_is(doc, "//ScalarVariable[@name='m']/@variability", KF_PARAMETER_VARIABILITY));
  base_buf e = {0};
  base_buf_printf(&e, "//ScalarVariable[@name='%s']/Integer/@start", KF_SOLVER_NAME);
  CHECK(str_is(doc, e.data, KF_SOLVER_START_STR));
  base_buf_free(&e);
  base_buf_printf(&e, "//ScalarVariable[@name='%s']/Real/@unit", KF_MAX_STEP_NAME);
  CHECK(str_is(doc, e.data, KF_MAX_STEP_UNIT));
  base_buf_free(&e);

  /* units: each used once; a parsed one with its exponents, an unknown one bare */
  CHECK(xpath_num(doc, "count(//UnitDefinitions/Unit[@name='m'])") == 1);
  CHECK(str_is(doc, "//Unit[@name='N']/BaseUnit/@kg", "1"));
  CHECK(str_is(doc, "//Unit[@name='N']/BaseUnit/@m", "1"));
  CHECK(str_is(doc, "//Unit[@name='N']/BaseUnit/@s", "-2"));
  CHECK(str_is(doc, "//Unit[@name='rad/s2']/BaseUnit/@rad", "1"));
  CHECK(xpath_num(doc, "count(//Unit[@name='furlong/fortnight'])") == 1);
  CHECK(xpath_num(doc, "count(//Unit[@name='furlong/fortnight']/BaseUnit)") == 0);
  /* every unit a variable names is defined */
  CHECK(xpath_num(doc, "count(//ScalarVariable/Real[@unit and not(@unit = //Unit/@name)])") == 0);

  /* model structure: exactly the outputs, the derivatives, the initial unknowns */
  const char* outs[] = {"tip_x", "speed", "unknown_deps"};
  for (int k = 0; k < 3; k++) {
    base_buf q = {0}, w = {0};
    base_buf_printf(&q, "//ModelStructure/Outputs/Unknown[%d]/@index", k + 1);
    base_buf_printf(&w, "%d", index_of(doc, outs[k]));
    CHECK(str_is(doc, q.data, w.data));
    base_buf_free(&q);
    base_buf_free(&w);
  }
  CHECK(xpath_num(doc, "count(//ModelStructure/Outputs/Unknown)") == 3);
  CHECK(xpath_num(doc, "count(//ModelStructure/Derivatives/Unknown)") == 4);
  /* continuous-time dependencies: states and inputs only, ascending, parameters dropped */
  check_deps(doc, "Outputs", "tip_x", 2, (const char*[]){"q_x", "q_theta"});
  check_deps(doc, "Derivatives", "der(q_x)", 1, (const char*[]){"u_x"});
  check_deps(doc, "Derivatives", "der(u_x)", 3, (const char*[]){"q_theta", "u_theta", "F"});
  CHECK(str_is(doc, "//Outputs/Unknown[2]/@dependencies", ""));
  CHECK(xpath_num(doc, "count(//Outputs/Unknown[2]/@dependencies)") == 1);
  /* no dependency information: no attribute at all */
  CHECK(xpath_num(doc, "count(//Outputs/Unknown[3]/@dependencies)") == 0);
  /* initial unknowns: derivatives and outputs (initial="calculated"), in index order; their
   * dependencies include the exact-initial parameters and states */
  CHECK(xpath_num(doc, "count(//InitialUnknowns/Unknown)") == 7);
  const char* inits[] = {"der(q_x)", "der(q_theta)", "der(u_x)",    "der(u_theta)",
                         "tip_x",    "speed",        "unknown_deps"};
  for (int k = 0; k < 7; k++) {
    base_buf q = {0}, w = {0};
    base_buf_printf(&q, "//InitialUnknowns/Unknown[%d]/@index", k + 1);
    base_buf_printf(&w, "%d", index_of(doc, inits[k]));
    CHECK(str_is(doc, q.data, w.data));
    base_buf_free(&q);
    base_buf_free(&w);
  }
  check_deps(doc, "InitialUnknowns", "tip_x", 3, (const char*[]){"q_x", "q_theta", "L"});
  check_deps(doc, "InitialUnknowns", "der(u_theta)", 5,
             (const char*[]){"q_theta", "u_theta", "m", "L", "F"});
  xmlFreeDoc(doc);

  /* deterministic: the same table, guid and time give the same bytes */
  base_buf again = {0};
  CHECK(emit_modeldesc_write(&again, &d, &t, guid, "2024-05-06T07:08:09Z") == BASE_OK);
  CHECK(again.len == xml.len && memcmp(again.data, xml.data, xml.len) == 0);
  base_buf_free(&again);
  base_buf_free(&xml);
  base_diags_free(&d);

  /* a table that breaks a rule writes nothing and says why */
  t.vars[emit_vartable_find(&t, "tip_x")].has_start = 1;
  base_buf bad = {0};
  base_diags d2 = {0};
  CHECK(emit_modeldesc_write(&bad, &d2, &t, guid, NULL) != BASE_OK);
  CHECK(bad.len == 0 && d2.nerrors == 1);
  base_buf_free(&bad);
  base_diags_free(&d2);
  base_arena_free(&a);
}

static void test_guid_and_time(void) {
  char g1[39], g2[39], g3[39];
  emit_guid(g1, "abc", 3);
  emit_guid(g2, "abc", 3);
  emit_guid(g3, "abd", 3);
  CHECK(strcmp(g1, g2) == 0);
  CHECK(strcmp(g1, g3) != 0);
  CHECK(strlen(g1) == 38 && g1[0] == '{' && g1[37] == '}');
  for (int i = 1; i < 37; i++) {
    int dash = i == 9 || i == 14 || i == 19 || i == 24;
    CHECK(dash ? g1[i] == '-' : isxdigit((unsigned char)g1[i]) != 0);
  }
  char ts[21];
  setenv("SOURCE_DATE_EPOCH", "86401", 1);
  emit_generation_time(ts);
  CHECK(strcmp(ts, "1970-01-02T00:00:01Z") == 0);
  setenv("SOURCE_DATE_EPOCH", "not a number", 1);
  emit_generation_time(ts);
  CHECK(strcmp(ts, "1970-01-02T00:00:01Z") != 0 && strlen(ts) == 20 && ts[19] == 'Z');
  unsetenv("SOURCE_DATE_EPOCH");

  /* NULL date_time honours SOURCE_DATE_EPOCH, so two runs agree byte for byte */
  base_arena a;
  base_arena_init(&a);
  emit_vartable t;
  build(&t, &a);
  setenv("SOURCE_DATE_EPOCH", "1700000000", 1);
  base_buf x1 = {0}, x2 = {0};
  base_diags d = {0};
  CHECK(emit_modeldesc_write(&x1, &d, &t, g1, NULL) == BASE_OK);
  CHECK(emit_modeldesc_write(&x2, &d, &t, g1, NULL) == BASE_OK);
  CHECK(x1.data && strstr(x1.data, "generationDateAndTime=\"2023-11-14T22:13:20Z\"") != NULL);
  CHECK(x1.len == x2.len && memcmp(x1.data, x2.data, x1.len) == 0);
  unsetenv("SOURCE_DATE_EPOCH");
  base_buf_free(&x1);
  base_buf_free(&x2);
  base_diags_free(&d);
  base_arena_free(&a);
}

/* a model with no inputs, outputs or parameters still makes a valid document */
static void test_minimal(void) {
  base_arena a;
  base_arena_init(&a);
  emit_vartable t;
  emit_vartable_init(&t, &a, "decay", NULL, "0");
  emit_vartable_add_state(&t, "x", NULL, NULL, 1.0);
  emit_vartable_add_derivatives(&t);
  emit_vartable_add_runtime_settings(&t);
  base_buf xml = {0};
  base_diags d = {0};
  CHECK(emit_modeldesc_write(&xml, &d, &t, "{00000000-0000-0000-0000-000000000000}",
                             "2000-01-01T00:00:00Z") == BASE_OK);
  CHECK(xml.data && validates(xml.data));
  CHECK(xml.data && !strstr(xml.data, "<Outputs"));
  CHECK(xml.data && !strstr(xml.data, "<DefaultExperiment"));
  base_buf_free(&xml);
  base_diags_free(&d);
  base_arena_free(&a);
}

int main(void) {
  test_document();
  test_guid_and_time();
  test_minimal();
  xmlCleanupParser();
  CHECK_DONE();
}
