/* sym/transform: differentiation, substitution, truncation, evaluation (memoised per call) */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sym/expr.h"
#include "sym/internal.h"

/* rebuilds a node of e's shape from new arguments, through the canonicalising constructors */
static sym_expr* rebuild(sym_ctx* ctx, const sym_expr* e, sym_expr** a) {
  switch (e->kind) {
    case SYM_ADD: {
      sym_expr* s = sym_addn(ctx, (int)e->n, a);
      return e->num != 0.0 ? sym_add(ctx, s, sym_num(ctx, e->num)) : s;
    }
    case SYM_MUL: {
      sym_expr* p = sym_muln(ctx, (int)e->n, a);
      return e->num != 1.0 ? sym_mul(ctx, sym_num(ctx, e->num), p) : p;
    }
    case SYM_POW:
      return sym_pow(ctx, a[0], a[1]);
    case SYM_FUN:
      return e->n == 1 ? sym_fun1(ctx, e->fn, a[0]) : sym_fun2(ctx, e->fn, a[0], a[1]);
    case SYM_IF:
      return sym_if(ctx, e->fn, a[0], a[1], a[2]);
    default:
      return (sym_expr*)e;
  }
}

/* ---- generic memoised bottom-up map over non-leaf nodes ---- */
typedef struct {
  sym_ctx* ctx;
  idmap memo;
  sym_expr* (*leaf)(void* self, sym_expr* symbol); /* new value of a symbol */
  int always_rebuild;                             /* rebuild even when arguments are unchanged */
} mapper;

static sym_expr* map_rec(mapper* m, sym_expr* e) {
  if (e->kind == SYM_NUM) return e;
  sym_expr* r = idmap_get(&m->memo, e->id);
  if (r) return r;
  if (m->ctx->depth > SYM_MAX_DEPTH) return sym_fail(m->ctx, "expression nested too deeply");
  m->ctx->depth++;
  if (e->kind == SYM_SYMBOL) {
    r = m->leaf(m, e);
  } else {
    sym_expr* stack[8];
    sym_expr** a = e->n <= 8 ? stack : malloc(e->n * sizeof *a);
    if (!a) return sym_fail(m->ctx, "out of memory");
    int changed = 0;
    for (uint32_t i = 0; i < e->n; i++) {
      a[i] = map_rec(m, e->args[i]);
      if (a[i] != e->args[i]) changed = 1;
    }
    r = (changed || m->always_rebuild) ? rebuild(m->ctx, e, a) : e;
    if (a != stack) free(a);
  }
  m->ctx->depth--;
  idmap_put(&m->memo, e->id, r);
  return r;
}

/* substitution */
typedef struct {
  mapper m;
  sym_map_fn fn;
  void* ud;
} subst_state;

static sym_expr* subst_leaf(void* self, sym_expr* s) {
  subst_state* st = self;
  sym_expr* r = st->fn(st->ud, st->m.ctx, s);
  if (r) return r;
  if ((s->fn == SYM_INTERM || s->fn == SYM_CONST) && s->def) {
    sym_expr* d = map_rec(&st->m, s->def);
    if (d != s->def) return s->fn == SYM_INTERM ? sym_interm(st->m.ctx, d) : d;
  }
  return s;
}

sym_expr* sym_subst(sym_ctx* ctx, sym_expr* e, sym_map_fn fn, void* ud) {
  subst_state st = {{ctx, {0}, subst_leaf, 0}, fn, ud};
  sym_expr* r = map_rec(&st.m, e);
  idmap_free(&st.m.memo);
  return r;
}

static sym_expr* keep_symbol(void* ud, sym_ctx* ctx, sym_expr* s) {
  (void)ud, (void)ctx, (void)s;
  return NULL;
}

sym_expr* sym_small_truncate(sym_ctx* ctx, sym_expr* e) {
  subst_state st = {{ctx, {0}, subst_leaf, 1}, keep_symbol, NULL};
  sym_expr* r = map_rec(&st.m, e);
  idmap_free(&st.m.memo);
  return r;
}

