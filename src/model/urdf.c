/* URDF: a <robot> document (libxml2 tree, indexed by read.c) converted into the text of a kanefmu
 * model, which read.c then reads as any model file. docs/urdf.md is the contract.
 *
 * Every moving joint becomes a body named after its child link; links joined by fixed joints are
 * lumped into that body (their mass, mass center and inertia combined numerically: the
 * formalism's composite bodies, without a body per link). Each link keeps a placement in its
 * body: the rotation C (link axes -> body axes) and the offset o (link origin, body axes).
 * A revolute joint's body takes the joint frame's axes when the joint axis is one of them (then
 * C is the identity or a half turn and the link's data stay as written), else axes whose first is
 * the joint axis.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <libxml/tree.h>

#define HALF_PI 1.57079632679489661923

#include "model/internal.h"

enum { J_FIXED, J_REVOLUTE, J_CONTINUOUS, J_PRISMATIC, J_FLOATING };
static const char* jtype_names[] = {"fixed", "revolute", "continuous", "prismatic", "floating"};

typedef struct {
  const char* name; /* as in the URDF */
  const char* id;   /* a free model name (the body's, when the link starts one) */
  xmlNode* el;
  int parent_joint; /* -1: a root */
  int body;         /* model body the link belongs to, -1 = N */
  double C[9], o[3];
  int has_inertial;
  double mass, com[3], I[9]; /* mass center (link axes) and inertia about it (link axes) */
  int state;                 /* walk: 0 new, 1 on the path, 2 done */
} ulink;

typedef struct {
  const char* name;
  const char* id; /* dof name */
  xmlNode* el;
  int type;
  int parent, child; /* link indices, -1 when unknown */
  double xyz[3], R[9], axis[3];
  double damping, friction;
} ujoint;

typedef struct {
  const char* id;
  int parent; /* body, -1 = N */
  int joint, link;
  double p[3];       /* joint point, parent body axes */
  double e[9];       /* body axes at q = 0 as columns, parent body axes (rotations) */
  int axis;          /* 0..2: the rotation axis among the body's axes (revolute) */
  double dir[3];     /* translation direction (prismatic), parent body axes */
  double mass, cm[3], I[9]; /* lumped, body axes, about cm */
  double sub_mass, sub_inertia; /* of the body and all it carries, for the singularity check */
} ubody;

typedef struct {
  const mdl_text* text;
  base_diags* d;
  const mdl_urdf_options* o;
  base_arena a;
  ulink* links;
  int nlinks;
  ujoint* joints;
  int njoints;
  ubody* bodies;
  int nbodies;
  const char** used;
  int nused, capused;
  int nerr;
} conv;

/* ---- places in the URDF ---- */
static size_t el_off(const conv* c, const xmlNode* el) {
  const mdl_elpos* p = el->_private;
  if (p) return p->start;
  long line = xmlGetLineNo(el);
  if (line > 0 && line <= c->text->nlines) return c->text->line_start[line - 1];
  return 0;
}

static base_loc el_loc(const conv* c, const xmlNode* el) {
  return mdl_text_loc(c->text, el_off(c, el), 1);
}

static base_loc attr_loc(const conv* c, const xmlNode* el, const char* name) {
  const mdl_elpos* p = el->_private;
  size_t vs, ve;
  if (p && mdl_xml_find_attr(c->text->text, p, name, &vs, &ve, NULL)) {
    while (vs < ve && strchr(" \t\r\n", c->text->text[vs])) vs++;
    return mdl_text_loc(c->text, vs, 1);
  }
  return el_loc(c, el);
}

/* an error (counted: it stops the conversion) or a warning at l */
static void report(conv* c, int is_warning, base_loc l, const char* fmt, va_list ap) {
  char msg[512];
  vsnprintf(msg, sizeof msg, fmt, ap);
  if (is_warning) {
    base_warning(c->d, l, "%s", msg);
  } else {
    base_error(c->d, BASE_ERR_INPUT, l, "%s", msg);
    c->nerr++;
  }
}

static void err(conv* c, base_loc l, const char* fmt, ...) __attribute__((format(printf, 3, 4)));
static void err(conv* c, base_loc l, const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  report(c, 0, l, fmt, ap);
  va_end(ap);
}

static void warn(conv* c, base_loc l, const char* fmt, ...) __attribute__((format(printf, 3, 4)));
static void warn(conv* c, base_loc l, const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  report(c, 1, l, fmt, ap);
  va_end(ap);
}

/* ---- the tree ---- */
static xmlNode* child_el(xmlNode* el, const char* name) {
  for (xmlNode* k = el ? el->children : NULL; k; k = k->next)
    if (k->type == XML_ELEMENT_NODE && !xmlStrcmp(k->name, BAD_CAST name)) return k;
  return NULL;
}

static const char* attr(conv* c, xmlNode* el, const char* name) {
  xmlChar* v = el ? xmlGetProp(el, BAD_CAST name) : NULL;
  if (!v) return NULL;
  const char* s = base_arena_strdup(&c->a, (const char*)v);
  xmlFree(v);
  return s;
}

