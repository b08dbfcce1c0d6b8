/* src/model/read.c: XML syntax and schema errors, declarations, joints, inertia, loads, small,
 * initial values, experiment, positions through entities and line breaks, and the full satellite
 * model */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "model/internal.h"

/* the place of the first occurrence of `marker` in the text: where the error must point */
static void place_of(const char* xml, const char* marker, int* line, int* col) {
  const char* p = strstr(xml, marker);
  *line = *col = 0;
  if (!p) return;
  *line = 1;
  *col = 1;
  for (const char* q = xml; q < p; q++) {
    if (*q == '\n') {
      (*line)++;
      *col = 1;
    } else if (((unsigned char)*q & 0xC0) != 0x80) {
      (*col)++;
    }
  }
}

#define EXPECT_ERROR(xml, marker, msg) expect_error(__LINE__, xml, marker, msg)
static void expect_error(int at, const char* xml, const char* marker, const char* msg) {
  base_diags d = {0};
  mdl_model* m = mdl_read_string(xml, "t.xml", &d);
  int line, col;
  place_of(xml, marker, &line, &col);
  const base_diag* e = NULL;
  for (int i = 0; i < d.n && !e; i++)
    if (!d.items[i].is_warning) e = &d.items[i];
  int ok = m == NULL && d.nerrors == 1 && e && e->loc.line == line && e->loc.col == col &&
           strstr(e->msg, msg) && e->loc.file && strcmp(e->loc.file, "t.xml") == 0;
  CHECK(ok);
  if (!ok) {
    fprintf(stderr, "  case at line %d: want one error at %d:%d containing '%s', got:\n", at, line,
            col, msg);
    base_diags_print(&d, stderr);
  }
  mdl_free(m);
  base_diags_free(&d);
}

#define MODEL(body) "<model name='t'>\n" body "</model>\n"

static void test_xml_and_schema(void) {
  EXPECT_ERROR(MODEL("  <body name='B' parent='N'>\n"), "</model>",
               "</model> does not close <body> (opened at line 2)");
  EXPECT_ERROR(MODEL("  <parameter name='a' value='1 & 2'/>\n"), "& 2", "a bare '&'");
  EXPECT_ERROR(MODEL("  <output name='a' value='1 < 2'/>\n"), "< 2", "'<' in an attribute value");
  EXPECT_ERROR("<foo name='x'/>\n", "<foo", "the root element must be <model>, not <foo>");
  EXPECT_ERROR(MODEL("  <bodyy name='B' parent='N'/>\n"), "<bodyy",
               "<bodyy> is not allowed in <model>; expected one of: parameter,");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N'><point name='P' body='B' at='0,0,0'/></body>\n"),
               "<point", "<point> is not allowed in <body>");
  EXPECT_ERROR(MODEL("  <body parent='N'/>\n"), "<body", "<body> needs the attribute 'name'");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N' mas='1'/>\n"),
               "mas=", "<body> has no attribute 'mas'");
  EXPECT_ERROR(MODEL("  <parameter name='1x' value='1'/>\n"), "1x",
               "name of <parameter>: '1x' is not a name");
  EXPECT_ERROR(MODEL("  <force name='f' body='N' point='a.b.c' vector='N.x'/>\n"), "a.b.c",
               "point of <force>: 'a.b.c' is not a name (like P, B.origin or B.cm)");
  EXPECT_ERROR(MODEL("  <experiment stop='soon'/>\n"), "soon",
               "stop of <experiment>: 'soon' is not a number");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N'><rotation dofs='a' axes='x'/></body>\n"), "x'/>",
               "axes of <rotation>: 'x' is not an integer");
  /* at the text itself, not at the element that holds it */
  EXPECT_ERROR(MODEL("  <gravity vector='N.x'>down</gravity>\n"), "down",
               "<gravity> must not contain text");
  EXPECT_ERROR("<model/>\n", "<model", "<model> needs the attribute 'name'");
}

static void test_names_and_parents(void) {
  EXPECT_ERROR(MODEL("  <parameter name='m' value='1'/>\n  <input name='m'/>\n"), "m'/>\n</",
               "duplicate name 'm': already a parameter (line 2)");
  EXPECT_ERROR(MODEL("  <parameter name='q_x' value='1'/>\n  <body name='B' "
                     "parent='N'><translation dof='x' direction='N.x'/></body>\n"),
               "x' dir",
               "dof 'x' makes coordinate 'q_x', but 'q_x' is already a parameter (line 2)");
  EXPECT_ERROR(MODEL("  <parameter name='t' value='1'/>\n"), "t' v", "the name 't' is reserved");
  EXPECT_ERROR(MODEL("  <input name='length'/>\n"), "length", "the name 'length' is reserved");
  EXPECT_ERROR(MODEL("  <body name='bus' parent='N'/>\n  <body name='C' parent='buss'/>\n"), "buss",
               "unknown body 'buss' (parent); did you mean 'bus'?");
  EXPECT_ERROR(MODEL("  <parameter name='p' value='1'/>\n  <body name='C' parent='p'/>\n"),
               "p'/>\n</", "parent 'p' is a parameter, not a body");
  EXPECT_ERROR(MODEL("  <body name='A' parent='B'/>\n  <body name='B' parent='N'/>\n"),
               "B'/>\n  <body", "body 'A' comes before its parent 'B' (line 3)");
  EXPECT_ERROR(MODEL("  <body name='A' parent='B'/>\n  <body name='B' parent='A'/>\n"),
               "B'/>\n  <body", "bodies form a parent cycle: A -> B -> A");
  EXPECT_ERROR(MODEL("  <body name='A' parent='A'/>\n"), "A'/>",
               "body 'A' cannot be its own parent");
}

