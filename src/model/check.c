#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model/internal.h"

/* ---- diagnostics with the caller's path ---- */
static base_loc diag_loc(const mdl_reader* rd, base_loc l) {
  l.file = rd->text.diag_path;
  return l;
}

void mdl_err(mdl_reader* rd, base_code code, base_loc loc, const char* fmt, ...) {
  char msg[512];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  base_error(rd->d, code, diag_loc(rd, loc), "%s", msg);
}

void mdl_warn(mdl_reader* rd, base_loc loc, const char* fmt, ...) {
  char msg[512];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  base_warning(rd->d, diag_loc(rd, loc), "%s", msg);
}

/* ---- name table ---- */
static uint64_t name_hash(const char* s) { return base_hash_bytes(s, strlen(s), 0); }

void mdl_names_free(mdl_names* t) {
  free(t->items);
  free(t->slots);
  memset(t, 0, sizeof *t);
}

const mdl_name* mdl_names_find(const mdl_names* t, const char* name) {
  if (!t->nslots) return NULL;
  size_t mask = (size_t)t->nslots - 1;
  for (size_t i = name_hash(name) & mask;; i = (i + 1) & mask) {
    int k = t->slots[i];
    if (!k) return NULL;
    if (strcmp(t->items[k - 1].name, name) == 0) return &t->items[k - 1];
  }
}

static int names_grow(mdl_names* t) {
  int nslots = t->nslots ? 2 * t->nslots : 64;
  int* slots = calloc((size_t)nslots, sizeof *slots);
  if (!slots) return -1;
  size_t mask = (size_t)nslots - 1;
  for (int k = 0; k < t->n; k++) {
    size_t i = name_hash(t->items[k].name) & mask;
    while (slots[i]) i = (i + 1) & mask;
    slots[i] = k + 1;
  }
  free(t->slots);
  t->slots = slots;
  t->nslots = nslots;
  return 0;
}

const mdl_name* mdl_names_add(mdl_names* t, const char* name, mdl_name_kind kind, int index,
                              base_loc loc) {
  const mdl_name* old = mdl_names_find(t, name);
  if (old) return old;
  if (t->n == t->cap) {
    int cap = t->cap ? 2 * t->cap : 32;
    mdl_name* items = realloc(t->items, (size_t)cap * sizeof *items);
    if (!items) return NULL;
    t->items = items;
    t->cap = cap;
  }
  /* keep the table at most half full */
  if (2 * (t->n + 1) > t->nslots && names_grow(t)) return NULL;
  mdl_name* e = &t->items[t->n++];
  e->name = name;
  e->kind = kind;
  e->index = index;
  e->loc = loc;
  size_t mask = (size_t)t->nslots - 1;
  size_t i = name_hash(name) & mask;
  while (t->slots[i]) i = (i + 1) & mask;
  t->slots[i] = t->n;
  return NULL;
}

/* optimal string alignment distance: insertions, deletions, substitutions and swaps of two
 * neighbours ("alpah" is one typo from "alpha") */
int mdl_edit_distance(const char* a, const char* b, int cap) {
  int na = (int)strlen(a), nb = (int)strlen(b);
  if (abs(na - nb) > cap) return cap + 1;
  if (nb > 63) return cap + 1;
  int r0[64], r1[64], r2[64]; /* rows i-2, i-1, i */
  for (int j = 0; j <= nb; j++) r1[j] = j;
  for (int i = 1; i <= na; i++) {
    r2[0] = i;
    int best = i;
    for (int j = 1; j <= nb; j++) {
      int v = r1[j - 1] + (a[i - 1] != b[j - 1]);
      if (r1[j] + 1 < v) v = r1[j] + 1;
      if (r2[j - 1] + 1 < v) v = r2[j - 1] + 1;
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] && r0[j - 2] + 1 < v)
        v = r0[j - 2] + 1;
      r2[j] = v;
      if (v < best) best = v;
    }
    if (best > cap + 1) return cap + 1;
    memcpy(r0, r1, sizeof r0);
    memcpy(r1, r2, sizeof r1);
  }
  return r1[nb] > cap ? cap + 1 : r1[nb];
}