/* n numbers from attribute `name` (absent: def, or an error when def is NULL); 0 or -1 */
static int numbers(conv* c, xmlNode* el, const char* name, int n, double* out, const double* def) {
  const char* v = el ? attr(c, el, name) : NULL;
  if (!v) {
    if (def) {
      memcpy(out, def, (size_t)n * sizeof *out);
      return 0;
    }
    err(c, el_loc(c, el), "<%s> needs attribute '%s'", (const char*)el->name, name);
    return -1;
  }
  const char* s = v;
  for (int i = 0; i < n; i++) {
    char* end;
    out[i] = strtod(s, &end);
    if (end == s || !isfinite(out[i]) || (*end && !strchr(" \t\r\n", *end))) {
      err(c, attr_loc(c, el, name), "%s of <%s> must be %d finite number%s, got '%s'", name,
          (const char*)el->name, n, n > 1 ? "s" : "", v);
      return -1;
    }
    s = end;
  }
  while (*s && strchr(" \t\r\n", *s)) s++;
  if (*s) {
    err(c, attr_loc(c, el, name), "%s of <%s> must be %d number%s, got '%s'", name,
        (const char*)el->name, n, n > 1 ? "s" : "", v);
    return -1;
  }
  return 0;
}

/* ---- 3x3 algebra, row-major ---- */
static void mat_mul(double out[9], const double a[9], const double b[9]) {
  double r[9];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      double s = 0;
      for (int k = 0; k < 3; k++) s += a[3 * i + k] * b[3 * k + j];
      r[3 * i + j] = s;
    }
  memcpy(out, r, sizeof r);
}

static void mat_t(double out[9], const double a[9]) {
  double r[9];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) r[3 * i + j] = a[3 * j + i];
  memcpy(out, r, sizeof r);
}

static void mat_vec(double out[3], const double a[9], const double v[3]) {
  double r[3];
  for (int i = 0; i < 3; i++) r[i] = a[3 * i] * v[0] + a[3 * i + 1] * v[1] + a[3 * i + 2] * v[2];
  memcpy(out, r, sizeof r);
}

static const double ident[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};

/* cos and sin of an rpy angle; within `snap` of a multiple of pi/2, those of the multiple, exact */
static void cos_sin(double a, double snap, double* c, double* s) {
  double k = nearbyint(a / HALF_PI);
  if (snap > 0 && fabs(a - k * HALF_PI) <= snap) {
    long q = ((long)k % 4 + 4) % 4;
    static const double cs[4][2] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
    *c = cs[q][0];
    *s = cs[q][1];
    return;
  }
  *c = cos(a);
  *s = sin(a);
}

/* URDF rpy: rotations about the fixed x, y, z axes in that order, R = Rz(y) Ry(p) Rx(r) */
static void rpy_matrix(double R[9], const double rpy[3], double snap) {
  double cr, sr, cp, sp, cy, sy;
  cos_sin(rpy[0], snap, &cr, &sr);
  cos_sin(rpy[1], snap, &cp, &sp);
  cos_sin(rpy[2], snap, &cy, &sy);
  double r[9] = {cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
                 sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
                 -sp,     cp * sr,                cp * cr};
  memcpy(R, r, sizeof r);
}

static void origin(conv* c, xmlNode* el, double xyz[3], double R[9]) {
  static const double zero[3] = {0, 0, 0};
  xmlNode* o = child_el(el, "origin");
  double rpy[3];
  numbers(c, o, "xyz", 3, xyz, zero);
  numbers(c, o, "rpy", 3, rpy, zero);
  rpy_matrix(R, rpy, c->o && c->o->snap_set ? c->o->snap : MDL_URDF_SNAP);
}

/* ---- names: C identifiers, free in the model's one namespace ---- */
static int name_used(conv* c, const char* s) {
  static const char* reserved[] = {"N", "t", "length", "length_rate", "g"};
  for (size_t i = 0; i < sizeof reserved / sizeof *reserved; i++)
    if (!strcmp(s, reserved[i])) return 1;
  if (mdl_fn_find(s) >= 0) return 1;
  for (int i = 0; i < c->nused; i++)
    if (!strcmp(c->used[i], s)) return 1;
  return 0;
}

static void use_name(conv* c, const char* s) {
  if (c->nused == c->capused) {
    c->capused = c->capused ? 2 * c->capused : 64;
    c->used = realloc(c->used, (size_t)c->capused * sizeof *c->used);
  }
  c->used[c->nused++] = s;
}

/* prefix + the URDF name with other characters as '_', made free (with _2, _3, ...) */
static const char* fresh(conv* c, const char* prefix, const char* name) {
  size_t n = strlen(prefix) + strlen(name) + 16;
  char* s = base_arena_alloc(&c->a, n);
  size_t k = 0;
  for (const char* p = prefix; *p; p++) s[k++] = *p;
  if (!*prefix && !((*name >= 'a' && *name <= 'z') || (*name >= 'A' && *name <= 'Z') || *name == '_'))
    s[k++] = 'l', s[k++] = '_';
  for (const char* p = name; *p; p++) {
    char ch = *p;
    int ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9');
    s[k++] = ok ? ch : '_';
  }
  s[k] = 0;
  for (int i = 2; name_used(c, s); i++) snprintf(s + k, 16, "_%d", i);
  use_name(c, s);
  return s;
}

/* a dof name (an identifier) whose coordinates and speeds q_<name><sub>, u_<name><sub> are free
 * for every sub-name in subs (NULL: just "") */
