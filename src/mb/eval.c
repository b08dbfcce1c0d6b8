/* mb/eval: model expressions (already name- and type-checked by src/model) to symbolic values */
#include <string.h>

#include "mb/internal.h"

const vec_frame* mb_frame_of(mb_work* w, int body) { return body < 0 ? w->N : w->wb[body].frame; }

sym_vec mb_pos_origin(mb_work* w, int body) {
  sym_vec r = vec_zero();
  for (int b = body; b >= 0; b = w->m->bodies[b].parent) r = vec_add(w->vs, r, w->wb[b].r_a0b0);
  return r;
}

sym_vec mb_point_local(mb_work* w, int point) {
  const mdl_point* p = &w->m->points[point];
  sym_expr* c[3];
  for (int k = 0; k < 3; k++) c[k] = p->at[k] ? mb_eval_scalar(w, p->at[k], NULL) : sym_zero(w->ctx);
  return vec_in(w->vs, mb_frame_of(w, p->body), c);
}

sym_vec mb_pos_point(mb_work* w, int point) {
  int b = w->m->points[point].body;
  return vec_add(w->vs, mb_pos_origin(w, b), mb_point_local(w, point));
}

/* v_i of a point fixed in B at r^{B0 P}: v_i^{ref} + omega_i^B x r^{ref P} */
sym_vec mb_partial_point(mb_work* w, int body, sym_vec r_b0p, int i) {
  if (body < 0) return vec_zero();
  mb_work_body* wb = &w->wb[body];
  sym_vec r = vec_sub(w->vs, r_b0p, wb->r_ref);
  return vec_add(w->vs, wb->vi[i], vec_cross(w->vs, wb->wi[i], r));
}

sym_vec mb_vel_point(mb_work* w, int point) {
  int b = w->m->points[point].body;
  sym_vec v = vec_zero();
  if (b < 0) return v;
  sym_vec r = mb_point_local(w, point);
  for (int i = 0; i < w->sys->n; i++)
    v = vec_add(w->vs, v, vec_scale(w->vs, w->sys->u[i], mb_partial_point(w, b, r, i)));
  return v;
}

sym_vec mb_angvel(mb_work* w, int body) { return body < 0 ? vec_zero() : w->wb[body].w; }

/* kinetic energy of every body, each with its own mass and inertia (a fixed body lumped into
 * its parent keeps its own kinematics): 1/2 m v.v of its mass center and 1/2 w.I.w with w's
 * components and I in its own axes */
static sym_expr* kinetic(mb_work* w) {
  sym_ctx* c = w->ctx;
  sym_expr* half = sym_num(c, 0.5);
  sym_expr* T = sym_zero(c);
  for (int b = 0; b < w->m->nbodies; b++) {
    const mb_work_body* wb = &w->wb[b];
    if (!sym_is_zero(wb->mass)) {
      sym_vec r = vec_in(w->vs, wb->frame, wb->cm);
      sym_vec v = vec_zero();
      for (int i = 0; i < w->sys->n; i++)
        v = vec_add(w->vs, v, vec_scale(w->vs, w->sys->u[i], mb_partial_point(w, b, r, i)));
      T = sym_add(c, T, sym_mul(c, sym_mul(c, half, wb->mass), vec_dot(w->vs, v, v)));
    }
    sym_expr* om[3];
    for (int k = 0; k < 3; k++) om[k] = vec_comp(w->vs, wb->w, wb->frame, k);
    for (int j = 0; j < 3; j++)
      for (int k = 0; k < 3; k++)
        if (!sym_is_zero(wb->inertia[3 * j + k]))
          T = sym_add(c, T, sym_mul(c, sym_mul(c, half, wb->inertia[3 * j + k]),
                                    sym_mul(c, om[j], om[k])));
  }
  return T;
}

/* -sum m g . r of every body's mass center, from N's origin */
static sym_expr* gravity_potential(mb_work* w) {
  sym_ctx* c = w->ctx;
  sym_expr* V = sym_zero(c);
  for (int b = 0; b < w->m->nbodies; b++) {
    const mb_work_body* wb = &w->wb[b];
    if (sym_is_zero(wb->mass)) continue;
    sym_vec r = vec_add(w->vs, mb_pos_origin(w, b), vec_in(w->vs, wb->frame, wb->cm));
    V = sym_sub(c, V, sym_mul(c, wb->mass, vec_dot(w->vs, w->gravity, r)));
  }
  return V;
}