static void test_joints(void) {
  EXPECT_ERROR(
      MODEL("  <body name='B' parent='N'>\n"
            "    <translation dof='a' direction='N.x'/><translation dof='b' direction='N.y'/>\n"
            "    <translation dof='c' direction='N.z'/><translation dof='d' direction='N.x'/>\n"
            "  </body>\n"),
      "<translation dof='d'", "body 'B' has more than 3 translations");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N'><rotation dofs='a b' axes='1 2'/></body>\n"),
               "b' axes",
               "body 'B' has 2 rotations, but a joint allows 0, 1 or 3; model two rotations with a "
               "massless intermediate body");
  EXPECT_ERROR(
      MODEL("  <body name='B' parent='N'><rotation dofs='a b c d' axes='1 2 3 1'/></body>\n"),
      "d' axes", "body 'B' has 4 rotations");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N'><rotation dofs='a' axes='1'/><rotation dofs='b' "
                     "axes='2'/></body>\n"),
               "<rotation dofs='b'", "body 'B' has a second <rotation>");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N'><rotation dofs='a b c' axes='1 2'/></body>\n"),
               "1 2'", "rotation of body 'B' has 3 dofs but 2 axes");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N'><rotation dofs='a' axes='1 2'/></body>\n"),
               "2'/>", "rotation of body 'B' has 1 dof but 2 axes");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N'><rotation dofs='a b c' axes='1 4 2'/></body>\n"),
               "4 2", "rotation axis '4' of body 'B' must be 1, 2 or 3");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N'><rotation dofs='a' axes='0'/></body>\n"), "0'",
               "rotation axis '0' of body 'B' must be 1, 2 or 3");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N'><rotation dofs='a b c' axes='2 3 3'/></body>\n"),
               "3'/>", "rotation axes of body 'B' repeat axis 3 in a row");
  /* an Euler sequence repeats an axis, but not consecutively */
  base_diags d = {0};
  mdl_model* m = mdl_read_string(
      MODEL("  <body name='B' parent='N'><rotation dofs='a b c' axes='3 1 3'/></body>\n"), "t.xml",
      &d);
  CHECK(m && m->bodies[0].nrot == 3 && m->bodies[0].rot_axes[0] == 3 &&
        m->bodies[0].rot_axes[1] == 1 && m->bodies[0].rot_axes[2] == 3);
  mdl_free(m);
  base_diags_free(&d);

  EXPECT_ERROR(
      MODEL("  <body name='B' parent='N'><translation dof='a' direction='0*N.x'/></body>\n"),
      "0*N.x", "direction of translation 'a' is zero");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N'><translation dof='a' "
                     "direction='N.x'/><translation dof='b' direction='-2*N.x'/></body>\n"),
               "-2*N.x", "directions of translations 'a' and 'b' are parallel");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N'><translation dof='a' "
                     "direction='N.x'/><translation dof='b' direction='N.y'/>"
                     "<translation dof='c' direction='N.x + N.y'/></body>\n"),
               "N.x + N.y", "directions of translations 'a', 'b' and 'c' lie in one plane");
  /* rot defaults to parent axis i1, ref to parent axis i1 mod 3 + 1 */
  EXPECT_ERROR(
      MODEL("  <body name='B' parent='N'><rotation dofs='a' axes='1' rot='N.y'/></body>\n"), "N.y",
      "rot of body 'B' is parallel to the default ref (parent axis 2); give ref too");
  EXPECT_ERROR(
      MODEL("  <body name='B' parent='N'><rotation dofs='a' axes='3' ref='-2*N.z'/></body>\n"),
      "-2*N.z", "ref of body 'B' is parallel to rot");
  EXPECT_ERROR(
      MODEL("  <body name='B' parent='N'><rotation dofs='a' axes='3' rot='0*N.z'/></body>\n"),
      "0*N.z", "rot of body 'B' is zero");
}

