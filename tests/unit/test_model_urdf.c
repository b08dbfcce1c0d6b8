/* src/model/urdf.c through mdl_read_string: what a URDF becomes (bodies, dofs, lumped fixed
 * links with the parallel-axis theorem, body axes from the joint frame, rpy rounding, drives,
 * gravity, options); the error corpus is tests/cli/urdf_corpus */
#include <math.h>
#include <string.h>

#include "check.h"
#include "model/internal.h"

static const char* ROBOT =
    "<?xml version=\"1.0\"?>\n"
    "<robot name=\"two-link\">\n"
    "  <link name=\"base\"/>\n"
    "  <link name=\"arm\"><inertial><origin xyz=\"0 0 0.5\"/><mass value=\"2\"/>"
    "<inertia ixx=\"0.1\" iyy=\"0.1\" izz=\"0.01\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>\n"
    "  <link name=\"tip\"><inertial><mass value=\"1\"/>"
    "<inertia ixx=\"0.01\" iyy=\"0.01\" izz=\"0.01\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>\n"
    "  <link name=\"fore\"><inertial><mass value=\"1\"/>"
    "<inertia ixx=\"0.02\" iyy=\"0.02\" izz=\"0.02\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>\n"
    "  <joint name=\"shoulder\" type=\"revolute\"><origin xyz=\"0 0 1\" rpy=\"1.5708 0 0\"/>"
    "<parent link=\"base\"/><child link=\"arm\"/><axis xyz=\"0 1 0\"/>"
    "<dynamics damping=\"0.5\"/></joint>\n"
    "  <joint name=\"weld\" type=\"fixed\"><origin xyz=\"0 0 1\"/>"
    "<parent link=\"arm\"/><child link=\"tip\"/></joint>\n"
    "  <joint name=\"elbow\" type=\"prismatic\"><origin xyz=\"0 0 1\"/>"
    "<parent link=\"tip\"/><child link=\"fore\"/><axis xyz=\"1 0 0\"/></joint>\n"
    "</robot>\n";

static double c(const mdl_model* m, const mdl_ast* e) { return mdl_eval_const(m, e); }

static void test_what_a_robot_becomes(void) {
  base_diags d = {0};
  mdl_model* m = mdl_read_string(ROBOT, "r.urdf", &d);
  CHECK(m != NULL);
  if (!m) {
    base_diags_print(&d, stderr);
    return;
  }
  CHECK(strcmp(m->name, "two_link") == 0);
  CHECK(m->nbodies == 2 && m->ndofs == 2);
  CHECK(strcmp(m->bodies[0].name, "arm") == 0 && strcmp(m->bodies[1].name, "fore") == 0);
  CHECK(strcmp(m->dofs[0].name, "shoulder") == 0 && m->dofs[0].is_rotation);
  CHECK(strcmp(m->dofs[1].name, "elbow") == 0 && !m->dofs[1].is_rotation);
  /* the axis is the joint frame's y: the body keeps the joint frame's axes (rotation about 2) */
  CHECK(m->bodies[0].nrot == 1 && m->bodies[0].rot_axes[0] == 2);
  /* arm (2 kg at z 0.5) and tip (1 kg at z 1) lumped: 3 kg at z 2/3, about it
   * Ixx = 0.1 + 2 (1/6)^2 + 0.01 + 1 (1/3)^2 */
  const mdl_body* a = &m->bodies[0];
  CHECK_NEAR(c(m, a->mass), 3, 1e-15);
  CHECK_NEAR(c(m, a->cm[2]), 2.0 / 3, 1e-15);
  CHECK_NEAR(c(m, a->inertia[0]), 0.1 + 2.0 / 36 + 0.01 + 1.0 / 9, 1e-14);
  CHECK_NEAR(c(m, a->inertia[2]), 0.02, 1e-15);
  CHECK(c(m, a->inertia[3]) == 0 && c(m, a->inertia[4]) == 0 && c(m, a->inertia[5]) == 0);
  /* the joint point of the prismatic joint: tip origin (z 1) plus 1 */
  CHECK_NEAR(c(m, m->bodies[1].joint[2]), 2, 1e-15);
  /* inputs, gravity, outputs */
  CHECK(m->ninputs == 2 && strcmp(m->inputs[0].name, "tau_shoulder") == 0);
  CHECK(m->gravity != NULL);
  CHECK(m->nparams == 1 && strcmp(m->params[0].name, "g") == 0 && m->params[0].value == 9.81);
  CHECK(m->noutputs == 4 && strcmp(m->outputs[0].name, "pos_shoulder") == 0);
  /* the joint limits note is absent (no <limit>); nothing else to say */
  CHECK(d.n == 0);
  mdl_free(m);
  base_diags_free(&d);
}