static mb_val scalar(sym_expr* s) {
  mb_val v = {0, s, {0, NULL}};
  return v;
}
static mb_val vector(sym_vec x) {
  mb_val v = {1, NULL, x};
  return v;
}

static mb_val eval_call(mb_work* w, const mdl_ast* a, const mb_locals* loc) {
  sym_ctx* c = w->ctx;
  const char* fn = a->name;
  if (!strcmp(fn, "if")) {
    const mdl_ast* cond = a->a[0];
    sym_expr* l = mb_eval_scalar(w, cond->a[0], loc);
    sym_expr* r = mb_eval_scalar(w, cond->a[1], loc);
    sym_expr* x = mb_eval_scalar(w, a->a[1], loc);
    sym_expr* y = mb_eval_scalar(w, a->a[2], loc);
    /* l > r  <=>  l - r > 0;  l < r  <=>  r - l > 0 */
    switch (cond->op) {
      case MDL_GT: return scalar(sym_if(c, SYM_REL_GT, sym_sub(c, l, r), x, y));
      case MDL_GE: return scalar(sym_if(c, SYM_REL_GE, sym_sub(c, l, r), x, y));
      case MDL_LT: return scalar(sym_if(c, SYM_REL_GT, sym_sub(c, r, l), x, y));
      default: return scalar(sym_if(c, SYM_REL_GE, sym_sub(c, r, l), x, y));
    }
  }
  if (!strcmp(fn, "dot"))
    return scalar(vec_dot(w->vs, mb_eval_vector(w, a->a[0], loc), mb_eval_vector(w, a->a[1], loc)));
  if (!strcmp(fn, "cross"))
    return vector(
        vec_cross(w->vs, mb_eval_vector(w, a->a[0], loc), mb_eval_vector(w, a->a[1], loc)));
  if (!strcmp(fn, "mag")) {
    sym_vec v = mb_eval_vector(w, a->a[0], loc);
    return scalar(sym_fun1(c, SYM_SQRT, vec_dot(w->vs, v, v)));
  }
  if (!strcmp(fn, "pos")) return vector(mb_pos_point(w, a->a[0]->index));
  if (!strcmp(fn, "vel")) return vector(mb_vel_point(w, a->a[0]->index));
  if (!strcmp(fn, "angvel")) return vector(mb_angvel(w, a->a[0]->index));
  if (!strcmp(fn, "kinetic") || !strcmp(fn, "gravity_potential")) {
    /* small variables truncate these as every expression: the quadratic terms in them go */
    if (w->m->nsmall > 0)
      base_warning(w->diags, a->loc,
                   "%s() in a model with small variables: terms of second order in them vanish, "
                   "so it is not the energy of the full model", fn);
    return scalar(fn[0] == 'k' ? kinetic(w) : gravity_potential(w));
  }
  int f = sym_fn_lookup(fn);
  if (f < 0) {
    base_error(w->diags, BASE_ERR_NAME, a->loc, "unknown function '%s'", fn);
    return scalar(sym_zero(c));
  }
  sym_expr* x = mb_eval_scalar(w, a->a[0], loc);
  if (sym_fn_table[f].arity == 2) return scalar(sym_fun2(c, f, x, mb_eval_scalar(w, a->a[1], loc)));
  return scalar(sym_fun1(c, f, x));
}

