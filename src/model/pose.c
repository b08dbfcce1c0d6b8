/* pose outputs: every body's origin, mass center and axes in N as outputs of the model, for
 * pictures of the mechanism (scripts/view.py). Their descriptions carry the tree: the `_x` output
 * of a body's origin reads "view: origin of B; parent P; joint jx jy jz" (joint point in P's axes
 * from P's origin, with the parameters' values). */
#include <stdio.h>
#include <string.h>

#include "model/internal.h"

static mdl_ast* node(base_arena* a, mdl_ast_kind k, mdl_type t) {
  mdl_ast* e = base_arena_alloc(a, sizeof *e);
  if (e) {
    e->kind = k;
    e->type = t;
  }
  return e;
}

static mdl_ast* unit(base_arena* a, int body, int axis) {
  static const char* n[3] = {"x", "y", "z"};
  mdl_ast* e = node(a, MDL_NAME, MDL_VECTOR);
  if (!e) return NULL;
  e->ref = MDL_REF_UNIT;
  e->index = body;
  e->axis = axis;
  char buf[300];
  snprintf(buf, sizeof buf, "N.%s", n[axis]);
  e->name = base_arena_strdup(a, buf);
  return e;
}

static mdl_ast* call2(base_arena* a, const char* fn, mdl_type t, mdl_ast* x, mdl_ast* y) {
  mdl_ast* e = node(a, MDL_CALL, t);
  mdl_ast** args = base_arena_alloc(a, 2 * sizeof *args);
  if (!e || !args) return NULL;
  e->name = fn;
  e->n = y ? 2 : 1;
  e->a = args;
  args[0] = x;
  args[1] = y;
  return e;
}

static int name_taken(const mdl_model* m, const char* s) {
  for (int i = 0; i < m->nparams; i++)
    if (!strcmp(m->params[i].name, s)) return 1;
  for (int i = 0; i < m->ninputs; i++)
    if (!strcmp(m->inputs[i].name, s)) return 1;
  for (int i = 0; i < m->nbodies; i++)
    if (!strcmp(m->bodies[i].name, s)) return 1;
  for (int i = 0; i < m->npoints; i++)
    if (m->points[i].name && !strcmp(m->points[i].name, s)) return 1;
  for (int i = 0; i < m->nloads; i++)
    if (!strcmp(m->loads[i].name, s)) return 1;
  for (int i = 0; i < m->noutputs; i++)
    if (!strcmp(m->outputs[i].name, s)) return 1;
  for (int i = 0; i < m->ndofs; i++) {
    size_t n = strlen(m->dofs[i].name);
    if ((s[0] == 'q' || s[0] == 'u') && s[1] == '_' && strlen(s) == n + 2 &&
        !strcmp(s + 2, m->dofs[i].name))
      return 1;
  }
  return 0;
}

base_code mdl_add_pose_outputs(mdl_model* m, base_diags* d) {
  base_arena* a = &m->arena;
  int per = 3 + 3 + 9, n = m->noutputs + per * m->nbodies;
  mdl_output* out = base_arena_alloc(a, (size_t)(n ? n : 1) * sizeof *out);
  if (!out) return base_error(d, BASE_ERR_MEMORY, (base_loc){m->file, 0, 0}, "out of memory");
  memcpy(out, m->outputs, (size_t)m->noutputs * sizeof *out);
  int k = m->noutputs;
  static const char* ax[3] = {"x", "y", "z"};
  for (int b = 0; b < m->nbodies; b++) {
    const mdl_body* B = &m->bodies[b];
    for (int what = 0; what < 3; what++) {
      for (int i = 0; i < 3; i++) {
        for (int j = 0; j < (what == 2 ? 3 : 1); j++) {
          char name[400];
          if (what == 0) snprintf(name, sizeof name, "%s_%s", B->name, ax[i]);
          if (what == 1) snprintf(name, sizeof name, "%s_cm_%s", B->name, ax[i]);
          if (what == 2) snprintf(name, sizeof name, "%s_R%d%d", B->name, i + 1, j + 1);
          if (name_taken(m, name)) {
            m->noutputs = k;
            return base_error(d, BASE_ERR_NAME, B->loc,
                              "pose outputs: the name '%s' is taken (rename it to view the model)",
                              name);
          }
          mdl_output* o = &out[k++];
          memset(o, 0, sizeof *o);
          o->name = base_arena_strdup(a, name);
          o->unit = what == 2 ? "" : "m";
          o->loc = B->loc;
          char desc[600];
          if (what == 0 && i == 0) {
            double jp[3];
            for (int c = 0; c < 3; c++) jp[c] = mdl_eval_const(m, B->joint[c]);
            snprintf(desc, sizeof desc, "view: origin of %s; parent %s; joint %.17g %.17g %.17g",
                     B->name, B->parent < 0 ? "N" : m->bodies[B->parent].name, jp[0], jp[1],
                     jp[2]);
          } else {
            snprintf(desc, sizeof desc, "view: %s of %s",
                     what == 0 ? "origin" : what == 1 ? "mass center" : "axes", B->name);
          }
          o->description = base_arena_strdup(a, desc);
          mdl_ast* v;
          if (what < 2) {
            mdl_ast* p = node(a, MDL_NAME, MDL_POINTT);
            if (!p) return base_error(d, BASE_ERR_MEMORY, B->loc, "out of memory");
            p->ref = MDL_REF_POINT;
            p->index = what == 0 ? B->origin_point : B->cm_point;
            p->name = m->points[p->index].name;
            v = call2(a, "pos", MDL_VECTOR, p, NULL);
          } else {
            v = unit(a, b, j);
            if (v) v->name = base_arena_strdup(a, B->name);
          }
          o->expr = call2(a, "dot", MDL_SCALAR, v, unit(a, -1, i));
          if (!o->expr || !v) return base_error(d, BASE_ERR_MEMORY, B->loc, "out of memory");
        }
      }
    }
  }
  m->outputs = out;
  m->noutputs = k;
  return BASE_OK;
}