/* a typo is at most a third of the name's letters (at least one) */
static int typo_cap(const char* name) {
  int n = (int)strlen(name) / 3;
  return n < 1 ? 1 : n > 3 ? 3 : n;
}

const char* mdl_names_suggest(const mdl_names* t, const char* name, unsigned kinds) {
  int cap = typo_cap(name), best = cap + 1;
  const char* found = NULL;
  for (int k = 0; k < t->n; k++) {
    if (!(kinds & (1u << t->items[k].kind))) continue;
    int dist = mdl_edit_distance(name, t->items[k].name, cap);
    if (dist < best) {
      best = dist;
      found = t->items[k].name;
    }
  }
  return found;
}

const char* mdl_name_kind_what(mdl_name_kind k) {
  switch (k) {
    case MDL_NK_PARAM: return "a parameter";
    case MDL_NK_INPUT: return "an input";
    case MDL_NK_COORD: return "a coordinate";
    case MDL_NK_SPEED: return "a speed";
    case MDL_NK_BODY: return "a body";
    case MDL_NK_POINT: return "a point";
    case MDL_NK_LOAD: return "a force or moment";
    case MDL_NK_OUTPUT: return "an output";
    case MDL_NK_EULER: return "an Euler parameter";
  }
  return "a name";
}

/* ---- frames ---- */
int mdl_frame_root(const mdl_model* m, int b) {
  for (int guard = 0; b >= 0 && m->bodies[b].nrot == 0 && guard <= m->nbodies; guard++)
    b = m->bodies[b].parent;
  return b;
}

static int carried_by(const mdl_model* m, int b, int self) {
  for (int guard = 0; b >= 0 && guard <= m->nbodies; guard++) {
    if (b == self) return 1;
    b = m->bodies[b].parent;
  }
  return 0;
}

static const char* body_name(const mdl_model* m, int b) { return b < 0 ? "N" : m->bodies[b].name; }

/* ---- expressions ---- */
typedef struct {
  mdl_reader* rd;
  const mdl_cx* cx;
  int failed;
} checker;

/* names that can stand in an expression (not forces or outputs) */
#define KINDS_VALUE (0x1ffu & ~(1u << MDL_NK_LOAD) & ~(1u << MDL_NK_OUTPUT))

static void fail(checker* c, base_code code, base_loc loc, const char* fmt, ...)
    __attribute__((format(printf, 4, 5)));
static void fail(checker* c, base_code code, base_loc loc, const char* fmt, ...) {
  if (c->failed) return;
  c->failed = 1;
  char msg[512];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  mdl_err(c->rd, code, loc, "%s", msg);
}

static void not_constant(checker* c, const mdl_ast* e, const char* uses) {
  fail(c, BASE_ERR_TYPE, e->loc, "%s must be constant (numbers and parameters), but uses %s",
       c->cx->what, uses);
}

static void unknown_name(checker* c, const mdl_ast* e) {
  mdl_reader* rd = c->rd;
  char q[300];
  /* the dof itself instead of its coordinate or speed */
  snprintf(q, sizeof q, "q_%s", e->name);
  if (mdl_names_find(&rd->names, q)) {
    fail(c, BASE_ERR_NAME, e->loc,
         "unknown name '%s'; the coordinate of dof '%s' is 'q_%s' and its speed 'u_%s'", e->name,
         e->name, e->name, e->name);
    return;
  }
  /* a function without its parentheses (kinetic, gravity_potential take none) */
  const int f = mdl_fn_find(e->name);
  if (f >= 0) {
    fail(c, BASE_ERR_NAME, e->loc, "'%s' is a function: write %s(%s)", e->name, e->name,
         mdl_fns[f].nargs ? "..." : "");
    return;
  }
  const char* s = mdl_names_suggest(&rd->names, e->name, KINDS_VALUE);
  if (!s && (c->cx->allow & MDL_ALLOW_LENGTH)) {
    if (mdl_edit_distance(e->name, "length", 2) <= 2) s = "length";
    if (mdl_edit_distance(e->name, "length_rate", 2) <= 2) s = "length_rate";
  }
  if (s)
    fail(c, BASE_ERR_NAME, e->loc, "unknown name '%s'; did you mean '%s'?", e->name, s);
  else
    fail(c, BASE_ERR_NAME, e->loc, "unknown name '%s'", e->name);
}