static sym_expr* expand_leaf(void* self, sym_expr* s) {
  mapper* m = self;
  if ((s->fn == SYM_INTERM || s->fn == SYM_CONST) && s->def) return map_rec(m, s->def);
  return s;
}

sym_expr* sym_expand_interm(sym_ctx* ctx, sym_expr* e) {
  mapper m = {ctx, {0}, expand_leaf, 0};
  sym_expr* r = map_rec(&m, e);
  idmap_free(&m.memo);
  return r;
}

/* ---- parameter-only parts named as constants ---- */
/* a node that depends on parameters alone becomes a constant; a sum or product with two or more
 * parameter-only operands (a numeric term or coefficient counted as one) gets them as a single
 * constant operand: p1 + p2 + x -> P + x, 2*p1*p2*x -> P*x */
static sym_expr* hoist_rec(sym_ctx* ctx, idmap* memo, sym_expr* e) {
  if (e->kind == SYM_NUM) return e;
  sym_expr* r = idmap_get(memo, e->id);
  if (r) return r;
  if (ctx->depth > SYM_MAX_DEPTH) return sym_fail(ctx, "expression nested too deeply");
  ctx->depth++;
  if (e->kind == SYM_SYMBOL) {
    r = e;
    if (e->fn == SYM_INTERM && e->def) {
      sym_expr* d = hoist_rec(ctx, memo, e->def);
      if (d != e->def) r = sym_interm(ctx, d);
    }
  } else if (e->flags & SYM_F_CONST) {
    r = sym_const(ctx, e);
  } else {
    sym_expr** a = malloc((e->n + 1) * sizeof *a);
    if (!a) {
      ctx->depth--;
      return sym_fail(ctx, "out of memory");
    }
    int changed = 0;
    for (uint32_t i = 0; i < e->n; i++) {
      a[i] = hoist_rec(ctx, memo, e->args[i]);
      if (a[i] != e->args[i]) changed = 1;
    }
    int nary = e->kind == SYM_ADD || e->kind == SYM_MUL;
    double unit = e->kind == SYM_ADD ? 0.0 : 1.0;
    int nconst = 0;
    for (uint32_t i = 0; nary && i < e->n; i++) nconst += (a[i]->flags & SYM_F_CONST) != 0;
    if (nary && nconst + (e->num != unit) >= 2) {
      /* the constant operands first (with the numeric part), then the rest */
      sym_expr** c = malloc((e->n + 1) * sizeof *c);
      if (!c) {
        free(a);
        ctx->depth--;
        return sym_fail(ctx, "out of memory");
      }
      int nc = 0, nr = 0;
      if (e->num != unit) c[nc++] = sym_num(ctx, e->num);
      for (uint32_t i = 0; i < e->n; i++) {
        if (a[i]->flags & SYM_F_CONST)
          c[nc++] = a[i];
        else
          a[nr++] = a[i];
      }
      a[nr++] = sym_const(ctx, e->kind == SYM_ADD ? sym_addn(ctx, nc, c) : sym_muln(ctx, nc, c));
      r = e->kind == SYM_ADD ? sym_addn(ctx, nr, a) : sym_muln(ctx, nr, a);
      free(c);
    } else {
      r = changed ? rebuild(ctx, e, a) : e;
    }
    free(a);
  }
  ctx->depth--;
  idmap_put(memo, e->id, r);
  return r;
}

/* the results are kept in ctx for the next call (the order search counts many systems that
 * share most of their nodes); sym_declare_small forgets them */
void sym_hoist_consts(sym_ctx* ctx, int n, sym_expr* const* es, sym_expr** out) {
  for (int i = 0; i < n; i++) out[i] = hoist_rec(ctx, &ctx->hoisted, es[i]);
}

/* ---- differentiation ---- */
typedef struct {
  sym_ctx* ctx;
  idmap memo;
  sym_expr* x;          /* partial: the variable */
  sym_dsym_fn dsym;     /* total time derivative: symbol rates */
  void* ud;
  sym_map_fn tangent;   /* directional derivative: leaf tangents */
} diff_state;