static void test_mass_and_inertia(void) {
  EXPECT_ERROR(
      MODEL("  <parameter name='m' value='3'/>\n  <body name='B' parent='N' mass='1 - m'/>\n"),
      "1 - m", "mass of body 'B' is negative (-2)");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N' mass='1/0'/>\n"), "1/0",
               "mass of body 'B' is not a finite number");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N' mass='1, 2'/>\n"), "2'/>",
               "mass of body 'B' must be one expression, but has 2 values");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N' cm='0, 0'/>\n"), "0, 0'",
               "cm of body 'B' needs 3 comma-separated values, but has 2");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N' joint='0, 0, 0, 9'/>\n"), "9'",
               "joint of body 'B' needs 3 comma-separated values, but has 4");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N' cm='0, 0 +, 0'/>\n"), ", 0'",
               "expected an expression, found ','");
  /* [[1,2,0],[2,1,0],[0,0,1]] has eigenvalues -1, 1, 3 */
  EXPECT_ERROR(MODEL("  <parameter name='I' value='1'/>\n  <body name='B' parent='N' inertia='I, "
                     "I, I, 2*I, 0, 0'/>\n"),
               "I, I, I, 2",
               "inertia of body 'B' is not positive semi-definite: principal moments -1, 1, 3");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N' inertia='1, 1, -0.5, 0, 0, 0'/>\n"), "1, 1, -0.5",
               "not positive semi-definite");

  /* positive semi-definite at the edge of the triangle inequality: no diagnostic at all
   * ([[2,.5,.5],[.5,2,.5],[.5,.5,2]]: 1.5, 1.5, 3 and 3 = 1.5 + 1.5; a rod: 0, 1, 1) */
  const char* fine[] = {
      MODEL("  <body name='B' parent='N' inertia='2, 2, 2, 0.5, 0.5, 0.5'/>\n"),
      MODEL("  <body name='B' parent='N' inertia='0, 1, 1, 0, 0, 0'/>\n"),
      MODEL("  <body name='B' parent='N' inertia='0, 0, 0, 0, 0, 0'/>\n"),
  };
  for (int i = 0; i < 3; i++) {
    base_diags d = {0};
    mdl_model* m = mdl_read_string(fine[i], "t.xml", &d);
    CHECK(m != NULL && d.n == 0);
    mdl_free(m);
    base_diags_free(&d);
  }
  /* the triangle inequality violated: a warning, and the model is still read */
  const char* tri = MODEL("  <body name='B' parent='N' inertia='1, 1, 3, 0, 0, 0'/>\n");
  base_diags d = {0};
  mdl_model* m = mdl_read_string(tri, "t.xml", &d);
  int line, col;
  place_of(tri, "1, 1, 3", &line, &col);
  CHECK(m != NULL);
  CHECK(d.n == 1 && d.nerrors == 0);
  CHECK(d.n == 1 && d.items[0].is_warning && d.items[0].loc.line == line &&
        d.items[0].loc.col == col);
  CHECK(d.n == 1 && strstr(d.items[0].msg,
                           "violates the triangle inequality of principal moments (3 > 1 + 1)"));
  mdl_free(m);
  base_diags_free(&d);
}

#define BODIES                                                         \
  "  <body name='A' parent='N'><rotation dofs='a' axes='1'/></body>\n" \
  "  <body name='B' parent='A'><rotation dofs='b' axes='2'/></body>\n" \
  "  <point name='PA' body='A' at='1, 0, 0'/>\n"

static void test_loads_small_experiment(void) {
  EXPECT_ERROR(MODEL(BODIES "  <force name='f' body='B' point='PA' vector='B.x'/>\n"), "PA' v",
               "point 'PA' of force 'f' is fixed in 'A', not in 'B'");
  EXPECT_ERROR(MODEL(BODIES "  <force name='f' body='B' point='PB' vector='B.x'/>\n"), "PB",
               "unknown point 'PB' (point of application); did you mean 'PA'?");
  EXPECT_ERROR(MODEL(BODIES "  <force name='f' body='B' point='B' vector='B.x'/>\n"), "B' v",
               "point of application 'B' is a body; use B.origin or B.cm");
  EXPECT_ERROR(MODEL(BODIES "  <force name='f' body='B' point='B.tip' vector='B.x'/>\n"), "B.tip",
               "'B.tip' is not a point");
  EXPECT_ERROR(MODEL(BODIES "  <moment name='mo' body='Q' vector='B.x'/>\n"), "Q'",
               "unknown body 'Q' (body acted on)");
  EXPECT_ERROR(MODEL(BODIES "  <moment name='mo' body='B' vector='B.x' reaction='B'/>\n"), "B'/>",
               "moment 'mo' has its reaction on the body it acts on");
  EXPECT_ERROR(MODEL(BODIES "  <lineforce name='s' point1='PA' point2='PA' magnitude='1'/>\n"),
               "PA' magnitude", "lineforce 's' joins point 'PA' to itself");
  EXPECT_ERROR(MODEL(BODIES "  <point name='P2' body='C' at='0, 0, 0'/>\n"), "C' at",
               "unknown body 'C' (body of a point)");
  {
    /* two points of one body: a warning only */
    const char* x =
        MODEL(BODIES "  <lineforce name='s' point1='PA' point2='A.cm' magnitude='1'/>\n");
    base_diags d = {0};
    mdl_model* m = mdl_read_string(x, "t.xml", &d);
    int line, col;
    place_of(x, "A.cm", &line, &col);
    CHECK(m && d.n == 1 && d.items[0].is_warning && d.items[0].loc.line == line &&
          d.items[0].loc.col == col);
    mdl_free(m);
    base_diags_free(&d);
  }
  EXPECT_ERROR(
      MODEL(BODIES "  <parameter name='k' value='1'/>\n  <small names='q_a k'/>\n"), "k'/>",
      "small: 'k' is a parameter; only coordinates q_<dof> and speeds u_<dof> can be small");
  EXPECT_ERROR(MODEL(BODIES "  <small names='q_a  b'/>\n"), "b'/>\n</",
               "small: unknown name 'b'; the coordinate of dof 'b' is 'q_b'");
  EXPECT_ERROR(MODEL(BODIES "  <small names='u_aa'/>\n"), "u_aa",
               "small: unknown name 'u_aa'; did you mean 'u_a'?");
  EXPECT_ERROR(MODEL("  <gravity vector='N.z'/>\n  <gravity vector='N.z'/>\n"),
               "<gravity vector='N.z'/>\n</", "<gravity> is given twice (first at line 2)");
  EXPECT_ERROR(MODEL("  <experiment start='2' stop='1'/>\n"), "1'/>",
               "experiment stop (1) must be after start (2)");
  EXPECT_ERROR(MODEL("  <experiment step='0'/>\n"), "0'/>", "experiment step must be positive");
  EXPECT_ERROR(MODEL("  <experiment tolerance='-1'/>\n"), "-1'/>",
               "experiment tolerance must be positive");
  EXPECT_ERROR(MODEL("  <experiment stop='INF'/>\n"), "INF",
               "stop of <experiment> must be a finite number");
  {
    base_diags d = {0};
    mdl_model* m = mdl_read_string(
        MODEL(BODIES "  <small names='q_a u_a q_a u_b'/>\n  <small names='q_b'/>\n"), "t.xml", &d);
    CHECK(m && m->nsmall == 4); /* the repeated q_a once */
    CHECK(m && m->small[0] == 0 && !m->small_is_speed[0] && m->small[1] == 0 &&
          m->small_is_speed[1]);
    CHECK(m && m->small[2] == 1 && m->small_is_speed[2] && m->small[3] == 1 &&
          !m->small_is_speed[3]);
    CHECK(m && !m->has_experiment && m->start_time == 0 && m->stop_time == 1);
    mdl_free(m);
    base_diags_free(&d);
  }
}