mb_val mb_eval(mb_work* w, const mdl_ast* a, const mb_locals* loc) {
  sym_ctx* c = w->ctx;
  vec_sys* vs = w->vs;
  switch (a->kind) {
    case MDL_NUM:
      return scalar(sym_num(c, a->num));
    case MDL_NAME:
      switch (a->ref) {
        case MDL_REF_PARAM: return scalar(sym_symbol(c, SYM_PARAM, a->index, a->name));
        case MDL_REF_INPUT: return scalar(sym_symbol(c, SYM_INPUT, a->index, a->name));
        case MDL_REF_TIME: return scalar(sym_symbol(c, SYM_TIME, 0, "t"));
        case MDL_REF_COORD: return scalar(w->sys->qa[a->index]);
        case MDL_REF_EULER: return scalar(w->sys->q[a->index]);
        case MDL_REF_SPEED: return scalar(w->sys->u[a->index]);
        case MDL_REF_UNIT:
          if (!mb_frame_of(w, a->index)) {
            base_error(w->diags, BASE_ERR_INPUT, a->loc,
                       "'%s' is a unit vector of a body whose frame is not defined yet here",
                       a->name);
            return vector(vec_zero());
          }
          return vector(vec_unit(vs, mb_frame_of(w, a->index), a->axis));
        case MDL_REF_LOCAL:
          if (loc && loc->local[a->index]) return scalar(loc->local[a->index]);
          base_error(w->diags, BASE_ERR_NAME, a->loc, "'%s' is only defined in a lineforce",
                     a->name);
          return scalar(sym_zero(c));
        default:
          base_error(w->diags, BASE_ERR_TYPE, a->loc, "'%s' is not a value here", a->name);
          return scalar(sym_zero(c));
      }
    case MDL_NEG: {
      mb_val x = mb_eval(w, a->a[0], loc);
      return x.is_vec ? vector(vec_neg(vs, x.v)) : scalar(sym_neg(c, x.s));
    }
    case MDL_ADD:
    case MDL_SUB: {
      mb_val x = mb_eval(w, a->a[0], loc), y = mb_eval(w, a->a[1], loc);
      if (x.is_vec != y.is_vec) {
        base_error(w->diags, BASE_ERR_TYPE, a->loc, "cannot add a scalar and a vector");
        return scalar(sym_zero(c));
      }
      if (x.is_vec)
        return vector(a->kind == MDL_ADD ? vec_add(vs, x.v, y.v) : vec_sub(vs, x.v, y.v));
      return scalar(a->kind == MDL_ADD ? sym_add(c, x.s, y.s) : sym_sub(c, x.s, y.s));
    }
    case MDL_MUL: {
      mb_val x = mb_eval(w, a->a[0], loc), y = mb_eval(w, a->a[1], loc);
      if (x.is_vec && y.is_vec) {
        base_error(w->diags, BASE_ERR_TYPE, a->loc,
                   "cannot multiply two vectors with '*': use dot() or cross()");
        return scalar(sym_zero(c));
      }
      if (x.is_vec) return vector(vec_scale(vs, y.s, x.v));
      if (y.is_vec) return vector(vec_scale(vs, x.s, y.v));
      return scalar(sym_mul(c, x.s, y.s));
    }
    case MDL_DIV: {
      mb_val x = mb_eval(w, a->a[0], loc);
      sym_expr* y = mb_eval_scalar(w, a->a[1], loc);
      if (sym_is_zero(y)) {
        base_error(w->diags, BASE_ERR_MATH, a->loc, "division by zero");
        return scalar(sym_zero(c));
      }
      if (x.is_vec) return vector(vec_scale(vs, sym_div(c, sym_one(c), y), x.v));
      return scalar(sym_div(c, x.s, y));
    }
    case MDL_POW:
      return scalar(sym_pow(c, mb_eval_scalar(w, a->a[0], loc), mb_eval_scalar(w, a->a[1], loc)));
    case MDL_CALL:
      return eval_call(w, a, loc);
    case MDL_CMP:
      base_error(w->diags, BASE_ERR_TYPE, a->loc, "a comparison is only allowed inside if()");
      return scalar(sym_zero(c));
  }
  return scalar(sym_zero(c));
}

sym_expr* mb_eval_scalar(mb_work* w, const mdl_ast* a, const mb_locals* loc) {
  mb_val v = mb_eval(w, a, loc);
  if (v.is_vec) {
    base_error(w->diags, BASE_ERR_TYPE, a->loc, "a scalar is needed here, not a vector");
    return sym_zero(w->ctx);
  }
  return v.s;
}

sym_vec mb_eval_vector(mb_work* w, const mdl_ast* a, const mb_locals* loc) {
  mb_val v = mb_eval(w, a, loc);
  if (!v.is_vec) {
    if (sym_is_zero(v.s)) return vec_zero();
    base_error(w->diags, BASE_ERR_TYPE, a->loc, "a vector is needed here, not a scalar");
    return vec_zero();
  }
  return v.v;
}