static sym_expr* d_rec(diff_state* st, sym_expr* e);

static sym_expr* d_symbol(diff_state* st, sym_expr* s) {
  sym_ctx* ctx = st->ctx;
  if (st->tangent) {
    if (s->fn == SYM_INTERM && s->def) return sym_interm(ctx, d_rec(st, s->def));
    sym_expr* r = st->tangent(st->ud, ctx, s);
    return r ? r : ctx->zero;
  }
  if ((s->fn == SYM_INTERM || s->fn == SYM_CONST) && s->def) {
    if (st->dsym && s->fn == SYM_CONST) return ctx->zero;
    /* the derivative of an intermediate is itself worth naming: it is shared by all users */
    return sym_interm(ctx, d_rec(st, s->def));
  }
  if (st->dsym) {
    if (s->fn == SYM_TIME) return ctx->one;
    sym_expr* r = st->dsym(st->ud, ctx, s);
    return r ? r : ctx->zero;
  }
  return s == st->x ? ctx->one : ctx->zero;
}

static sym_expr* d_fun(diff_state* st, sym_expr* e) {
  sym_ctx* c = st->ctx;
  sym_expr* a = e->args[0];
  sym_expr* da = d_rec(st, a);
  if (e->n == 1 && sym_is_zero(da)) return c->zero;
  switch (e->fn) {
    case SYM_SIN: return sym_mul(c, sym_fun1(c, SYM_COS, a), da);
    case SYM_COS: return sym_neg(c, sym_mul(c, sym_fun1(c, SYM_SIN, a), da));
    case SYM_TAN: return sym_mul(c, sym_add(c, c->one, sym_powi(c, e, 2)), da);
    case SYM_ASIN:
      return sym_mul(c, da, sym_powi(c, sym_sub(c, c->one, sym_powi(c, a, 2)), -0.5));
    case SYM_ACOS:
      return sym_neg(c, sym_mul(c, da, sym_powi(c, sym_sub(c, c->one, sym_powi(c, a, 2)), -0.5)));
    case SYM_ATAN: return sym_div(c, da, sym_add(c, c->one, sym_powi(c, a, 2)));
    case SYM_SQRT: return sym_div(c, da, sym_mul(c, sym_num(c, 2), e));
    case SYM_EXP: return sym_mul(c, e, da);
    case SYM_LOG: return sym_div(c, da, a);
    case SYM_ABS: return sym_mul(c, sym_fun1(c, SYM_SIGN, a), da);
    case SYM_SIGN: return c->zero;
    case SYM_ATAN2: {
      /* atan2(y, x): (x dy - y dx) / (x^2 + y^2) */
      sym_expr* x = e->args[1];
      sym_expr* dx = d_rec(st, x);
      sym_expr* num = sym_sub(c, sym_mul(c, x, da), sym_mul(c, a, dx));
      return sym_div(c, num, sym_add(c, sym_powi(c, x, 2), sym_powi(c, a, 2)));
    }
    case SYM_MIN:
    case SYM_MAX: {
      sym_expr* b = e->args[1];
      sym_expr* db = d_rec(st, b);
      /* min picks a where b - a > 0, max where a - b > 0 */
      sym_expr* cond = e->fn == SYM_MIN ? sym_sub(c, b, a) : sym_sub(c, a, b);
      return sym_if(c, SYM_REL_GT, cond, da, db);
    }
  }
  return sym_fail(c, "derivative of an unknown function");
}