/* <nominal>: typical magnitudes of states, positive constants; the default where none is
 * given is the magnitude of the start value, else 1 (mdl_state_nominal) */
static void test_nominal(void) {
  {
    base_diags d = {0};
    mdl_model* m = mdl_read_string(
        MODEL("  <parameter name='k' value='0.25'/>\n" BODIES
              "  <nominal name='q_b' value='1e-3*k'/>\n  <nominal name='u_a' value='20'/>\n"
              "  <initial name='q_a' value='-3'/>\n"),
        "t.xml", &d);
    CHECK(m && d.n == 0 && m->q_nominal && m->u_nominal);
    if (m && m->q_nominal && m->u_nominal) {
      CHECK_NEAR(m->q_nominal[1], 2.5e-4, 1e-19);
      CHECK(m->u_nominal[0] == 20 && m->q_nominal[0] == 0 && m->u_nominal[1] == 0);
      CHECK_NEAR(mdl_state_nominal(m, 0, 1), 2.5e-4, 1e-19); /* given */
      CHECK(mdl_state_nominal(m, 0, 0) == 3);                 /* |start| */
      CHECK(mdl_state_nominal(m, 1, 1) == 1);                 /* start 0: 1 */
      CHECK(mdl_state_nominal(m, 1, 0) == 20);
    }
    mdl_free(m);
    base_diags_free(&d);
  }
  EXPECT_ERROR(MODEL(BODIES "  <nominal name='q_a' value='0.0'/>\n"), "0.0'",
               "nominal of 'q_a' must be positive (it is 0)");
  EXPECT_ERROR(MODEL(BODIES "  <nominal name='q_a' value='-1e-3'/>\n"), "-1e-3",
               "nominal of 'q_a' must be positive (it is -0.001)");
  EXPECT_ERROR(MODEL(BODIES "  <nominal name='u_b' value='1'/>\n  <nominal name='u_b' value='2'/>\n"),
               "u_b' value='2'", "nominal: 'u_b' is given twice (first at line");
  EXPECT_ERROR(MODEL(BODIES "  <parameter name='k' value='1'/>\n  <nominal name='k' value='1'/>\n"),
               "k' value='1'/>\n</",
               "nominal: 'k' is a parameter; only coordinates q_<dof> and speeds u_<dof> have "
               "nominals");
  EXPECT_ERROR(MODEL(BODIES "  <nominal name='q_a' value='1 + q_b'/>\n"), "q_b'",
               "nominal of 'q_a' must be constant (numbers and parameters), but uses "
               "coordinate 'q_b'");
}