/* the converted text, to look at the numbers as written */
static char* converted(const char* urdf, const mdl_urdf_options* o) {
  base_buf b = {0};
  mdl_read_options ro = {o, &b};
  base_diags d = {0};
  mdl_model* m = mdl_read_string_opts(urdf, "r.urdf", &ro, &d);
  CHECK(m != NULL);
  mdl_free(m);
  base_diags_free(&d);
  return b.data;
}

static void test_rpy_rounding(void) {
  /* rpy 1.5708 about x: the joint frame's y is N's z exactly when rounded */
  char* snapped = converted(ROBOT, NULL);
  CHECK(snapped && strstr(snapped, "rot=\"N.z\""));
  mdl_urdf_options off = {0};
  off.snap_set = 1;
  off.snap = 0;
  char* raw = converted(ROBOT, &off);
  CHECK(raw && !strstr(raw, "rot=\"N.z\"") && strstr(raw, "e-06*N.y"));
  free(snapped);
  free(raw);
}

/* below a body whose axes are turned (an rpy origin, an axis off the joint frame's), a child on
 * the joint frame's own axis keeps exact unit vectors: no residues of 1e-17 in place of 0 and 1
 * (they survived as operations in every body below) */
static const char* TURNED =
    "<?xml version=\"1.0\"?>\n"
    "<robot name=\"turned\">\n"
    "  <link name=\"base\"/>\n"
    "  <link name=\"a\"><inertial><mass value=\"1\"/>"
    "<inertia ixx=\"0.1\" iyy=\"0.1\" izz=\"0.1\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>\n"
    "  <link name=\"b\"><inertial><mass value=\"1\"/>"
    "<inertia ixx=\"0.1\" iyy=\"0.1\" izz=\"0.1\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>\n"
    "  <link name=\"c\"><inertial><mass value=\"1\"/>"
    "<inertia ixx=\"0.1\" iyy=\"0.1\" izz=\"0.1\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>\n"
    "  <joint name=\"ja\" type=\"revolute\"><origin xyz=\"0 0.1 0\" rpy=\"0.3 0.12 -0.7\"/>"
    "<parent link=\"base\"/><child link=\"a\"/><axis xyz=\"0 -0.28 0.96\"/></joint>\n"
    "  <joint name=\"jb\" type=\"revolute\"><origin xyz=\"0.01 0 -0.07\"/>"
    "<parent link=\"a\"/><child link=\"b\"/><axis xyz=\"0 1 0\"/></joint>\n"
    "  <joint name=\"jc\" type=\"revolute\"><origin xyz=\"0 0 -0.4\" rpy=\"0.25 0 0\"/>"
    "<parent link=\"b\"/><child link=\"c\"/><axis xyz=\"0 0 1\"/></joint>\n"
    "</robot>\n";

static void test_turned_frames_leave_no_residues(void) {
  char* t = converted(TURNED, NULL);
  /* a's first axis is its joint axis; b turns about the joint frame's y, which is a's frame turned
   * (-0.28, 0.96 in a's axes, exact); c's joint frame is b's turned about x by 0.25 */
  CHECK(t && strstr(t, "<rotation dofs=\"jb\" axes=\"2\" rot=\"-0.28*a.x + 0.96*a.z\" "
                       "ref=\"0.96*a.x + 0.28*a.z\"/>"));
  CHECK(t && strstr(t, "joint=\"0.0, 0.0, -0.4\""));
  CHECK(t && strstr(t, "<rotation dofs=\"jc\" axes=\"3\" rot=\"-0.24740395925452294*b.y + "
                       "0.9689124217106447*b.z\" ref=\"b.x\"/>"));
  CHECK(t && !strstr(t, "e-17") && !strstr(t, "e-18") && !strstr(t, "e-35"));
  free(t);
}

static void test_options(void) {
  mdl_urdf_options o = {0};
  o.gravity_set = 1;
  o.gravity[0] = 3;
  o.gravity[1] = 4;
  o.floating_base = 1;
  char* t = converted(ROBOT, &o);
  CHECK(t && strstr(t, "name=\"g\" value=\"5.0\""));
  CHECK(t && strstr(t, "g*(0.6*N.x + 0.8*N.y)"));
  CHECK(t && strstr(t, "dofs=\"base_rx base_ry base_rz\" axes=\"1 2 3\""));
  CHECK(t && strstr(t, "<translation dof=\"base_x\" direction=\"N.x\"/>"));
  /* damping enters the drive */
  CHECK(t && strstr(t, "(tau_shoulder - 0.5*u_shoulder)*arm.y"));
  free(t);
}

int main(void) {
  test_what_a_robot_becomes();
  test_rpy_rounding();
  test_turned_frames_leave_no_residues();
  test_options();
  CHECK_DONE();
}