static sym_expr* d_rec(diff_state* st, sym_expr* e) {
  sym_ctx* c = st->ctx;
  if (e->kind == SYM_NUM) return c->zero;
  sym_expr* r = idmap_get(&st->memo, e->id);
  if (r) return r;
  if (c->depth > SYM_MAX_DEPTH) return sym_fail(c, "expression nested too deeply");
  c->depth++;
  switch (e->kind) {
    case SYM_SYMBOL:
      r = d_symbol(st, e);
      break;
    case SYM_ADD: {
      sym_expr** t = malloc(e->n * sizeof *t);
      if (!t) return sym_fail(c, "out of memory");
      for (uint32_t i = 0; i < e->n; i++) t[i] = d_rec(st, e->args[i]);
      r = sym_addn(c, (int)e->n, t);
      free(t);
      break;
    }
    case SYM_MUL: {
      /* product rule; factor i replaced by its derivative */
      sym_expr** terms = malloc(e->n * sizeof *terms);
      sym_expr** f = malloc((e->n + 1) * sizeof *f);
      if (!terms || !f) {
        free(terms);
        free(f);
        return sym_fail(c, "out of memory");
      }
      int nt = 0;
      for (uint32_t i = 0; i < e->n; i++) {
        sym_expr* di = d_rec(st, e->args[i]);
        if (sym_is_zero(di)) continue;
        for (uint32_t k = 0; k < e->n; k++) f[k] = k == i ? di : e->args[k];
        f[e->n] = sym_num(c, e->num);
        terms[nt++] = sym_muln(c, (int)e->n + 1, f);
      }
      r = sym_addn(c, nt, terms);
      free(terms);
      free(f);
      break;
    }
    case SYM_POW: {
      sym_expr *b = e->args[0], *x = e->args[1];
      sym_expr* db = d_rec(st, b);
      if (x->kind == SYM_NUM) {
        r = sym_mul(c, sym_mul(c, x, sym_powi(c, b, x->num - 1)), db);
      } else {
        /* d(b^x) = b^x (x' log b + x b'/b) */
        sym_expr* dx = d_rec(st, x);
        sym_expr* s = sym_add(c, sym_mul(c, dx, sym_fun1(c, SYM_LOG, b)),
                              sym_div(c, sym_mul(c, x, db), b));
        r = sym_mul(c, e, s);
      }
      break;
    }
    case SYM_FUN:
      r = d_fun(st, e);
      break;
    case SYM_IF:
      r = sym_if(c, e->fn, e->args[0], d_rec(st, e->args[1]), d_rec(st, e->args[2]));
      break;
  }
  c->depth--;
  idmap_put(&st->memo, e->id, r);
  return r;
}

sym_expr* sym_diff(sym_ctx* ctx, sym_expr* e, sym_expr* x) {
  diff_state st = {ctx, {0}, x, NULL, NULL, NULL};
  sym_expr* r = d_rec(&st, e);
  idmap_free(&st.memo);
  return r;
}

void sym_jvp(sym_ctx* ctx, int n, sym_expr* const* es, sym_map_fn tangent, void* ud,
             sym_expr** out) {
  diff_state st = {ctx, {0}, NULL, NULL, ud, tangent};
  for (int i = 0; i < n; i++) out[i] = d_rec(&st, es[i]);
  idmap_free(&st.memo);
}

sym_expr* sym_dt(sym_ctx* ctx, sym_expr* e, sym_dsym_fn dsym, void* ud) {
  diff_state st = {ctx, {0}, NULL, dsym, ud, NULL};
  sym_expr* r = d_rec(&st, e);
  idmap_free(&st.memo);
  return r;
}

/* ---- dependence ---- */
static int dep_rec(sym_ctx* ctx, idmap* memo, sym_expr* e, sym_expr* s) {
  if (e == s) return 1;
  if (e->kind == SYM_NUM) return 0;
  sym_expr* r = idmap_get(memo, e->id);
  if (r) return r == ctx->one;
  if (ctx->depth > SYM_MAX_DEPTH) {
    sym_fail(ctx, "expression nested too deeply");
    return 1;
  }
  ctx->depth++;
  int d = 0;
  if (e->kind == SYM_SYMBOL) {
    if (e->def) d = dep_rec(ctx, memo, e->def, s);
  } else {
    for (uint32_t i = 0; i < e->n && !d; i++) d = dep_rec(ctx, memo, e->args[i], s);
  }
  ctx->depth--;
  idmap_put(memo, e->id, d ? ctx->one : ctx->zero);
  return d;
}