/* <initial>: start values of coordinates and speeds, constants of numbers and parameters */
static void test_initial(void) {
  {
    base_diags d = {0};
    mdl_model* m = mdl_read_string(
        MODEL("  <parameter name='k' value='0.25'/>\n"
              "  <parameter name='w' value='4*k'/>\n" BODIES "  <initial name='q_b' value='2*k'/>\n"
              "  <initial name='u_b' value='-w^2 + 1/(2*w)'/>\n"
              "  <initial name='u_a' value='3'/>\n"),
        "t.xml", &d);
    CHECK(m && d.n == 0 && m->ndofs == 2 && m->q_start && m->u_start);
    if (m && m->q_start && m->u_start) {
      CHECK(m->q_start[0] == 0 && m->u_start[0] == 3);
      CHECK_NEAR(m->q_start[1], 0.5, 1e-15);
      CHECK_NEAR(m->u_start[1], -0.5, 1e-15); /* w = 1 */
    }
    mdl_free(m);
    base_diags_free(&d);
  }
  {
    /* without <initial> every state starts at 0 */
    base_diags d = {0};
    mdl_model* m = mdl_read_string(MODEL(BODIES), "t.xml", &d);
    CHECK(m && m->q_start && m->u_start && m->q_start[0] == 0 && m->q_start[1] == 0 &&
          m->u_start[0] == 0 && m->u_start[1] == 0);
    mdl_free(m);
    base_diags_free(&d);
  }
  EXPECT_ERROR(MODEL(BODIES "  <initial name='q_c' value='1'/>\n"), "q_c",
               "initial: unknown name 'q_c'; did you mean 'q_a'?");
  EXPECT_ERROR(MODEL(BODIES "  <initial name='b' value='1'/>\n"), "b' value",
               "initial: unknown name 'b'; the coordinate of dof 'b' is 'q_b' and its speed 'u_b'");
  EXPECT_ERROR(MODEL(BODIES "  <initial name='zzzz' value='1'/>\n"), "zzzz",
               "initial: unknown name 'zzzz'");
  EXPECT_ERROR(MODEL(BODIES "  <parameter name='k' value='1'/>\n  <initial name='k' value='1'/>\n"),
               "k' value='1'/>\n</",
               "initial: 'k' is a parameter; only coordinates q_<dof> and speeds u_<dof> have "
               "initial values");
  EXPECT_ERROR(MODEL(BODIES "  <initial name='A' value='1'/>\n"), "A' value",
               "initial: 'A' is a body; only coordinates");
  EXPECT_ERROR(MODEL(BODIES "  <initial name='q_a' value='1 + q_b'/>\n"), "q_b'",
               "initial value of 'q_a' must be constant (numbers and parameters), but uses "
               "coordinate 'q_b'");
  EXPECT_ERROR(MODEL(BODIES "  <input name='T'/>\n  <initial name='u_a' value='2*T'/>\n"),
               "T'/>\n</",
               "initial value of 'u_a' must be constant (numbers and parameters), but uses input "
               "'T'");
  EXPECT_ERROR(MODEL(BODIES "  <initial name='u_a' value='sin(t)'/>\n"), "t)",
               "initial value of 'u_a' must be constant (numbers and parameters), but uses time");
  EXPECT_ERROR(MODEL(BODIES "  <initial name='u_a' value='mag(vel(A.cm))'/>\n"), "vel(",
               "initial value of 'u_a' must be constant (numbers and parameters), but uses vel()");
  EXPECT_ERROR(MODEL(BODIES "  <initial name='u_a' value='2*N.x'/>\n"), "N.x",
               "initial value of 'u_a' must be a scalar, but 'N.x' is a unit vector");
  EXPECT_ERROR(MODEL(BODIES "  <initial name='u_a' value='1, 2'/>\n"), "2'/>\n</",
               "initial value of 'u_a' must be one expression, but has 2 values");
  EXPECT_ERROR(MODEL(BODIES "  <initial name='u_a' value='1 +'/>\n"), "'/>\n</",
               "expected an expression, found the end");
  EXPECT_ERROR(MODEL(BODIES "  <initial name='q_b' value='sqrt(-1)'/>\n"), "sqrt",
               "initial value of 'q_b' is not a finite number");
  EXPECT_ERROR(MODEL(BODIES "  <initial name='q_b' value='1'/>\n  <initial name='u_b' value='2'/>\n"
                            "  <initial name='q_b' value='3'/>\n"),
               "q_b' value='3", "initial: 'q_b' is given twice (first at line 5)");
  EXPECT_ERROR(MODEL(BODIES "  <initial name='q_b'/>\n"), "<initial",
               "<initial> needs the attribute 'value'");
  EXPECT_ERROR(MODEL(BODIES "  <initial value='1'/>\n"), "<initial",
               "<initial> needs the attribute 'name'");
  EXPECT_ERROR(MODEL(BODIES "  <initial name='q_b' value='1' unit='rad'/>\n"),
               "unit=", "<initial> has no attribute 'unit'");
}

/* places survive entities, line breaks inside values, tabs, CRLF and non-ASCII text */
static void test_positions(void) {
  EXPECT_ERROR(MODEL("  <output name='o' value='if(t &lt; 1, 2, 3) + zz'/>\n"), "zz",
               "unknown name 'zz'");
  EXPECT_ERROR(MODEL("  <output name='o' value=\"if(t &lt; 1, 2, 3) &lt; 4\"/>\n"), "&lt; 4",
               "comparison '<' is allowed only");
  EXPECT_ERROR(MODEL("  <output name='o' value='&#x31; + &quot;'/>\n"), "&quot;",
               "unexpected character '\"'");
  EXPECT_ERROR(MODEL("  <output name='o'\n     value='1 +\n            2 *\n\t\tbad'/>\n"), "bad",
               "unknown name 'bad'");
  EXPECT_ERROR("<model name='t'>\r\n  <output name='o' value='1 + bad'/>\r\n</model>\r\n", "bad",
               "unknown name 'bad'");
  EXPECT_ERROR(MODEL("  <output description='\xc3\xa9t\xc3\xa9' name='o' value='1 + bad'/>\n"),
               "bad", "unknown name 'bad'");
  EXPECT_ERROR(
      MODEL("  <!-- <output name='x' value='bad'/> -->\n  <output name='o' value='2 * bad'/>\n"),
      "bad'/>\n</", "unknown name 'bad'");
  EXPECT_ERROR(MODEL("  <output name='o' value = \"2 * bad\"/>\n"), "bad", "unknown name 'bad'");
}