static const char* fresh_dof(conv* c, const char* name, const char* const* subs) {
  static const char* const one[] = {"", NULL};
  if (!subs) subs = one;
  size_t n = strlen(name) + 16;
  char* s = base_arena_alloc(&c->a, n);
  size_t k = 0;
  if (!((*name >= 'a' && *name <= 'z') || (*name >= 'A' && *name <= 'Z') || *name == '_'))
    s[k++] = 'l', s[k++] = '_';
  for (const char* p = name; *p; p++) {
    char ch = *p;
    int ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9');
    s[k++] = ok ? ch : '_';
  }
  s[k] = 0;
  for (int i = 2;; i++) {
    int free_all = 1;
    for (int j = 0; subs[j] && free_all; j++) {
      char q[400], u[400];
      snprintf(q, sizeof q, "q_%s%s", s, subs[j]);
      snprintf(u, sizeof u, "u_%s%s", s, subs[j]);
      free_all = !name_used(c, q) && !name_used(c, u);
    }
    if (free_all) break;
    snprintf(s + k, 16, "_%d", i);
  }
  for (int j = 0; subs[j]; j++) {
    char q[400];
    snprintf(q, sizeof q, "q_%s%s", s, subs[j]);
    use_name(c, base_arena_strdup(&c->a, q));
    q[0] = 'u';
    use_name(c, base_arena_strdup(&c->a, q));
  }
  return s;
}

static const char* const float_subs[] = {"_x", "_y", "_z", "_rx", "_ry", "_rz", NULL};

static int find_link(const conv* c, const char* name) {
  for (int i = 0; i < c->nlinks; i++)
    if (!strcmp(c->links[i].name, name)) return i;
  return -1;
}

static int find_joint(const conv* c, const char* name) {
  for (int i = 0; i < c->njoints; i++)
    if (c->joints[i].name && !strcmp(c->joints[i].name, name)) return i;
  return -1;
}

/* ---- reading links and joints ---- */
static void read_link(conv* c, ulink* l) {
  memcpy(l->C, ident, sizeof ident);
  xmlNode* in = child_el(l->el, "inertial");
  if (!in) return;
  l->has_inertial = 1;
  double R[9];
  origin(c, in, l->com, R);
  xmlNode* mel = child_el(in, "mass");
  if (!mel) {
    err(c, el_loc(c, in), "<inertial> of link '%s' has no <mass>", l->name);
  } else if (numbers(c, mel, "value", 1, &l->mass, NULL) == 0 && l->mass < 0) {
    err(c, attr_loc(c, mel, "value"), "mass of link '%s' is negative (%g)", l->name, l->mass);
  }
  xmlNode* iel = child_el(in, "inertia");
  if (!iel) {
    err(c, el_loc(c, in), "<inertial> of link '%s' has no <inertia>", l->name);
    return;
  }
  static const char* names[6] = {"ixx", "iyy", "izz", "ixy", "ixz", "iyz"};
  double v[6];
  for (int k = 0; k < 6; k++)
    if (numbers(c, iel, names[k], 1, &v[k], NULL) < 0) return;
  double lam[3];
  mdl_sym3_eig(lam, v);
  double big = fmax(fabs(lam[0]), fabs(lam[2]));
  if (lam[0] < -1e-9 * big) {
    err(c, el_loc(c, iel),
        "inertia of link '%s' is not positive definite (eigenvalues %g, %g, %g)", l->name, lam[0],
        lam[1], lam[2]);
    return;
  }
  /* about the mass center in the link's axes: R I R^T */
  double I[9] = {v[0], v[3], v[4], v[3], v[1], v[5], v[4], v[5], v[2]}, Rt[9];
  mat_t(Rt, R);
  mat_mul(I, R, I);
  mat_mul(l->I, I, Rt);
}