int sym_depends_on(sym_ctx* ctx, sym_expr* e, sym_expr* s) {
  idmap memo = {0};
  int d = dep_rec(ctx, &memo, e, s);
  idmap_free(&memo);
  return d;
}

/* ---- numerical evaluation ---- */
static double ev(sym_ctx* ctx, sym_expr* e, const sym_env* env);

static double ev_node(sym_ctx* ctx, sym_expr* e, const sym_env* env) {
  switch (e->kind) {
    case SYM_NUM:
      return e->num;
    case SYM_SYMBOL:
      if (e->def) return ev(ctx, e->def, env);
      if (e->fn == SYM_TIME) return env->t;
      return env->v[e->fn] ? env->v[e->fn][e->index] : NAN;
    case SYM_ADD: {
      double s = e->num;
      for (uint32_t i = 0; i < e->n; i++) s += ev(ctx, e->args[i], env);
      return s;
    }
    case SYM_MUL: {
      double p = e->num;
      for (uint32_t i = 0; i < e->n; i++) p *= ev(ctx, e->args[i], env);
      return p;
    }
    case SYM_POW: {
      double b = ev(ctx, e->args[0], env), x = ev(ctx, e->args[1], env);
      if (x == -1.0) return 1.0 / b;
      if (x == 2.0) return b * b;
      if (x == 0.5) return sqrt(b);
      return pow(b, x);
    }
    case SYM_FUN: {
      double a = ev(ctx, e->args[0], env);
      double b = e->n > 1 ? ev(ctx, e->args[1], env) : 0.0;
      return sym_fold_fn(e->fn, a, b);
    }
    case SYM_IF: {
      double c = ev(ctx, e->args[0], env);
      int take = e->fn == SYM_REL_GE ? c >= 0 : c > 0;
      return take ? ev(ctx, e->args[1], env) : ev(ctx, e->args[2], env);
    }
  }
  return NAN;
}

static double ev(sym_ctx* ctx, sym_expr* e, const sym_env* env) {
  if (e->kind == SYM_NUM) return e->num;
  if (e->id < ctx->eval_cap && ctx->eval_stamp[e->id] == ctx->stamp) return ctx->eval_val[e->id];
  if (ctx->depth > SYM_MAX_DEPTH) {
    sym_fail(ctx, "expression nested too deeply");
    return NAN;
  }
  ctx->depth++;
  double v = ev_node(ctx, e, env);
  ctx->depth--;
  if (e->id < ctx->eval_cap) {
    ctx->eval_stamp[e->id] = ctx->stamp;
    ctx->eval_val[e->id] = v;
  }
  return v;
}

static void eval_begin(sym_ctx* ctx) {
  if (ctx->eval_cap < ctx->next_id) {
    uint32_t cap = ctx->next_id + ctx->next_id / 2 + 64;
    double* v = realloc(ctx->eval_val, cap * sizeof *v);
    uint32_t* s = v ? realloc(ctx->eval_stamp, cap * sizeof *s) : NULL;
    if (v) ctx->eval_val = v;
    if (s) {
      memset(s + ctx->eval_cap, 0, (cap - ctx->eval_cap) * sizeof *s);
      ctx->eval_stamp = s;
      ctx->eval_cap = cap;
    }
  }
  if (++ctx->stamp == 0) {
    memset(ctx->eval_stamp, 0, ctx->eval_cap * sizeof *ctx->eval_stamp);
    ctx->stamp = 1;
  }
}

double sym_eval(sym_ctx* ctx, sym_expr* e, const sym_env* env) {
  eval_begin(ctx);
  return ev(ctx, e, env);
}

void sym_eval_many(sym_ctx* ctx, int n, sym_expr* const* es, const sym_env* env, double* out) {
  eval_begin(ctx);
  for (int i = 0; i < n; i++) out[i] = ev(ctx, es[i], env);
}