static void test_file(void) {
  base_diags d = {0};
  CHECK(mdl_read_file("tests/data/model/no-such-file.xml", &d) == NULL);
  CHECK(d.nerrors == 1 && d.items[0].code == BASE_ERR_IO);
  base_diags_free(&d);
}

/* every node typed and every name resolved */
static int typed(const mdl_ast* e) {
  if (!e) return 0;
  if (e->kind == MDL_NAME && e->index < 0 && e->ref != MDL_REF_TIME && e->ref != MDL_REF_BODY &&
      e->ref != MDL_REF_UNIT)
    return 0;
  if (e->kind == MDL_NAME && e->ref == MDL_REF_UNIT && (e->axis < 0 || e->axis > 2)) return 0;
  if (e->kind == MDL_CMP && e->type != MDL_BOOL) return 0;
  if (e->kind != MDL_CMP && e->kind != MDL_NAME && e->kind != MDL_CALL && e->type != MDL_SCALAR &&
      e->type != MDL_VECTOR)
    return 0;
  if (!e->loc.file || e->loc.line < 1 || e->loc.col < 1) return 0;
  for (int i = 0; i < e->n; i++)
    if (!typed(e->a[i])) return 0;
  return 1;
}

static void test_satellite(void) {
  base_diags d = {0};
  mdl_model* m = mdl_read_file("tests/data/model/satellite.xml", &d);
  base_diags_print(&d, stderr);
  CHECK(m != NULL);
  if (!m) return;
  /* the published-style bus inertia breaks the triangle inequality: one warning */
  CHECK(d.n == 1 && d.nerrors == 0 && d.items[0].is_warning && d.items[0].loc.line == 37 &&
        d.items[0].loc.col == 18);
  CHECK(strcmp(m->name, "satellite") == 0 &&
        strcmp(m->file, "tests/data/model/satellite.xml") == 0);
  CHECK(m->nparams == 26 && m->ninputs == 2 && m->nbodies == 5 && m->ndofs == 10);
  CHECK(m->npoints == 1 + 2 * 5 + 2 && m->nloads == 5 && m->noutputs == 4);
  const char* bodies[] = {"B", "C", "D", "E", "F"};
  int parents[] = {-1, 0, 1, 0, 3}, ntrans[] = {3, 0, 0, 0, 0}, nrot[] = {3, 1, 1, 1, 1};
  for (int i = 0; i < 5; i++) {
    const mdl_body* b = &m->bodies[i];
    CHECK(strcmp(b->name, bodies[i]) == 0 && b->parent == parents[i]);
    CHECK(b->ntrans == ntrans[i] && b->nrot == nrot[i]);
    CHECK(b->origin_point == 1 + 2 * i && b->cm_point == 2 + 2 * i);
    CHECK(m->points[b->cm_point].is_cm && m->points[b->cm_point].body == i);
    CHECK(!m->points[b->origin_point].is_cm && m->points[b->origin_point].body == i);
    for (int k = 0; k < 3; k++) CHECK(m->points[b->cm_point].at[k] == b->cm[k]);
    CHECK(typed(b->mass));
    for (int k = 0; k < 3; k++) CHECK(typed(b->cm[k]) && typed(b->joint[k]));
    for (int k = 0; k < 6; k++) CHECK(typed(b->inertia[k]));
    for (int k = 0; k < b->ntrans; k++)
      CHECK(typed(b->trans_dir[k]) && b->trans_dir[k]->type == MDL_VECTOR);
  }
  CHECK(strcmp(m->points[0].name, "N.origin") == 0 && m->points[0].body == -1);
  CHECK(strcmp(m->points[3].name, "C.origin") == 0 && strcmp(m->points[4].name, "C.cm") == 0);
  CHECK(strcmp(m->points[11].name, "tip") == 0 && m->points[11].body == 4);
  CHECK(strcmp(m->points[12].name, "anchor") == 0 && m->points[12].body == 0);
  CHECK(mdl_eval_const(m, m->points[11].at[1]) == -2 * m->params[19].value);
  const mdl_body* B = &m->bodies[0];
  CHECK(B->rot_axes[0] == 1 && B->rot_axes[1] == 2 && B->rot_axes[2] == 3);
  CHECK(B->trans_dir[1]->kind == MDL_NAME && B->trans_dir[1]->ref == MDL_REF_UNIT &&
        B->trans_dir[1]->index == -1 && B->trans_dir[1]->axis == 1);
  CHECK(B->mass->ref == MDL_REF_PARAM && B->mass->index == 0);
  CHECK(B->d_rot == NULL && B->d_ref == NULL);
  CHECK(m->bodies[1].rot_axes[0] == 3 && m->bodies[1].d_rot == NULL);
  const mdl_body* D = &m->bodies[2];
  CHECK(D->d_rot && D->d_rot->ref == MDL_REF_UNIT && D->d_rot->index == 1 && D->d_rot->axis == 0);
  CHECK(D->d_ref == NULL);
  CHECK(m->bodies[4].d_ref && m->bodies[4].d_ref->index == 3 && m->bodies[4].d_ref->axis == 1);
  CHECK(mdl_eval_const(m, m->bodies[3].mass) == 0); /* E is massless by default */
  /* dofs: body order, translations before rotations */
  const char* dofs[] = {"x", "y", "z", "roll", "pitch", "yaw", "clock", "tilt", "flex1", "flex2"};
  int dof_body[] = {0, 0, 0, 0, 0, 0, 1, 2, 3, 4}, dof_rot[] = {0, 0, 0, 1, 1, 1, 1, 1, 1, 1};
  int dof_slot[] = {0, 1, 2, 0, 1, 2, 0, 0, 0, 0};
  for (int i = 0; i < 10; i++) {
    CHECK(strcmp(m->dofs[i].name, dofs[i]) == 0 && m->dofs[i].body == dof_body[i]);
    CHECK(m->dofs[i].is_rotation == dof_rot[i] && m->dofs[i].slot == dof_slot[i]);
  }
  CHECK(B->trans_dof[2] == 2 && B->rot_dof[0] == 3 && B->rot_dof[2] == 5 &&
        m->bodies[4].rot_dof[0] == 9);
  /* parameters evaluated in order */
  CHECK(strcmp(m->params[19].name, "L8") == 0 && m->params[19].value == 1.0 * 2.5);
  CHECK(strcmp(m->params[25].name, "L0") == 0);
  CHECK_NEAR(m->params[25].value, sqrt(2.5 * 2.5 + 1.0), 1e-15);
  CHECK(strcmp(m->params[19].description, "half the boom length") == 0);
  CHECK(strcmp(m->params[0].unit, "kg") == 0 && strcmp(m->params[1].description, "") == 0);
  CHECK(m->inputs[0].start == 0 && m->inputs[1].start == 0.5 &&
        strcmp(m->inputs[1].unit, "N") == 0);
  /* loads */
  const mdl_load* L = m->loads;
  CHECK(L[0].kind == MDL_MOMENT && L[0].body == 1 && L[0].reaction == 0 &&
        L[0].expr->type == MDL_VECTOR);
  CHECK(L[2].kind == MDL_MOMENT && L[2].body == 4 && L[2].reaction == 3);
  CHECK(L[3].kind == MDL_FORCE && L[3].body == 0 && L[3].point == 2 && L[3].reaction == -2);
  CHECK(L[4].kind == MDL_LINEFORCE && L[4].point == 11 && L[4].point2 == 12);
  const mdl_ast* mag = L[4].expr;
  CHECK(mag->kind == MDL_CALL && strcmp(mag->name, "if") == 0 && mag->n == 3 &&
        mag->type == MDL_SCALAR);
  CHECK(mag->a[0]->kind == MDL_CMP && mag->a[0]->op == MDL_GT &&
        mag->a[0]->a[0]->ref == MDL_REF_LOCAL && mag->a[0]->a[0]->index == 0);
  /* `&gt;` in the file: the comparison sits at the entity */
  CHECK(mag->a[0]->loc.line == 65 && mag->a[0]->loc.col == 35);
  CHECK(mag->a[1]->a[1]->kind == MDL_MUL && mag->a[1]->a[1]->a[1]->ref == MDL_REF_LOCAL &&
        mag->a[1]->a[1]->a[1]->index == 1);
  const mdl_ast* flex = L[1].expr; /* -(K1*q_flex1 + C1*u_flex1)*B.z */
  CHECK(flex->kind == MDL_MUL && flex->a[0]->kind == MDL_NEG && flex->a[1]->ref == MDL_REF_UNIT &&
        flex->a[1]->index == 0 && flex->a[1]->axis == 2);
  CHECK(flex->a[0]->a[0]->a[0]->a[1]->ref == MDL_REF_COORD &&
        flex->a[0]->a[0]->a[0]->a[1]->index == 8);
  CHECK(flex->a[0]->a[0]->a[1]->a[1]->ref == MDL_REF_SPEED &&
        flex->a[0]->a[0]->a[1]->a[1]->index == 8);
  for (int i = 0; i < 5; i++) CHECK(typed(L[i].expr));
  /* outputs */
  const mdl_ast* tipx = m->outputs[1].expr;
  CHECK(tipx->type == MDL_SCALAR && tipx->a[0]->kind == MDL_CALL && tipx->a[0]->type == MDL_VECTOR);
  CHECK(tipx->a[0]->a[0]->ref == MDL_REF_POINT && tipx->a[0]->a[0]->index == 11 &&
        tipx->a[0]->a[0]->type == MDL_POINTT);
  const mdl_ast* spin = m->outputs[2].expr;
  CHECK(spin->a[0]->a[0]->ref == MDL_REF_BODY && spin->a[0]->a[0]->index == 1 &&
        spin->a[0]->a[0]->type == MDL_BODYT);
  CHECK(m->outputs[3].expr->a[0]->a[0]->index == 2); /* vel(B.cm) */
  CHECK(m->outputs[0].expr->ref == MDL_REF_COORD && m->outputs[0].expr->index == 5);
  for (int i = 0; i < 4; i++)
    CHECK(typed(m->outputs[i].expr) && m->outputs[i].expr->type == MDL_SCALAR);
  CHECK(strcmp(m->outputs[2].unit, "rad/s") == 0);
  /* small, experiment, gravity */
  CHECK(m->nsmall == 4 && m->small[0] == 8 && !m->small_is_speed[0] && m->small_is_speed[1] &&
        m->small[3] == 9 && m->small_is_speed[3]);
  CHECK(m->has_experiment && m->start_time == 0 && m->stop_time == 100 && m->step_size == 0.01 &&
        m->tolerance == 1e-8);
  CHECK(m->gravity == NULL);
  mdl_free(m);
  base_diags_free(&d);
}