/* unit vector b.axis: in a frame-bound context it must be parallel to the frame */
static int check_unit(checker* c, const mdl_ast* e, int b) {
  const mdl_cx* cx = c->cx;
  const mdl_model* m = c->rd->m;
  if (!(cx->allow & MDL_ALLOW_UNITS)) {
    fail(c, BASE_ERR_TYPE, e->loc, "%s must be a scalar, but '%s' is a unit vector", cx->what,
         e->name);
    return -1;
  }
  if (cx->frame == -2 || !c->rd->tree_ok) return 0;
  if (cx->self >= 0 && carried_by(m, b, cx->self)) {
    fail(c, BASE_ERR_TYPE, e->loc, "%s must be fixed in the parent '%s', but '%s' moves with '%s'",
         cx->what, body_name(m, cx->frame), e->name, m->bodies[cx->self].name);
    return -1;
  }
  if (mdl_frame_root(m, b) != mdl_frame_root(m, cx->frame)) {
    fail(c, BASE_ERR_TYPE, e->loc,
         "%s must be fixed in '%s', but '%s' turns relative to it (a joint between them rotates)",
         cx->what, body_name(m, cx->frame), e->name);
    return -1;
  }
  return 0;
}

static int resolve_dotted(checker* c, mdl_ast* e) {
  mdl_reader* rd = c->rd;
  const char* dot = strchr(e->name, '.');
  char prefix[256];
  size_t np = (size_t)(dot - e->name);
  if (np >= sizeof prefix) np = sizeof prefix - 1;
  memcpy(prefix, e->name, np);
  prefix[np] = 0;
  const char* part = dot + 1;
  int b;
  if (strcmp(prefix, "N") == 0) {
    b = -1;
  } else {
    const mdl_name* nm = mdl_names_find(&rd->names, prefix);
    if (!nm) {
      const char* s = mdl_names_suggest(&rd->names, prefix, 1u << MDL_NK_BODY);
      if (s)
        fail(c, BASE_ERR_NAME, e->loc, "unknown body '%s' in '%s'; did you mean '%s'?", prefix,
             e->name, s);
      else
        fail(c, BASE_ERR_NAME, e->loc, "unknown body '%s' in '%s'", prefix, e->name);
      return -1;
    }
    if (nm->kind != MDL_NK_BODY) {
      fail(c, BASE_ERR_NAME, e->loc, "'%s' in '%s' is %s, not a body", prefix, e->name,
           mdl_name_kind_what(nm->kind));
      return -1;
    }
    b = nm->index;
  }
  if ((part[0] == 'x' || part[0] == 'y' || part[0] == 'z') && !part[1]) {
    e->ref = MDL_REF_UNIT;
    e->index = b;
    e->axis = part[0] - 'x';
    e->type = MDL_VECTOR;
    return check_unit(c, e, b);
  }
  if (strcmp(part, "origin") == 0 || strcmp(part, "cm") == 0) {
    if (b < 0 && part[0] == 'c') {
      fail(c, BASE_ERR_NAME, e->loc, "N has no mass center; use N.origin");
      return -1;
    }
    e->ref = MDL_REF_POINT;
    e->index = b < 0            ? 0
               : part[0] == 'o' ? rd->m->bodies[b].origin_point
                                : rd->m->bodies[b].cm_point;
    e->type = MDL_POINTT;
    return 0;
  }
  fail(c, BASE_ERR_NAME, e->loc, "'%s' has no part '.%s' (a body has .x, .y, .z, .origin, .cm)",
       prefix, part);
  return -1;
}