static void read_joint(conv* c, ujoint* j, int* limit_warned) {
  j->parent = j->child = -1;
  const char* type = attr(c, j->el, "type");
  j->type = -1;
  for (int k = 0; k < 5 && type; k++)
    if (!strcmp(type, jtype_names[k])) j->type = k;
  if (!type)
    err(c, el_loc(c, j->el), "joint '%s' has no type", j->name);
  else if (j->type < 0)
    err(c, attr_loc(c, j->el, "type"),
        "joint '%s': type '%s' is not supported (fixed, revolute, continuous, prismatic, floating)",
        j->name, type);
  static const char* ends[2] = {"parent", "child"};
  for (int e = 0; e < 2; e++) {
    xmlNode* pe = child_el(j->el, ends[e]);
    const char* ln = pe ? attr(c, pe, "link") : NULL;
    if (!pe || !ln) {
      err(c, pe ? el_loc(c, pe) : el_loc(c, j->el), "joint '%s' has no %s link", j->name, ends[e]);
      continue;
    }
    int li = find_link(c, ln);
    if (li < 0) {
      err(c, attr_loc(c, pe, "link"), "joint '%s': unknown %s link '%s'", j->name, ends[e], ln);
      continue;
    }
    if (e == 0)
      j->parent = li;
    else
      j->child = li;
  }
  origin(c, j->el, j->xyz, j->R);
  static const double x_axis[3] = {1, 0, 0};
  xmlNode* ax = child_el(j->el, "axis");
  if (numbers(c, ax, "xyz", 3, j->axis, x_axis) == 0) {
    double n = sqrt(j->axis[0] * j->axis[0] + j->axis[1] * j->axis[1] + j->axis[2] * j->axis[2]);
    int moves = j->type == J_REVOLUTE || j->type == J_CONTINUOUS || j->type == J_PRISMATIC;
    if (n < 1e-12 && moves)
      err(c, attr_loc(c, ax, "xyz"), "joint '%s': the axis is zero", j->name);
    else if (n > 0 && n != 1)
      for (int k = 0; k < 3; k++) j->axis[k] /= n;
  }
  xmlNode* dyn = child_el(j->el, "dynamics");
  static const double zero = 0;
  if (dyn) {
    numbers(c, dyn, "damping", 1, &j->damping, &zero);
    numbers(c, dyn, "friction", 1, &j->friction, &zero);
    if (j->damping < 0)
      err(c, attr_loc(c, dyn, "damping"), "joint '%s': damping is negative", j->name);
    if (j->friction < 0)
      err(c, attr_loc(c, dyn, "friction"), "joint '%s': friction is negative", j->name);
  }
  xmlNode* mim = child_el(j->el, "mimic");
  if (mim) {
    const char* of = attr(c, mim, "joint");
    if (!of)
      err(c, el_loc(c, mim), "<mimic> of joint '%s' names no joint", j->name);
    else if (find_joint(c, of) < 0)
      err(c, attr_loc(c, mim, "joint"), "joint '%s' mimics unknown joint '%s'", j->name, of);
    else
      warn(c, el_loc(c, mim), "joint '%s' mimics '%s': modelled as a DOF of its own", j->name, of);
  }
  xmlNode* lim = child_el(j->el, "limit");
  if (lim && !*limit_warned && j->type != J_FIXED) {
    *limit_warned = 1;
    warn(c, el_loc(c, lim), "joint limits are ignored (first <limit> here)");
  }
}

/* ---- the walk: bodies and link placements ---- */
static void place_children(conv* c, int li);

static void place(conv* c, ujoint* j) {
  ulink* P = &c->links[j->parent];
  ulink* L = &c->links[j->child];
  double p[3], Q[9];
  mat_vec(p, P->C, j->xyz);
  for (int k = 0; k < 3; k++) p[k] += P->o[k];
  mat_mul(Q, P->C, j->R); /* joint frame axes in the parent body's axes */
  if (j->type == J_FIXED) {
    L->body = P->body;
    memcpy(L->C, Q, sizeof Q);
    memcpy(L->o, p, sizeof p);
    return;
  }
  ubody* b = &c->bodies[c->nbodies];
  memset(b, 0, sizeof *b);
  b->id = L->id;
  b->parent = P->body;
  b->joint = (int)(j - c->joints);
  b->link = j->child;
  memcpy(b->p, p, sizeof p);
  L->body = c->nbodies++;
  memset(L->o, 0, sizeof L->o);
  if (j->type == J_PRISMATIC) {
    mat_vec(b->dir, Q, j->axis);
    memcpy(L->C, Q, sizeof Q);
    return;
  }
  if (j->type == J_FLOATING) {
    memcpy(b->e, Q, sizeof Q);
    memcpy(L->C, ident, sizeof ident);
    return;
  }
  /* revolute: the body's axis i is the joint axis; the others the joint frame's when possible.
   * F holds the body axes as columns in the joint frame, written exactly (a signed permutation,
   * or built from the axis alone): the body axes in the parent's are Q F, and the link axes in
   * the body's are F^T, not E^T Q, whose product leaves residues of 1e-17 where 0 and 1 belong
   * (they would survive as operations in every body below). */
  int k = -1;
  for (int i = 0; i < 3; i++)
    if (fabs(j->axis[i]) == 1) k = i;
  double f[3][3]; /* body axes (axis, axis + 1, axis + 2 mod 3) as vectors in the joint frame */
  memset(f, 0, sizeof f);
  if (k >= 0) {
    double s = j->axis[k];
    f[0][k] = s;
    f[1][(k + 1) % 3] = 1;
    f[2][(k + 2) % 3] = s;
    b->axis = k;
  } else {
    /* first axis along the joint axis; the second from the joint frame's axis least aligned */
    const double* a = j->axis;
    int m = 0;
    for (int i = 1; i < 3; i++)
      if (fabs(a[i]) < fabs(a[m])) m = i;
    double w[3] = {0, 0, 0};
    w[m] = 1;
    for (int r = 0; r < 3; r++) w[r] -= a[m] * a[r];
    double n = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    for (int r = 0; r < 3; r++) {
      f[0][r] = a[r];
      f[1][r] = w[r] / n;
    }
    f[2][0] = a[1] * f[1][2] - a[2] * f[1][1];
    f[2][1] = a[2] * f[1][0] - a[0] * f[1][2];
    f[2][2] = a[0] * f[1][1] - a[1] * f[1][0];
    b->axis = 0;
  }
  /* f[s] is body axis (axis + s) mod 3; E = Q F (columns: the body axes in the parent body) */
  double F[9];
  for (int s = 0; s < 3; s++)
    for (int r = 0; r < 3; r++) F[3 * r + (b->axis + s) % 3] = f[s][r];
  mat_mul(b->e, Q, F);
  mat_t(L->C, F);
}