/* coordinates="euler": four coordinates q_<body>_e0..e3 for the three angles, started from the
 * angles' initial values; the errors of the attribute */
static void test_euler_coordinates(void) {
#define EBODY(extra)                                                                  \
  "  <body name='B' parent='N' mass='1' inertia='1, 2, 3, 0, 0, 0'>\n"                 \
  "    <translation dof='x' direction='N.x'/>\n"                                     \
  "    <rotation dofs='a b c' axes='1 2 3' coordinates='euler'/>\n  </body>\n" extra
  base_diags d = {0};
  mdl_model* m = mdl_read_string(MODEL(EBODY("  <initial name='q_a' value='0.5'/>\n"
                                             "  <initial name='q_x' value='2'/>\n"
                                             "  <nominal name='u_a' value='3'/>\n"
                                             "  <output name='y' value='q_B_e1 + q_b'/>\n")),
                                 "t.xml", &d);
  CHECK(m && d.nerrors == 0);
  if (m) {
    CHECK(m->ndofs == 4 && m->ncoords == 5 && m->bodies[0].euler);
    CHECK(strcmp(m->coords[0].name, "q_x") == 0 && m->coords[0].euler == -1);
    for (int k = 0; k < 4; k++) {
      char want[16];
      snprintf(want, sizeof want, "q_B_e%d", k);
      CHECK(strcmp(m->coords[1 + k].name, want) == 0 && m->coords[1 + k].euler == k &&
            m->coords[1 + k].dof == m->bodies[0].rot_dof[0]);
    }
    CHECK(m->dof_coord[0] == 0 && m->dof_coord[1] == 1 && m->dof_coord[3] == 1);
    /* a rotation by 0.5 about axis 1: e = (cos 0.25, sin 0.25, 0, 0) */
    CHECK(m->coord_start[0] == 2.0);
    CHECK(fabs(m->coord_start[1] - cos(0.25)) < 1e-16 && fabs(m->coord_start[2] - sin(0.25)) < 1e-16);
    CHECK(m->coord_start[3] == 0.0 && m->coord_start[4] == 0.0);
    for (int k = 1; k < 5; k++) CHECK(m->coord_nominal[k] == 1.0);
    CHECK(m->coord_nominal[0] == 2.0 && mdl_state_nominal(m, 1, 1) == 3.0);
    const mdl_ast* y = m->outputs[0].expr;
    CHECK(y->kind == MDL_ADD && y->a[0]->ref == MDL_REF_EULER && y->a[0]->index == 2 &&
          y->a[1]->ref == MDL_REF_COORD);
  }
  mdl_free(m);
  base_diags_free(&d);
  /* the product of the three axis rotations */
  double e[4];
  mdl_euler_from_angles((const int[]){3, 1, 3}, (const double[]){0.4, 0.0, -0.4}, e);
  CHECK(fabs(e[0] - 1.0) < 1e-16 && fabs(e[1]) + fabs(e[2]) + fabs(e[3]) < 1e-16);
  mdl_euler_from_angles((const int[]){1, 2, 3}, (const double[]){0.0, 1.0, 0.0}, e);
  CHECK(fabs(e[0] - cos(0.5)) < 1e-16 && fabs(e[2] - sin(0.5)) < 1e-16);

  EXPECT_ERROR(MODEL("  <body name='B' parent='N'><rotation dofs='a' axes='1' coordinates='euler'/>"
                     "</body>\n"),
               "euler'/>", "rotation of body 'B' has 1 dof; coordinates=\"euler\" (Euler "
               "parameters) needs a joint of 3 rotations");
  EXPECT_ERROR(MODEL("  <body name='B' parent='N'><rotation dofs='a b c' axes='1 2 3' "
                     "coordinates='quaternion'/></body>\n"),
               "quaternion'", "coordinates of <rotation>: [facet 'enumeration'] The value "
               "'quaternion' is not an element of the set {'angles', 'euler'}");
  EXPECT_ERROR(MODEL(EBODY("  <parameter name='q_B_e2' value='1'/>\n")), "q_B_e2' value",
               "duplicate name 'q_B_e2': already an Euler parameter (line 4)");
  EXPECT_ERROR(MODEL(EBODY("  <nominal name='q_b' value='0.1'/>\n")), "q_b'",
               "nominal: 'q_b' is an angle of body 'B', whose coordinates are Euler parameters");
  EXPECT_ERROR(MODEL(EBODY("  <small names='u_a q_c'/>\n")), "q_c'",
               "small: 'q_c' is an angle of body 'B', whose coordinates are Euler parameters");
  EXPECT_ERROR(MODEL(EBODY("  <initial name='q_B_e0' value='1'/>\n")), "q_B_e0'",
               "'q_B_e0' is an Euler parameter");
#undef EBODY
}

int main(void) {
  test_euler_coordinates();
  test_xml_and_schema();
  test_names_and_parents();
  test_joints();
  test_mass_and_inertia();
  test_loads_small_experiment();
  test_initial();
  test_nominal();
  test_positions();
  test_file();
  test_satellite();
  CHECK_DONE();
}