static int resolve_name(checker* c, mdl_ast* e) {
  mdl_reader* rd = c->rd;
  const mdl_cx* cx = c->cx;
  if (strchr(e->name, '.')) return resolve_dotted(c, e);
  if (strcmp(e->name, "t") == 0) {
    e->ref = MDL_REF_TIME;
    e->index = 0;
    e->type = MDL_SCALAR;
    if (!(cx->allow & MDL_ALLOW_VARYING)) {
      not_constant(c, e, "time 't'");
      return -1;
    }
    return 0;
  }
  if (strcmp(e->name, "N") == 0) {
    e->ref = MDL_REF_BODY;
    e->index = -1;
    e->type = MDL_BODYT;
    return 0;
  }
  if (strcmp(e->name, "length") == 0 || strcmp(e->name, "length_rate") == 0) {
    if (!(cx->allow & MDL_ALLOW_LENGTH)) {
      fail(c, BASE_ERR_NAME, e->loc, "'%s' exists only in the magnitude of a lineforce", e->name);
      return -1;
    }
    e->ref = MDL_REF_LOCAL;
    e->index = e->name[6] ? 1 : 0;
    e->type = MDL_SCALAR;
    return 0;
  }
  const mdl_name* nm = mdl_names_find(&rd->names, e->name);
  if (!nm) {
    unknown_name(c, e);
    return -1;
  }
  e->index = nm->index;
  char uses[300];
  switch (nm->kind) {
    case MDL_NK_PARAM:
      e->ref = MDL_REF_PARAM;
      e->type = MDL_SCALAR;
      if (cx->param_limit >= 0 && nm->index >= cx->param_limit) {
        if (nm->index == cx->param_limit)
          fail(c, BASE_ERR_NAME, e->loc, "%s uses itself", cx->what);
        else
          fail(c, BASE_ERR_NAME, e->loc,
               "%s uses '%s', which is defined later (line %d); a parameter may use only "
               "earlier parameters",
               cx->what, e->name, nm->loc.line);
        return -1;
      }
      return 0;
    case MDL_NK_INPUT:
    case MDL_NK_COORD:
    case MDL_NK_SPEED:
    case MDL_NK_EULER:
      e->ref = nm->kind == MDL_NK_INPUT   ? MDL_REF_INPUT
               : nm->kind == MDL_NK_COORD ? MDL_REF_COORD
               : nm->kind == MDL_NK_EULER ? MDL_REF_EULER
                                          : MDL_REF_SPEED;
      e->type = MDL_SCALAR;
      if (!(cx->allow & MDL_ALLOW_VARYING)) {
        snprintf(uses, sizeof uses, "%s '%s'",
                 nm->kind == MDL_NK_INPUT   ? "input"
                 : nm->kind == MDL_NK_COORD ? "coordinate"
                 : nm->kind == MDL_NK_EULER ? "Euler parameter"
                                            : "speed",
                 e->name);
        not_constant(c, e, uses);
        return -1;
      }
      return 0;
    case MDL_NK_BODY:
      e->ref = MDL_REF_BODY;
      e->type = MDL_BODYT;
      return 0;
    case MDL_NK_POINT:
      e->ref = MDL_REF_POINT;
      e->type = MDL_POINTT;
      return 0;
    case MDL_NK_LOAD:
    case MDL_NK_OUTPUT:
      fail(c, BASE_ERR_NAME, e->loc, "'%s' is %s, which cannot be used in an expression", e->name,
           mdl_name_kind_what(nm->kind));
      return -1;
  }
  return -1;
}

/* an operand must be a scalar or a vector, not a point, body or comparison */
static int value_of(checker* c, const mdl_ast* e, int t) {
  if (t < 0) return -1;
  if (t == MDL_POINTT) {
    fail(c, BASE_ERR_TYPE, e->loc, "'%s' is a point, not a value; use pos(%s) or vel(%s)", e->name,
         e->name, e->name);
    return -1;
  }
  if (t == MDL_BODYT) {
    fail(c, BASE_ERR_TYPE, e->loc,
         "'%s' is a body, not a value; use angvel(%s) or its axes %s.x, %s.y, %s.z", e->name,
         e->name, e->name, e->name, e->name);
    return -1;
  }
  return t;
}

static const char* type_what(int t) { return t == MDL_VECTOR ? "a vector" : "a scalar"; }

static int resolve(checker* c, mdl_ast* e, int cond_ok);

/* where an operand begins: binary nodes sit at their operator, messages about a whole argument
 * point at its first token */
static base_loc start_of(const mdl_ast* e) {
  while (e->n == 2 && e->kind != MDL_CALL) e = e->a[0];
  return e->loc;
}