static void place_children(conv* c, int li) {
  c->links[li].state = 1;
  for (int ji = 0; ji < c->njoints; ji++) {
    ujoint* j = &c->joints[ji];
    if (j->parent != li || j->child < 0 || j->type < 0) continue;
    place(c, j);
    place_children(c, j->child);
  }
  c->links[li].state = 2;
}

/* a link's mass, mass center and inertia added to its body's */
static void lump(ubody* b, const ulink* l) {
  if (!l->has_inertial) return;
  double cm[3], I[9], Ct[9];
  mat_vec(cm, l->C, l->com);
  for (int k = 0; k < 3; k++) cm[k] += l->o[k];
  mat_t(Ct, l->C);
  mat_mul(I, l->C, l->I);
  mat_mul(I, I, Ct);
  double M = b->mass + l->mass;
  double ncm[3];
  for (int k = 0; k < 3; k++)
    ncm[k] = M > 0 ? (b->mass * b->cm[k] + l->mass * cm[k]) / M : 0;
  /* both inertias moved to the new mass center (parallel axes) */
  const double* cms[2] = {b->cm, cm};
  double ms[2] = {b->mass, l->mass};
  double tot[9];
  for (int k = 0; k < 9; k++) tot[k] = b->I[k] + I[k];
  for (int s = 0; s < 2; s++) {
    if (ms[s] == 0) continue;
    double d[3] = {cms[s][0] - ncm[0], cms[s][1] - ncm[1], cms[s][2] - ncm[2]};
    double dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    if (dd == 0) continue;
    for (int r = 0; r < 3; r++)
      for (int q = 0; q < 3; q++) tot[3 * r + q] += ms[s] * ((r == q ? dd : 0) - d[r] * d[q]);
  }
  b->mass = M;
  memcpy(b->cm, ncm, sizeof ncm);
  memcpy(b->I, tot, sizeof tot);
}

/* ---- writing the model ---- */
static void put_num(base_buf* o, double v) { base_buf_double(o, v == 0 ? 0 : v); }

static void put_nums(base_buf* o, const double* v, int n) {
  for (int k = 0; k < n; k++) {
    if (k) base_buf_puts(o, ", ");
    put_num(o, v[k]);
  }
}

/* sum of v[k] * F.{x,y,z} */
static void put_vec(base_buf* o, const double v[3], const char* frame) {
  static const char ax[3] = {'x', 'y', 'z'};
  int any = 0;
  for (int k = 0; k < 3; k++) {
    if (v[k] == 0) continue;
    if (any) base_buf_puts(o, v[k] < 0 ? " - " : " + ");
    else if (v[k] < 0) base_buf_puts(o, "-");
    any = 1;
    if (fabs(v[k]) != 1) {
      put_num(o, fabs(v[k]));
      base_buf_puts(o, "*");
    }
    base_buf_printf(o, "%s.%c", frame, ax[k]);
  }
  if (!any) base_buf_printf(o, "0*%s.x", frame);
}

static void put_xml(base_buf* o, const char* s) {
  for (; *s; s++) {
    if (*s == '<') base_buf_puts(o, "&lt;");
    else if (*s == '>') base_buf_puts(o, "&gt;");
    else if (*s == '&') base_buf_puts(o, "&amp;");
    else if (*s == '"') base_buf_puts(o, "&quot;");
    else base_buf_putc(o, *s);
  }
}

static const char* body_frame(const conv* c, int b) { return b < 0 ? "N" : c->bodies[b].id; }

static void col(double v[3], const double m[9], int k) {
  for (int r = 0; r < 3; r++) v[r] = m[3 * r + k];
}

static void write_body(conv* c, base_buf* o, const ubody* b) {
  const ujoint* j = &c->joints[b->joint];
  const char* P = body_frame(c, b->parent);
  double I6[6] = {b->I[0], b->I[4], b->I[8], b->I[1], b->I[2], b->I[5]};
  base_buf_puts(o, "  <body name=\"");
  base_buf_puts(o, b->id);
  base_buf_puts(o, "\" parent=\"");
  base_buf_puts(o, P);
  base_buf_puts(o, "\" description=\"link ");
  put_xml(o, c->links[b->link].name);
  base_buf_puts(o, ", joint ");
  put_xml(o, j->name);
  base_buf_puts(o, "\" mass=\"");
  put_num(o, b->mass);
  base_buf_puts(o, "\" cm=\"");
  put_nums(o, b->cm, 3);
  base_buf_puts(o, "\" inertia=\"");
  put_nums(o, I6, 6);
  base_buf_puts(o, "\" joint=\"");
  put_nums(o, b->p, 3);
  base_buf_puts(o, "\">\n");
  if (j->type == J_PRISMATIC) {
    base_buf_printf(o, "    <translation dof=\"%s\" direction=\"", j->id);
    put_vec(o, b->dir, P);
    base_buf_puts(o, "\"/>\n");
  } else if (j->type == J_FLOATING) {
    static const char* t[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; k++) {
      double d[3];
      col(d, b->e, k);
      base_buf_printf(o, "    <translation dof=\"%s_%s\" direction=\"", j->id, t[k]);
      put_vec(o, d, P);
      base_buf_puts(o, "\"/>\n");
    }
    double r[3], f[3];
    col(r, b->e, 0);
    col(f, b->e, 1);
    base_buf_printf(o, "    <rotation dofs=\"%s_rx %s_ry %s_rz\" axes=\"1 2 3\" rot=\"", j->id,
                    j->id, j->id);
    put_vec(o, r, P);
    base_buf_puts(o, "\" ref=\"");
    put_vec(o, f, P);
    base_buf_puts(o, "\"/>\n");
  } else {
    double r[3], f[3];
    col(r, b->e, b->axis);
    col(f, b->e, (b->axis + 1) % 3);
    base_buf_printf(o, "    <rotation dofs=\"%s\" axes=\"%d\" rot=\"", j->id, b->axis + 1);
    put_vec(o, r, P);
    base_buf_puts(o, "\" ref=\"");
    put_vec(o, f, P);
    base_buf_puts(o, "\"/>\n");
  }
  base_buf_puts(o, "  </body>\n");
}