static int resolve_call(checker* c, mdl_ast* e) {
  mdl_reader* rd = c->rd;
  int f = mdl_fn_find(e->name);
  if (f < 0) {
    const mdl_name* nm = mdl_names_find(&rd->names, e->name);
    if (nm) {
      fail(c, BASE_ERR_NAME, e->loc, "'%s' is %s, not a function", e->name,
           mdl_name_kind_what(nm->kind));
      return -1;
    }
    const char* best = NULL;
    int cap = typo_cap(e->name), bestd = cap + 1;
    for (int i = 0; i < MDL_NFNS; i++) {
      int dist = mdl_edit_distance(e->name, mdl_fns[i].name, cap);
      if (dist < bestd) bestd = dist, best = mdl_fns[i].name;
    }
    if (best)
      fail(c, BASE_ERR_NAME, e->loc, "unknown function '%s'; did you mean '%s'?", e->name, best);
    else
      fail(c, BASE_ERR_NAME, e->loc, "unknown function '%s'", e->name);
    return -1;
  }
  const mdl_fn_info* fi = &mdl_fns[f];
  if (e->n != fi->nargs) {
    fail(c, BASE_ERR_TYPE, e->loc, "%s() takes %d argument%s, but has %d", e->name, fi->nargs,
         fi->nargs == 1 ? "" : "s", e->n);
    return -1;
  }
  if (fi->kinematic && !(c->cx->allow & MDL_ALLOW_VARYING)) {
    char uses[32];
    snprintf(uses, sizeof uses, "%s()", e->name);
    not_constant(c, e, uses);
    return -1;
  }
  e->type = fi->ret;
  if (fi->arg == MDL_POINTT || fi->arg == MDL_BODYT) {
    mdl_ast* x = e->a[0];
    const char* want = fi->arg == MDL_POINTT ? "a point" : "a body";
    if (x->kind != MDL_NAME) {
      fail(c, BASE_ERR_TYPE, start_of(x), "%s() needs the name of %s, like %s", e->name, want,
           fi->arg == MDL_POINTT ? "pos(P) or pos(B.cm)" : "angvel(B)");
      return -1;
    }
    int t = resolve(c, x, 0);
    if (t < 0) return -1;
    if ((int)fi->arg == t) return e->type;
    if (t == MDL_BODYT)
      fail(c, BASE_ERR_TYPE, x->loc,
           "%s() needs a point, but '%s' is a body; use %s.origin or %s.cm", e->name, x->name,
           x->name, x->name);
    else if (t == MDL_POINTT)
      fail(c, BASE_ERR_TYPE, x->loc, "%s() needs a body, but '%s' is a point", e->name, x->name);
    else
      fail(c, BASE_ERR_TYPE, x->loc, "%s() needs %s, but '%s' is %s", e->name, want, x->name,
           type_what(t));
    return -1;
  }
  if (f == MDL_FN_IF) {
    if (e->a[0]->kind != MDL_CMP) {
      fail(c, BASE_ERR_TYPE, start_of(e->a[0]),
           "the first argument of if() must be a comparison, like x > 0");
      return -1;
    }
    if (resolve(c, e->a[0], 1) < 0) return -1;
    for (int i = 1; i < 3; i++) {
      int t = value_of(c, e->a[i], resolve(c, e->a[i], 0));
      if (t < 0) return -1;
      if (t != MDL_SCALAR) {
        fail(c, BASE_ERR_TYPE, start_of(e->a[i]),
             "the branches of if() must be scalars; for a vector write if(c, a, b)*N.x");
        return -1;
      }
    }
    return e->type;
  }
  for (int i = 0; i < e->n; i++) {
    int t = value_of(c, e->a[i], resolve(c, e->a[i], 0));
    if (t < 0) return -1;
    if (t != (int)fi->arg) {
      fail(c, BASE_ERR_TYPE, start_of(e->a[i]), "%s() needs %s, but this is %s", e->name,
           fi->nargs == 1 ? (fi->arg == MDL_VECTOR ? "a vector argument" : "a scalar argument")
                          : (fi->arg == MDL_VECTOR ? "vector arguments" : "scalar arguments"),
           type_what(t));
      return -1;
    }
  }
  return e->type;
}

static const char* cmp_spelling(int op) {
  static const char* s[] = {"<", "<=", ">", ">="};
  return op >= 0 && op < 4 ? s[op] : "?";
}