/* the drive of an actuated joint: input torque (force) less damping and smoothed friction */
static void write_drive(conv* c, base_buf* o, const ubody* b) {
  const ujoint* j = &c->joints[b->joint];
  int rev = j->type != J_PRISMATIC;
  const char* in = fresh(c, "tau_", j->id);
  base_buf_printf(o, "  <input name=\"%s\" unit=\"%s\" description=\"%s of joint ", in,
                  rev ? "N.m" : "N", rev ? "torque" : "force");
  put_xml(o, j->name);
  base_buf_puts(o, "\"/>\n");
  base_buf buf = {0};
  base_buf_printf(&buf, "(%s", in);
  if (j->damping > 0) {
    base_buf_puts(&buf, " - ");
    put_num(&buf, j->damping);
    base_buf_printf(&buf, "*u_%s", j->id);
  }
  if (j->friction > 0) {
    double vs = c->o && c->o->friction_speed > 0 ? c->o->friction_speed : MDL_URDF_FRICTION_SPEED;
    base_buf_puts(&buf, " - ");
    put_num(&buf, j->friction);
    base_buf_printf(&buf, "*u_%s/sqrt(u_%s^2 + ", j->id, j->id);
    put_num(&buf, vs * vs);
    base_buf_puts(&buf, ")");
  }
  base_buf_puts(&buf, ")*");
  const char* name = fresh(c, "drive_", j->id);
  const char* P = body_frame(c, b->parent);
  if (rev) {
    static const char ax[3] = {'x', 'y', 'z'};
    base_buf_printf(o, "  <moment name=\"%s\" body=\"%s\" vector=\"%s%s.%c\" reaction=\"%s\"/>\n",
                    name, b->id, buf.data, b->id, ax[b->axis], P);
  } else {
    base_buf_printf(o, "  <force name=\"%s\" body=\"%s\" point=\"%s.origin\" vector=\"%s(", name,
                    b->id, b->id, buf.data);
    put_vec(o, b->dir, P);
    base_buf_printf(o, ")\" reaction=\"%s\"/>\n", P);
  }
  base_buf_free(&buf);
}

static void write_state_outputs(conv* c, base_buf* o, const char* dof, const char* joint,
                                int rot) {
  const char* pn = fresh(c, "pos_", dof);
  const char* rn = fresh(c, "rate_", dof);
  base_buf_printf(o, "  <output name=\"%s\" unit=\"%s\" value=\"q_%s\" description=\"position of joint ",
                  pn, rot ? "rad" : "m", dof);
  put_xml(o, joint);
  base_buf_printf(o, "\"/>\n  <output name=\"%s\" unit=\"%s\" value=\"u_%s\" description=\"rate of joint ",
                  rn, rot ? "rad/s" : "m/s", dof);
  put_xml(o, joint);
  base_buf_puts(o, "\"/>\n");
}

static void write_pose(conv* c, base_buf* o, const ulink* l) {
  const char* B = body_frame(c, l->body);
  const char* pt = fresh(c, l->id, "_frame");
  base_buf_printf(o, "  <point name=\"%s\" body=\"%s\" at=\"", pt, B);
  put_nums(o, l->o, 3);
  base_buf_puts(o, "\" description=\"origin of link ");
  put_xml(o, l->name);
  base_buf_puts(o, "\"/>\n");
  static const char ax[3] = {'x', 'y', 'z'};
  for (int k = 0; k < 3; k++) {
    char suf[8];
    snprintf(suf, sizeof suf, "_%c", ax[k]);
    base_buf_printf(o, "  <output name=\"%s\" unit=\"m\" value=\"dot(pos(%s), N.%c)\"/>\n",
                    fresh(c, l->id, suf), pt, ax[k]);
  }
  /* R[i][k]: N's axis i . the link's axis k (the link's axes in N as columns) */
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++) {
      char suf[8];
      snprintf(suf, sizeof suf, "_R%d%d", i + 1, k + 1);
      double v[3];
      col(v, l->C, k);
      base_buf_printf(o, "  <output name=\"%s\" value=\"dot(", fresh(c, l->id, suf));
      put_vec(o, v, B);
      base_buf_printf(o, ", N.%c)\"/>\n", ax[i]);
    }
}

static void write_model(conv* c, base_buf* o, const char* robot) {
  base_buf_puts(o, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<model name=\"");
  /* the model name: a C identifier (taken from the robot's name) */
  char* mn = base_arena_alloc(&c->a, strlen(robot) + 3);
  size_t k = 0;
  if (!((*robot >= 'a' && *robot <= 'z') || (*robot >= 'A' && *robot <= 'Z') || *robot == '_'))
    mn[k++] = 'r', mn[k++] = '_';
  for (const char* p = robot; *p; p++) {
    char ch = *p;
    mn[k++] = ((ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9'))
                  ? ch : '_';
  }
  mn[k] = 0;
  base_buf_puts(o, mn);
  base_buf_puts(o, "\" description=\"URDF robot ");
  put_xml(o, robot);
  base_buf_puts(o, "\">\n");
  const mdl_urdf_options* op = c->o;
  double g[3] = {0, 0, -9.81};
  if (op && op->gravity_set) memcpy(g, op->gravity, sizeof g);
  double gm = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
  base_buf_puts(o, "  <parameter name=\"g\" value=\"");
  put_num(o, gm);
  base_buf_puts(o, "\" unit=\"m/s2\" description=\"gravity\"/>\n");
  if (gm > 0) {
    double u[3] = {g[0] / gm, g[1] / gm, g[2] / gm};
    base_buf_puts(o, "  <gravity vector=\"g*(");
    put_vec(o, u, "N");
    base_buf_puts(o, ")\"/>\n");
  }
  for (int i = 0; i < c->nbodies; i++) write_body(c, o, &c->bodies[i]);
  for (int i = 0; i < c->nbodies; i++) {
    const ujoint* j = &c->joints[c->bodies[i].joint];
    if (j->type != J_FLOATING) write_drive(c, o, &c->bodies[i]);
  }
  for (int i = 0; i < c->nbodies; i++) {
    const ujoint* j = &c->joints[c->bodies[i].joint];
    if (j->type != J_FLOATING) {
      write_state_outputs(c, o, j->id, j->name, j->type != J_PRISMATIC);
      continue;
    }
    static const char* s[6] = {"x", "y", "z", "rx", "ry", "rz"};
    for (int k = 0; k < 6; k++) {
      char d[320];
      snprintf(d, sizeof d, "%s_%s", j->id, s[k]);
      write_state_outputs(c, o, d, j->name, k >= 3);
    }
  }
  for (int i = 0; op && i < op->npose_links; i++) {
    int li = find_link(c, op->pose_links[i]);
    if (li >= 0) write_pose(c, o, &c->links[li]);
  }
  base_buf_puts(o, "</model>\n");
}

/* ---- the whole ---- */
int mdl_urdf_convert(base_buf* out, void* root_node, const mdl_text* text,
                     const mdl_urdf_options* o, base_diags* d) {
  xmlNode* root = root_node;
  conv c;
  memset(&c, 0, sizeof c);
  c.text = text;
  c.d = d;
  c.o = o;
  base_arena_init(&c.a);
  for (xmlNode* k = root->children; k; k = k->next) {
    if (k->type != XML_ELEMENT_NODE) continue;
    if (!xmlStrcmp(k->name, BAD_CAST "link")) c.nlinks++;
    if (!xmlStrcmp(k->name, BAD_CAST "joint")) c.njoints++;
  }
  c.links = base_arena_alloc(&c.a, (size_t)(c.nlinks + 1) * sizeof *c.links);
  c.joints = base_arena_alloc(&c.a, (size_t)(c.njoints + 2) * sizeof *c.joints);
  c.bodies = base_arena_alloc(&c.a, (size_t)(c.njoints + 2) * sizeof *c.bodies);
  int nl = 0, nj = 0, limit_warned = 0;
  c.nlinks = c.njoints = 0; /* grow as names are read: find_link/find_joint see only those */
  for (xmlNode* k = root->children; k; k = k->next) {
    if (k->type != XML_ELEMENT_NODE) continue;
    int is_link = !xmlStrcmp(k->name, BAD_CAST "link");
    if (!is_link && xmlStrcmp(k->name, BAD_CAST "joint")) continue;
    const char* name = attr(&c, k, "name");
    if (!name || !*name) {
      err(&c, el_loc(&c, k), "<%s> without a name", (const char*)k->name);
      continue;
    }
    int prev = is_link ? find_link(&c, name) : find_joint(&c, name);
    if (prev >= 0) {
      xmlNode* pe = is_link ? c.links[prev].el : c.joints[prev].el;
      err(&c, attr_loc(&c, k, "name"), "%s '%s' is defined twice (first at line %d)",
          is_link ? "link" : "joint", name, el_loc(&c, pe).line);
      continue;
    }
    if (is_link) {
      c.links[nl].name = name;
      c.links[nl].el = k;
      c.links[nl].parent_joint = -1;
      nl++;
      c.nlinks = nl;
    } else {
      c.joints[nj].name = name;
      c.joints[nj].el = k;
      nj++;
      c.njoints = nj;
    }
  }
  c.nlinks = nl;
  c.njoints = nj;
  if (nl == 0) err(&c, el_loc(&c, root), "the robot has no links");
  for (int i = 0; i < nl; i++) read_link(&c, &c.links[i]);
  for (int i = 0; i < nj; i++) read_joint(&c, &c.joints[i], &limit_warned);
  /* the tree: one parent joint per link, one root, no loop */
  for (int i = 0; i < nj; i++) {
    ujoint* j = &c.joints[i];
    if (j->child < 0 || j->parent < 0) continue;
    ulink* L = &c.links[j->child];
    if (j->child == j->parent) {
      err(&c, el_loc(&c, j->el), "joint '%s' joins link '%s' to itself (a loop)", j->name,
          L->name);
      j->child = -1;
    } else if (L->parent_joint >= 0) {
      err(&c, el_loc(&c, j->el),
          "link '%s' is the child of joint '%s' and of joint '%s' (line %d): a loop, which URDF "
          "cannot describe",
          L->name, j->name, c.joints[L->parent_joint].name,
          el_loc(&c, c.joints[L->parent_joint].el).line);
      j->child = -1;
    } else {
      L->parent_joint = i;
    }
  }
  int root_link = -1;
  for (int i = 0; i < nl && c.nerr == 0; i++) {
    if (c.links[i].parent_joint >= 0) continue;
    if (root_link >= 0) {
      err(&c, el_loc(&c, c.links[i].el),
          "two root links: '%s' and '%s' (line %d); every link but one needs a parent joint",
          c.links[i].name, c.links[root_link].name, el_loc(&c, c.links[root_link].el).line);
      break;
    }
    root_link = i;
  }
  if (c.nerr == 0 && root_link < 0 && nl > 0) {
    /* every link has a parent: the joints form a cycle; name the joint of the first link */
    err(&c, el_loc(&c, c.joints[c.links[0].parent_joint].el),
        "the joints form a loop (every link has a parent joint, no link is the root)");
  }
  if (c.nerr == 0) {
    /* ids: bodies after links that start one, dofs after joints */
    for (int i = 0; i < nl; i++) c.links[i].id = fresh(&c, "", c.links[i].name);
    for (int i = 0; i < nj; i++)
      if (c.joints[i].type != J_FIXED)
        c.joints[i].id = fresh_dof(&c, c.joints[i].name,
                                   c.joints[i].type == J_FLOATING ? float_subs : NULL);
    ulink* R = &c.links[root_link];
    R->body = -1;
    if (o && o->floating_base) {
      /* a free joint from N to the root link, as if the URDF had one */
      ujoint* fj = &c.joints[nj];
      memset(fj, 0, sizeof *fj);
      fj->name = "floating_base";
      fj->el = R->el;
      fj->type = J_FLOATING;
      fj->parent = -1;
      fj->child = root_link;
      fj->id = fresh_dof(&c, "base", float_subs);
      memcpy(fj->R, ident, sizeof ident);
      ubody* b = &c.bodies[c.nbodies];
      memset(b, 0, sizeof *b);
      b->id = R->id;
      b->parent = -1;
      b->joint = nj;
      b->link = root_link;
      memcpy(b->e, ident, sizeof ident);
      memcpy(R->C, ident, sizeof ident);
      R->body = c.nbodies++;
      c.njoints = nj + 1;
    }
    place_children(&c, root_link);
    for (int i = 0; i < nl; i++)
      if (c.links[i].state == 0 && c.links[i].parent_joint >= 0) {
        const ujoint* j = &c.joints[c.links[i].parent_joint];
        err(&c, el_loc(&c, j->el),
            "joint '%s': link '%s' is not connected to the root link '%s' (the joints form a loop)",
            j->name, c.links[i].name, R->name);
        break;
      }
    for (int i = 0; i < nl; i++)
      if (c.links[i].state == 2 && c.links[i].body >= 0) lump(&c.bodies[c.links[i].body], &c.links[i]);
    /* what each moving joint carries: nothing means a singular mass matrix */
    for (int i = c.nbodies - 1; i >= 0; i--) {
      ubody* b = &c.bodies[i];
      b->sub_mass += b->mass;
      b->sub_inertia += b->I[0] + b->I[4] + b->I[8];
      if (b->parent >= 0) {
        c.bodies[b->parent].sub_mass += b->sub_mass;
        c.bodies[b->parent].sub_inertia += b->sub_inertia;
      }
    }
    for (int i = 0; i < c.nbodies; i++) {
      ubody* b = &c.bodies[i];
      const ujoint* j = &c.joints[b->joint];
      int rot = j->type != J_PRISMATIC;
      if (b->sub_mass == 0 && (!rot || j->type == J_FLOATING || b->sub_inertia == 0))
        err(&c, el_loc(&c, j->el),
            "%s joint '%s' moves no %s (link '%s' and the links it carries have none): its "
            "equation of motion would be singular",
            jtype_names[j->type], j->name, rot && j->type != J_FLOATING ? "mass or inertia" : "mass",
            c.links[b->link].name);
    }
    for (int i = 0; o && i < o->npose_links; i++)
      if (find_link(&c, o->pose_links[i]) < 0)
        err(&c, (base_loc){text->diag_path, 0, 0}, "--pose: the robot has no link '%s'",
            o->pose_links[i]);
  }
  if (c.nerr == 0) {
    const char* robot = attr(&c, root, "name");
    write_model(&c, out, robot && *robot ? robot : "robot");
  }
  int rc = c.nerr ? -1 : 0;
  free(c.used);
  base_arena_free(&c.a);
  return rc;
}