/* returns the node's type, or -1 after an error */
static int resolve(checker* c, mdl_ast* e, int cond_ok) {
  int ta, tb;
  switch (e->kind) {
    case MDL_NUM: e->type = MDL_SCALAR; return MDL_SCALAR;
    case MDL_NAME:
      if (resolve_name(c, e) < 0) return -1;
      return e->type;
    case MDL_CALL: return resolve_call(c, e);
    case MDL_NEG:
      if ((ta = value_of(c, e->a[0], resolve(c, e->a[0], 0))) < 0) return -1;
      e->type = (mdl_type)ta;
      return ta;
    case MDL_CMP:
      if (!cond_ok) {
        fail(c, BASE_ERR_TYPE, e->loc,
             "comparison '%s' is allowed only as the first argument of if()", cmp_spelling(e->op));
        return -1;
      }
      for (int i = 0; i < 2; i++) {
        int t = value_of(c, e->a[i], resolve(c, e->a[i], 0));
        if (t < 0) return -1;
        if (t != MDL_SCALAR) {
          fail(c, BASE_ERR_TYPE, e->loc, "comparison '%s' needs scalars, but has a vector",
               cmp_spelling(e->op));
          return -1;
        }
      }
      e->type = MDL_BOOL;
      return MDL_BOOL;
    default: break;
  }
  if ((ta = value_of(c, e->a[0], resolve(c, e->a[0], 0))) < 0) return -1;
  if ((tb = value_of(c, e->a[1], resolve(c, e->a[1], 0))) < 0) return -1;
  switch (e->kind) {
    case MDL_ADD:
    case MDL_SUB:
      if (ta != tb) {
        fail(c, BASE_ERR_TYPE, e->loc, "'%c' needs two scalars or two vectors, but has %s and %s",
             e->kind == MDL_ADD ? '+' : '-', type_what(ta), type_what(tb));
        return -1;
      }
      e->type = (mdl_type)ta;
      return ta;
    case MDL_MUL:
      if (ta == MDL_VECTOR && tb == MDL_VECTOR) {
        fail(c, BASE_ERR_TYPE, e->loc,
             "'*' cannot multiply two vectors; use dot(a, b) or cross(a, b)");
        return -1;
      }
      e->type = ta == MDL_VECTOR || tb == MDL_VECTOR ? MDL_VECTOR : MDL_SCALAR;
      return e->type;
    case MDL_DIV:
      if (tb != MDL_SCALAR) {
        fail(c, BASE_ERR_TYPE, e->loc, "'/' cannot divide by a vector");
        return -1;
      }
      e->type = (mdl_type)ta;
      return ta;
    case MDL_POW:
      if (ta != MDL_SCALAR || tb != MDL_SCALAR) {
        fail(c, BASE_ERR_TYPE, e->loc, "'^' needs scalars, but has %s and %s", type_what(ta),
             type_what(tb));
        return -1;
      }
      e->type = MDL_SCALAR;
      return MDL_SCALAR;
    default: return -1;
  }
}

int mdl_check_expr(mdl_reader* rd, mdl_ast* e, base_loc start, mdl_type want, const mdl_cx* cx) {
  checker c = {rd, cx, 0};
  int t = resolve(&c, e, 0);
  if (t < 0) return -1;
  if (t == MDL_POINTT || t == MDL_BODYT) {
    value_of(&c, e, t);
    return -1;
  }
  if (t != (int)want) {
    if (want == MDL_VECTOR)
      fail(&c, BASE_ERR_TYPE, start,
           "%s must be a vector, but this is a scalar (multiply by a unit vector, e.g. 3*N.z)",
           cx->what);
    else
      fail(&c, BASE_ERR_TYPE, start, "%s must be a scalar, but this is a vector", cx->what);
    return -1;
  }
  return 0;
}

int mdl_check_finite(mdl_reader* rd, mdl_ast* const* e, int n, const char* what,
                     const char* const* parts) {
  for (int k = 0; k < n; k++) {
    if (!e[k]) continue;
    double v = mdl_eval_const(rd->m, e[k]);
    if (!isfinite(v)) {
      mdl_err(rd, BASE_ERR_MATH, start_of(e[k]), "%s: %s = %s is not a finite number", what,
              parts[k], isnan(v) ? "nan" : v > 0 ? "inf" : "-inf");
      return -1;
    }
  }
  return 0;
}
