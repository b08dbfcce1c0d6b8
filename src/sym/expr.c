/* sym/expr: construction and canonical forms of the hash-consed expression DAG */
#include "sym/expr.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sym/internal.h"

const sym_fn_info sym_fn_table[SYM_NFNS] = {
    [SYM_SIN] = {"sin", "sin", 1},     [SYM_COS] = {"cos", "cos", 1},
    [SYM_TAN] = {"tan", "tan", 1},     [SYM_ASIN] = {"asin", "asin", 1},
    [SYM_ACOS] = {"acos", "acos", 1},  [SYM_ATAN] = {"atan", "atan", 1},
    [SYM_ATAN2] = {"atan2", "atan2", 2}, [SYM_SQRT] = {"sqrt", "sqrt", 1},
    [SYM_EXP] = {"exp", "exp", 1},     [SYM_LOG] = {"log", "log", 1},
    [SYM_ABS] = {"abs", "fabs", 1},    [SYM_SIGN] = {"sign", "kf_sign", 1},
    [SYM_MIN] = {"min", "fmin", 2},    [SYM_MAX] = {"max", "fmax", 2},
};

int sym_fn_lookup(const char* name) {
  for (int i = 0; i < SYM_NFNS; i++)
    if (strcmp(sym_fn_table[i].name, name) == 0) return i;
  return -1;
}

/* ---- id-keyed map (memo tables, intermediate-variable table) ---- */
void idmap_init(idmap* m) { memset(m, 0, sizeof *m); }
void idmap_free(idmap* m) {
  free(m->keys);
  free(m->vals);
  memset(m, 0, sizeof *m);
}

static void idmap_grow(idmap* m) {
  uint32_t cap = m->cap ? 2 * m->cap : 64;
  uint32_t* keys = calloc(cap, sizeof *keys);
  sym_expr** vals = calloc(cap, sizeof *vals);
  if (!keys || !vals) {
    free(keys);
    free(vals);
    return;
  }
  for (uint32_t i = 0; i < m->cap; i++) {
    if (!m->vals[i]) continue;
    uint32_t h = (m->keys[i] * 2654435761u) & (cap - 1);
    while (vals[h]) h = (h + 1) & (cap - 1);
    keys[h] = m->keys[i];
    vals[h] = m->vals[i];
  }
  free(m->keys);
  free(m->vals);
  m->keys = keys;
  m->vals = vals;
  m->cap = cap;
}

sym_expr* idmap_get(const idmap* m, uint32_t key) {
  if (!m->cap) return NULL;
  uint32_t h = (key * 2654435761u) & (m->cap - 1);
  while (m->vals[h]) {
    if (m->keys[h] == key) return m->vals[h];
    h = (h + 1) & (m->cap - 1);
  }
  return NULL;
}

void idmap_put(idmap* m, uint32_t key, sym_expr* val) {
  if (2 * (m->n + 1) > m->cap) idmap_grow(m);
  if (!m->cap) return;
  uint32_t h = (key * 2654435761u) & (m->cap - 1);
  while (m->vals[h]) {
    if (m->keys[h] == key) {
      m->vals[h] = val;
      return;
    }
    h = (h + 1) & (m->cap - 1);
  }
  m->keys[h] = key;
  m->vals[h] = val;
  m->n++;
}

/* ---- context ---- */
sym_ctx* sym_ctx_new(void) {
  sym_ctx* ctx = calloc(1, sizeof *ctx);
  if (!ctx) return NULL;
  base_arena_init(&ctx->arena);
  idmap_init(&ctx->interm_of);
  idmap_init(&ctx->const_of);
  ctx->zero = sym_num(ctx, 0.0);
  ctx->one = sym_num(ctx, 1.0);
  ctx->nan = sym_num(ctx, NAN);
  return ctx;
}

void sym_ctx_free(sym_ctx* ctx) {
  if (!ctx) return;
  base_arena_free(&ctx->arena);
  base_free_counted(ctx->table, ctx->table_cap, sizeof *ctx->table);
  for (int k = 0; k < SYM_NSYMKINDS; k++) free(ctx->syms[k]);
  idmap_free(&ctx->interm_of);
  idmap_free(&ctx->const_of);
  idmap_free(&ctx->hoisted);
  free(ctx->mul_memo);
  free(ctx->eval_val);
  free(ctx->eval_stamp);
  free(ctx);
}

const char* sym_error(const sym_ctx* ctx) { return ctx->err[0] ? ctx->err : NULL; }
/* the memos of sym_hoist_consts and sym_mul (internal.h) */
static void forget_memos(sym_ctx* ctx) {
  idmap_free(&ctx->hoisted);
  free(ctx->mul_memo);
  ctx->mul_memo = NULL;
}

void sym_clear_error(sym_ctx* ctx) {
  ctx->err[0] = 0;
  forget_memos(ctx); /* results made while failing are not kept */
}
uint32_t sym_node_count(const sym_ctx* ctx) { return ctx->next_id; }
size_t sym_bytes(const sym_ctx* ctx) {
  return ctx->arena.reserved_bytes + (size_t)ctx->table_cap * sizeof(sym_expr*);
}

sym_expr* sym_fail(sym_ctx* ctx, const char* msg) {
  if (!ctx->err[0]) snprintf(ctx->err, sizeof ctx->err, "%s", msg);
  return ctx->nan;
}

int sym_is_nan(const sym_expr* e) { return e->kind == SYM_NUM && isnan(e->num); }

/* ---- interning ---- */
static uint64_t node_hash(int kind, int fn, double num, uint32_t n, sym_expr* const* args,
                          int32_t index) {
  uint64_t h = base_hash_bytes(&num, sizeof num, (uint64_t)kind * 31 + (uint64_t)fn);
  h = base_hash_mix(h, (uint64_t)(uint32_t)index);
  h = base_hash_mix(h, n);
  for (uint32_t i = 0; i < n; i++) h = base_hash_mix(h, args[i]->id);
  return h;
}

static int node_equal(const sym_expr* e, int kind, int fn, double num, uint32_t n,
                      sym_expr* const* args, int32_t index) {
  if (e->kind != kind || e->fn != fn || e->n != n || e->index != index) return 0;
  if (memcmp(&e->num, &num, sizeof num) != 0) return 0;
  for (uint32_t i = 0; i < n; i++)
    if (e->args[i] != args[i]) return 0;
  return 1;
}

static void table_grow(sym_ctx* ctx) {
  uint32_t cap = ctx->table_cap ? 2 * ctx->table_cap : 4096;
  sym_expr** t = base_calloc_counted(cap, sizeof *t);
  if (!t) return;
  for (uint32_t i = 0; i < ctx->table_cap; i++) {
    sym_expr* e = ctx->table[i];
    if (!e) continue;
    uint32_t h = (uint32_t)e->hash & (cap - 1);
    while (t[h]) h = (h + 1) & (cap - 1);
    t[h] = e;
  }
  base_free_counted(ctx->table, ctx->table_cap, sizeof *ctx->table);
  ctx->table = t;
  ctx->table_cap = cap;
}

static int order_of(const sym_expr* e);

/* finds or creates the node; symbols are keyed by (symkind, index) only */
sym_expr* sym_intern_node(sym_ctx* ctx, int kind, int fn, double num, uint32_t n,
                          sym_expr* const* args, int32_t index) {
  uint64_t h = node_hash(kind, fn, num, n, args, index);
  if (2 * (ctx->table_n + 1) > ctx->table_cap) table_grow(ctx);
  if (!ctx->table_cap) return sym_fail(ctx, base_oom_message());
  uint32_t i = (uint32_t)h & (ctx->table_cap - 1);
  while (ctx->table[i]) {
    sym_expr* e = ctx->table[i];
    if (e->hash == h && node_equal(e, kind, fn, num, n, args, index)) return e;
    i = (i + 1) & (ctx->table_cap - 1);
  }
  sym_expr* e = base_arena_alloc(&ctx->arena, sizeof *e + n * sizeof(sym_expr*));
  if (!e) return ctx->nan ? sym_fail(ctx, base_oom_message()) : NULL;
  e->id = ctx->next_id++;
  e->kind = (uint8_t)kind;
  e->fn = (uint8_t)fn;
  e->n = n;
  e->index = index;
  e->hash = h;
  e->num = num;
  for (uint32_t k = 0; k < n; k++) e->args[k] = args[k];
  /* parameter-only subexpressions are constants */
  int isconst = 1;
  if (kind == SYM_SYMBOL) isconst = 0;
  for (uint32_t k = 0; k < n; k++)
    if (!(args[k]->flags & SYM_F_CONST)) isconst = 0;
  if (isconst) e->flags |= SYM_F_CONST;
  e->small = (uint8_t)order_of(e);
  ctx->table[i] = e;
  ctx->table_n++;
  return e;
}

/* ---- smallness ---- */
static int order_of(const sym_expr* e) {
  int o = 0;
  switch (e->kind) {
    case SYM_NUM:
      return 0;
    case SYM_SYMBOL:
      if (e->flags & SYM_F_SMALL) return 1;
      return e->def ? e->def->small : 0;
    case SYM_ADD:
      if (e->num != 0.0) return 0;
      o = 255;
      for (uint32_t i = 0; i < e->n; i++)
        if (e->args[i]->small < o) o = e->args[i]->small;
      return o;
    case SYM_MUL:
      for (uint32_t i = 0; i < e->n; i++) o += e->args[i]->small;
      return o > 255 ? 255 : o;
    case SYM_POW:
      if (e->args[1]->kind == SYM_NUM && e->args[1]->num > 0 &&
          e->args[1]->num == floor(e->args[1]->num) && e->args[1]->num < 64) {
        o = e->args[0]->small * (int)e->args[1]->num;
        return o > 255 ? 255 : o;
      }
      return 0;
    case SYM_FUN:
      if (e->fn == SYM_SIN || e->fn == SYM_TAN || e->fn == SYM_ASIN || e->fn == SYM_ATAN)
        return e->args[0]->small;
      return 0;
    default:
      return 0;
  }
}


static int small_active(const sym_ctx* ctx) { return ctx->nsmall > 0; }

/* ---- leaves ---- */
sym_expr* sym_num(sym_ctx* ctx, double v) {
  if (v == 0.0) v = 0.0; /* one zero: -0.0 folds to 0.0 */
  sym_expr* e = sym_intern_node(ctx, SYM_NUM, 0, v, 0, NULL, 0);
  if (e) e->flags |= SYM_F_CONST;
  return e;
}
sym_expr* sym_zero(sym_ctx* ctx) { return ctx->zero; }
sym_expr* sym_one(sym_ctx* ctx) { return ctx->one; }

static void register_symbol(sym_ctx* ctx, sym_expr* e) {
  int k = e->fn;
  if (e->index >= ctx->nsyms_cap[k]) {
    int cap = ctx->nsyms_cap[k] ? 2 * ctx->nsyms_cap[k] : 16;
    while (cap <= e->index) cap *= 2;
    sym_expr** s = realloc(ctx->syms[k], (size_t)cap * sizeof *s);
    if (!s) return;
    memset(s + ctx->nsyms_cap[k], 0, (size_t)(cap - ctx->nsyms_cap[k]) * sizeof *s);
    ctx->syms[k] = s;
    ctx->nsyms_cap[k] = cap;
  }
  ctx->syms[k][e->index] = e;
  if (e->index + 1 > ctx->nsyms[k]) ctx->nsyms[k] = e->index + 1;
}

sym_expr* sym_symbol(sym_ctx* ctx, sym_symkind kind, int index, const char* name) {
  uint32_t before = ctx->next_id;
  sym_expr* e = sym_intern_node(ctx, SYM_SYMBOL, kind, 0.0, 0, NULL, index);
  if (e->id >= before && ctx->next_id > before) {
    char buf[32];
    if (!name) {
      snprintf(buf, sizeof buf, "s%d_%d", (int)kind, index);
      name = buf;
    }
    e->name = base_arena_strdup(&ctx->arena, name);
    if (kind == SYM_PARAM) e->flags |= SYM_F_CONST;
    register_symbol(ctx, e);
  }
  return e;
}

/* A direct-mapped memo of two-operand products: the symbolic solve's searches form the same
 * products of the same factors over and over (each trial order's factorisation), and
 * canonicalising one costs a sort and a hash-cons lookup. A product depends on its operands
 * alone while no symbol is declared small (sym_declare_small forgets the memo) and no sum is
 * being regrouped; a hit returns the very node sym_muln would. */
#define MUL_MEMO_BITS 14
struct sym_mul_memo {
  uint32_t a, b;
  sym_expr* r;
};

void sym_declare_small(sym_ctx* ctx, sym_expr* s) {
  if (s->kind != SYM_SYMBOL || (s->flags & SYM_F_SMALL)) return;
  s->flags |= SYM_F_SMALL;
  s->small = 1;
  ctx->nsmall++;
  forget_memos(ctx);
}

int sym_symbols_of_kind(const sym_ctx* ctx, sym_symkind kind, sym_expr** out, int cap) {
  int n = 0;
  for (int i = 0; i < ctx->nsyms[kind]; i++)
    if (ctx->syms[kind][i]) {
      if (n < cap) out[n] = ctx->syms[kind][i];
      n++;
    }
  return n;
}

/* ---- sums ---- */
typedef struct {
  sym_expr* term; /* coefficient stripped */
  double coef;
} term_pair;

static sym_expr* strip_coef(sym_ctx* ctx, sym_expr* e, double* coef) {
  if (e->kind == SYM_MUL && e->num != 1.0) {
    *coef = e->num;
    if (e->n == 1) return e->args[0];
    return sym_intern_node(ctx, SYM_MUL, 0, 1.0, e->n, e->args, 0);
  }
  *coef = 1.0;
  return e;
}

/* c * t where t has no coefficient */
static sym_expr* scale_term(sym_ctx* ctx, sym_expr* t, double c) {
  if (c == 1.0) return t;
  if (t->kind == SYM_MUL) return sym_intern_node(ctx, SYM_MUL, 0, c, t->n, t->args, 0);
  return sym_intern_node(ctx, SYM_MUL, 0, c, 1, &t, 0);
}

static int cmp_term(const void* a, const void* b) {
  uint32_t x = ((const term_pair*)a)->term->id, y = ((const term_pair*)b)->term->id;
  return x < y ? -1 : x > y;
}

/* the parameter-only factors of a term and the rest: a*b*x*y -> (a*b, x*y); rest NULL when the
 * term is constant altogether */
static sym_expr* split_constant(sym_ctx* ctx, sym_expr* t, sym_expr** cpart) {
  *cpart = ctx->one;
  if (t->flags & SYM_F_CONST) return NULL;
  if (t->kind != SYM_MUL) return t;
  sym_expr** c = malloc(2 * t->n * sizeof *c);
  if (!c) return t;
  sym_expr** v = c + t->n;
  int nc = 0, nv = 0;
  for (uint32_t k = 0; k < t->n; k++) {
    if (t->args[k]->flags & SYM_F_CONST)
      c[nc++] = t->args[k];
    else
      v[nv++] = t->args[k];
  }
  sym_expr* rest = t;
  if (nc > 0) {
    *cpart = sym_muln(ctx, nc, c);
    rest = sym_muln(ctx, nv, v);
  }
  free(c);
  return rest;
}

typedef struct {
  sym_expr* rest;
  sym_expr* coef; /* constant coefficient, numeric factor included */
  size_t at;
} group_item;

static int cmp_group(const void* a, const void* b) {
  uint32_t x = ((const group_item*)a)->rest->id, y = ((const group_item*)b)->rest->id;
  if (x != y) return x < y ? -1 : 1;
  size_t i = ((const group_item*)a)->at, j = ((const group_item*)b)->at;
  return i < j ? -1 : i > j;
}

/* like terms with constant coefficients: a*z + b*z = P*z with P = a + b a derived constant,
 * one multiplication instead of two; NULL when no two terms share their non-constant part */
static sym_expr* group_constant_coefs(sym_ctx* ctx, term_pair* tp, size_t w, double cst) {
  group_item* g = malloc(w * sizeof *g);
  if (!g) return NULL;
  size_t ng = 0;
  for (size_t i = 0; i < w; i++) {
    sym_expr* cpart;
    sym_expr* rest = split_constant(ctx, tp[i].term, &cpart);
    if (!rest) continue;
    g[ng].rest = rest;
    g[ng].coef = sym_mul(ctx, sym_num(ctx, tp[i].coef), cpart);
    g[ng].at = i;
    ng++;
  }
  qsort(g, ng, sizeof *g, cmp_group);
  int grouped = 0;
  for (size_t i = 0; i + 1 < ng; i++)
    if (g[i].rest == g[i + 1].rest) grouped = 1;
  if (!grouped) {
    free(g);
    return NULL;
  }
  char* used = calloc(w, 1);
  sym_expr** out = malloc((w + 1) * sizeof *out);
  sym_expr** cs = malloc(w * sizeof *cs);
  if (!used || !out || !cs) {
    free(g);
    free(used);
    free(out);
    free(cs);
    return sym_fail(ctx, base_oom_message());
  }
  size_t no = 0;
  for (size_t i = 0; i < ng;) {
    size_t j = i;
    while (j < ng && g[j].rest == g[i].rest) j++;
    if (j - i >= 2) {
      for (size_t k = i; k < j; k++) {
        cs[k - i] = g[k].coef;
        used[g[k].at] = 1;
      }
      sym_expr* coef = sym_const(ctx, sym_addn(ctx, (int)(j - i), cs));
      out[no++] = sym_mul(ctx, coef, g[i].rest);
    }
    i = j;
  }
  for (size_t i = 0; i < w; i++)
    if (!used[i]) out[no++] = scale_term(ctx, tp[i].term, tp[i].coef);
  out[no++] = sym_num(ctx, cst);
  ctx->no_grouping++;
  sym_expr* r = sym_addn(ctx, (int)no, out);
  ctx->no_grouping--;
  free(g);
  free(used);
  free(out);
  free(cs);
  return r;
}

/* a sum of numbers that cancelled to within its own rounding: 0.6 - 0.2 - 0.4 gives 5.6e-17, a
 * product of rotations whose exact entry is 0 gives 1.4e-17. Such a residue carries no digit of
 * the exact value (its error bound, a few ulps of the largest term, is larger than itself), so it
 * is 0: a term, or an operation in every user, fewer */
static int cancelled(double sum, double mag) {
  return sum == 0.0 || fabs(sum) <= 4.0 * DBL_EPSILON * mag;
}

sym_expr* sym_addn(sym_ctx* ctx, int n, sym_expr* const* terms) {
  size_t cap = 0;
  for (int i = 0; i < n; i++) {
    if (sym_is_nan(terms[i])) return ctx->nan;
    cap += terms[i]->kind == SYM_ADD ? terms[i]->n : 1;
  }
  term_pair* tp = malloc((cap ? cap : 1) * sizeof *tp);
  if (!tp) return sym_fail(ctx, base_oom_message());
  double cst = 0.0, cmag = 0.0;
  size_t m = 0;
  for (int i = 0; i < n; i++) {
    sym_expr* e = terms[i];
    if (e->kind == SYM_NUM) {
      cst += e->num;
      cmag += fabs(e->num);
    } else if (e->kind == SYM_ADD) {
      cst += e->num;
      cmag += fabs(e->num);
      for (uint32_t k = 0; k < e->n; k++) {
        tp[m].term = strip_coef(ctx, e->args[k], &tp[m].coef);
        m++;
      }
    } else {
      tp[m].term = strip_coef(ctx, e, &tp[m].coef);
      m++;
    }
  }
  qsort(tp, m, sizeof *tp, cmp_term);
  size_t w = 0;
  for (size_t i = 0; i < m;) {
    sym_expr* t = tp[i].term;
    double c = 0.0, mag = 0.0;
    for (; i < m && tp[i].term == t; i++) {
      c += tp[i].coef;
      mag += fabs(tp[i].coef);
    }
    if (cancelled(c, mag)) continue;
    if (small_active(ctx) && t->small >= 2) continue;
    tp[w].term = t;
    tp[w].coef = c;
    w++;
  }
  if (cancelled(cst, cmag)) cst = 0.0;
  sym_expr* r = w >= 2 && !ctx->no_grouping ? group_constant_coefs(ctx, tp, w, cst) : NULL;
  if (r) {
    free(tp);
    return r;
  }
  if (w == 0) {
    r = sym_num(ctx, cst);
  } else if (w == 1 && cst == 0.0) {
    r = scale_term(ctx, tp[0].term, tp[0].coef);
  } else {
    sym_expr** args = malloc(w * sizeof *args);
    if (!args) {
      free(tp);
      return sym_fail(ctx, base_oom_message());
    }
    for (size_t i = 0; i < w; i++) args[i] = scale_term(ctx, tp[i].term, tp[i].coef);
    r = sym_intern_node(ctx, SYM_ADD, 0, cst, (uint32_t)w, args, 0);
    free(args);
  }
  free(tp);
  return r;
}

sym_expr* sym_add(sym_ctx* ctx, sym_expr* a, sym_expr* b) {
  if (sym_is_zero(a)) return b;
  if (sym_is_zero(b)) return a;
  sym_expr* t[2] = {a, b};
  return sym_addn(ctx, 2, t);
}

sym_expr* sym_sub(sym_ctx* ctx, sym_expr* a, sym_expr* b) {
  if (sym_is_zero(b)) return a;
  return sym_add(ctx, a, sym_neg(ctx, b));
}

/* ---- products ---- */
typedef struct {
  sym_expr* base;
  double ex;
} factor_pair;

static int cmp_factor(const void* a, const void* b) {
  uint32_t x = ((const factor_pair*)a)->base->id, y = ((const factor_pair*)b)->base->id;
  return x < y ? -1 : x > y;
}

static int is_int(double x) { return x == floor(x) && fabs(x) < 1e15; }

static sym_expr* make_pow(sym_ctx* ctx, sym_expr* base, double ex) {
  if (ex == 1.0) return base;
  sym_expr* args[2] = {base, sym_num(ctx, ex)};
  return sym_intern_node(ctx, SYM_POW, 0, 0.0, 2, args, 0);
}

/* an intermediate standing for constants times one other factor (P2*q_E) */
static int scaled_interm(const sym_expr* e) {
  if (e->kind != SYM_SYMBOL || e->fn != SYM_INTERM || !e->def || e->def->kind != SYM_MUL) return 0;
  int other = 0;
  for (uint32_t k = 0; k < e->def->n; k++) {
    const sym_expr* a = e->def->args[k];
    if (a->flags & SYM_F_CONST) continue;
    if (++other > 1 || a->kind != SYM_SYMBOL || a->fn == SYM_INTERM) return 0;
  }
  return 1;
}

/* constants times such an intermediate: its definition in its place, so that the constants
 * meet (mF*Z82 and P2*Z149, with Z82 = P2*q_E and Z149 = mF*q_E, are both P*q_E, and cancel
 * where they should) at the same cost, one multiply */
static sym_expr* const_times_scaled(sym_ctx* ctx, int n, sym_expr* const* fs) {
  int at = -1;
  for (int i = 0; i < n; i++) {
    const sym_expr* e = fs[i];
    if (e->kind == SYM_NUM || (e->flags & SYM_F_CONST)) continue;
    if (e->kind == SYM_MUL) {
      for (uint32_t k = 0; k < e->n; k++)
        if (!(e->args[k]->flags & SYM_F_CONST)) {
          if (at >= 0 || !scaled_interm(e->args[k])) return NULL;
          at = n; /* inside a product: handled below only when it is alone */
        }
      if (at == n) return NULL;
      continue;
    }
    if (at >= 0 || !scaled_interm(e)) return NULL;
    at = i;
  }
  if (at < 0 || at == n) return NULL;
  sym_expr* f[8];
  if (n > 8) return NULL;
  for (int i = 0; i < n; i++) f[i] = i == at ? fs[i]->def : fs[i];
  return sym_muln(ctx, n, f);
}

sym_expr* sym_muln(sym_ctx* ctx, int n, sym_expr* const* fs) {
  size_t cap = 0;
  double coef = 1.0;
  for (int i = 0; i < n; i++) {
    if (sym_is_nan(fs[i])) return ctx->nan;
    if (sym_is_zero(fs[i])) return ctx->zero;
    cap += fs[i]->kind == SYM_MUL ? fs[i]->n : 1;
  }
  if (n >= 2) {
    sym_expr* r = const_times_scaled(ctx, n, fs);
    if (r) return r;
  }
  factor_pair* fp = malloc((cap ? cap : 1) * sizeof *fp);
  if (!fp) return sym_fail(ctx, base_oom_message());
  size_t m = 0;
  for (int i = 0; i < n; i++) {
    sym_expr* e = fs[i];
    sym_expr* const* list = &e;
    uint32_t cnt = 1;
    if (e->kind == SYM_NUM) {
      coef *= e->num;
      continue;
    }
    if (e->kind == SYM_MUL) {
      coef *= e->num;
      list = e->args;
      cnt = e->n;
    }
    for (uint32_t k = 0; k < cnt; k++) {
      sym_expr* f = list[k];
      if (f->kind == SYM_POW && f->args[1]->kind == SYM_NUM) {
        fp[m].base = f->args[0];
        fp[m].ex = f->args[1]->num;
      } else {
        fp[m].base = f;
        fp[m].ex = 1.0;
      }
      m++;
    }
  }
  qsort(fp, m, sizeof *fp, cmp_factor);
  size_t w = 0;
  int order = 0;
  for (size_t i = 0; i < m;) {
    sym_expr* b = fp[i].base;
    double ex = 0.0;
    while (i < m && fp[i].base == b) ex += fp[i++].ex;
    if (ex == 0.0) continue;
    if (ex > 0 && ex < 64 && is_int(ex)) order += b->small * (int)ex;
    fp[w].base = b;
    fp[w].ex = ex;
    w++;
  }
  /* first order in small quantities: in a sum multiplied by something small, the terms that are
   * small themselves give products of two small quantities and are dropped (without expanding
   * the product); an intermediate standing for such a sum is truncated the same way */
  if (small_active(ctx) && order == 1) {
    for (size_t i = 0; i < w; i++) {
      sym_expr* b = fp[i].base;
      sym_expr* s = b->kind == SYM_ADD ? b : (b->kind == SYM_SYMBOL && b->def && b->def->kind == SYM_ADD && b->fn == SYM_INTERM ? b->def : NULL);
      if (!s || fp[i].ex != 1.0 || b->small != 0) continue;
      sym_expr** keep = malloc((s->n + 1) * sizeof *keep);
      if (!keep) {
        free(fp);
        return sym_fail(ctx, base_oom_message());
      }
      int nk = 0;
      for (uint32_t k = 0; k < s->n; k++)
        if (s->args[k]->small == 0) keep[nk++] = s->args[k];
      if ((uint32_t)nk == s->n) {
        free(keep);
        continue;
      }
      keep[nk++] = sym_num(ctx, s->num);
      sym_expr* t = sym_addn(ctx, nk, keep);
      free(keep);
      if (b != s) t = sym_interm(ctx, t);
      sym_expr** f = malloc((w + 1) * sizeof *f);
      if (!f) {
        free(fp);
        return sym_fail(ctx, base_oom_message());
      }
      for (size_t k = 0; k < w; k++) f[k] = k == i ? t : make_pow(ctx, fp[k].base, fp[k].ex);
      f[w] = sym_num(ctx, coef);
      sym_expr* r = sym_muln(ctx, (int)w + 1, f);
      free(f);
      free(fp);
      return r;
    }
  }
  sym_expr* r;
  if (coef == 0.0 || (small_active(ctx) && order >= 2)) {
    r = ctx->zero;
  } else if (w == 0) {
    r = sym_num(ctx, coef);
  } else if (w == 1 && fp[0].ex == 1.0 && fp[0].base->kind == SYM_ADD && coef == -1.0) {
    /* -(a + b) is kept as -a - b: cancellations stay visible at no cost */
    sym_expr* s = fp[0].base;
    sym_expr** t = malloc((s->n + 1) * sizeof *t);
    if (!t) {
      free(fp);
      return sym_fail(ctx, base_oom_message());
    }
    for (uint32_t k = 0; k < s->n; k++) t[k] = sym_neg(ctx, s->args[k]);
    t[s->n] = sym_num(ctx, -s->num);
    r = sym_addn(ctx, (int)s->n + 1, t);
    free(t);
  } else if (w == 1 && coef == 1.0) {
    r = make_pow(ctx, fp[0].base, fp[0].ex);
  } else {
    sym_expr** args = malloc(w * sizeof *args);
    if (!args) {
      free(fp);
      return sym_fail(ctx, base_oom_message());
    }
    for (size_t i = 0; i < w; i++) args[i] = make_pow(ctx, fp[i].base, fp[i].ex);
    r = sym_intern_node(ctx, SYM_MUL, 0, coef, (uint32_t)w, args, 0);
    free(args);
  }
  free(fp);
  return r;
}

sym_expr* sym_mul(sym_ctx* ctx, sym_expr* a, sym_expr* b) {
  if (sym_is_one(a)) return b;
  if (sym_is_one(b)) return a;
  sym_expr* f[2] = {a, b};
  if (ctx->no_grouping || ctx->err[0]) return sym_muln(ctx, 2, f);
  if (!ctx->mul_memo) {
    ctx->mul_memo = calloc((size_t)1 << MUL_MEMO_BITS, sizeof *ctx->mul_memo);
    if (!ctx->mul_memo) return sym_muln(ctx, 2, f);
  }
  uint32_t h = (a->id * 2654435761u) ^ (b->id * 2246822519u);
  struct sym_mul_memo* m = &ctx->mul_memo[h >> (32 - MUL_MEMO_BITS)];
  if (m->r && m->a == a->id && m->b == b->id) return m->r;
  sym_expr* r = sym_muln(ctx, 2, f);
  if (!ctx->err[0]) *m = (struct sym_mul_memo){a->id, b->id, r};
  return r;
}

sym_expr* sym_neg(sym_ctx* ctx, sym_expr* a) {
  if (a->kind == SYM_NUM) return sym_num(ctx, -a->num);
  return sym_mul(ctx, sym_num(ctx, -1.0), a);
}

/* a sum whose canonical sign is negative: its first term has a negative coefficient (with no
 * constant, or a negative one), so that x and -x are told apart deterministically */
static int negated_sum(const sym_expr* a) {
  if (a->kind != SYM_ADD || a->n == 0) return 0;
  const sym_expr* t = a->args[0];
  int neg = t->kind == SYM_MUL && t->num < 0;
  if (a->num != 0.0) return a->num < 0 && neg;
  return neg;
}

sym_expr* sym_powi(sym_ctx* ctx, sym_expr* base, double ex) {
  if (sym_is_nan(base) || isnan(ex)) return ctx->nan;
  if (ex == 0.0) return ctx->one;
  if (ex == 1.0) return base;
  if (base->kind == SYM_NUM) {
    if (base->num == 0.0 && ex < 0) return sym_fail(ctx, "division by zero");
    double v = pow(base->num, ex);
    if (!isfinite(v)) return sym_fail(ctx, "invalid power of a number");
    return sym_num(ctx, v);
  }
  /* (c x y)^k = c^k x^k y^k and (x^a)^k = x^(ak) hold for integer k */
  if (is_int(ex) && (base->kind == SYM_MUL ||
                     (base->kind == SYM_POW && base->args[1]->kind == SYM_NUM))) {
    if (base->kind == SYM_POW) return sym_powi(ctx, base->args[0], base->args[1]->num * ex);
    sym_expr** f = malloc((base->n + 1) * sizeof *f);
    if (!f) return sym_fail(ctx, base_oom_message());
    for (uint32_t k = 0; k < base->n; k++) f[k] = sym_powi(ctx, base->args[k], ex);
    f[base->n] = sym_num(ctx, pow(base->num, ex));
    sym_expr* r = sym_muln(ctx, (int)base->n + 1, f);
    free(f);
    return r;
  }
  if (small_active(ctx) && ex > 0 && is_int(ex) && base->small * ex >= 2) return ctx->zero;
  /* (-s)^k = s^k for even k, -(s^k) for odd k */
  if (is_int(ex) && negated_sum(base)) {
    sym_expr* p = sym_powi(ctx, sym_neg(ctx, base), ex);
    return fmod(fabs(ex), 2.0) == 0.0 ? p : sym_neg(ctx, p);
  }
  /* through muln so x^k * ... and x^-1 share the canonical MUL/POW shapes */
  sym_expr* p = make_pow(ctx, base, ex);
  return p;
}

sym_expr* sym_pow(sym_ctx* ctx, sym_expr* base, sym_expr* ex) {
  if (ex->kind == SYM_NUM) return sym_powi(ctx, base, ex->num);
  if (sym_is_nan(base) || sym_is_nan(ex)) return ctx->nan;
  if (sym_is_one(base)) return ctx->one;
  sym_expr* args[2] = {base, ex};
  return sym_intern_node(ctx, SYM_POW, 0, 0.0, 2, args, 0);
}

sym_expr* sym_div(sym_ctx* ctx, sym_expr* a, sym_expr* b) {
  if (sym_is_zero(b)) return sym_fail(ctx, "division by zero");
  if (b->kind == SYM_NUM) return sym_mul(ctx, a, sym_num(ctx, 1.0 / b->num));
  return sym_mul(ctx, a, sym_powi(ctx, b, -1.0));
}

/* ---- functions ---- */
static double fold1(int fn, double x) {
  switch (fn) {
    case SYM_SIN: return sin(x);
    case SYM_COS: return cos(x);
    case SYM_TAN: return tan(x);
    case SYM_ASIN: return asin(x);
    case SYM_ACOS: return acos(x);
    case SYM_ATAN: return atan(x);
    case SYM_SQRT: return sqrt(x);
    case SYM_EXP: return exp(x);
    case SYM_LOG: return log(x);
    case SYM_ABS: return fabs(x);
    case SYM_SIGN: return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0);
    default: return NAN;
  }
}

double sym_fold_fn(int fn, double x, double y) {
  switch (fn) {
    case SYM_ATAN2: return atan2(x, y);
    case SYM_MIN: return fmin(x, y);
    case SYM_MAX: return fmax(x, y);
    default: return fold1(fn, x);
  }
}

sym_expr* sym_fun1(sym_ctx* ctx, sym_fn fn, sym_expr* a) {
  if (sym_is_nan(a)) return ctx->nan;
  if (a->kind == SYM_NUM) {
    double v = fold1(fn, a->num);
    if (!isfinite(v)) {
      char msg[96];
      snprintf(msg, sizeof msg, "invalid argument %g of %s", a->num, sym_fn_table[fn].name);
      return sym_fail(ctx, msg);
    }
    return sym_num(ctx, v);
  }
  if (small_active(ctx) && a->small >= 1) {
    if (fn == SYM_SIN || fn == SYM_TAN || fn == SYM_ASIN || fn == SYM_ATAN) return a;
    if (fn == SYM_COS) return ctx->one;
  }
  /* odd and even functions of a negated argument (a negated sum shows as a first term with a
   * negative coefficient, since -(a + b) is kept as -a - b) */
  if ((a->kind == SYM_MUL && a->num < 0) || negated_sum(a)) {
    if (fn == SYM_COS || fn == SYM_ABS) return sym_fun1(ctx, fn, sym_neg(ctx, a));
    if (fn == SYM_SIN || fn == SYM_TAN)
      return sym_neg(ctx, sym_fun1(ctx, fn, sym_neg(ctx, a)));
  }
  return sym_intern_node(ctx, SYM_FUN, fn, 0.0, 1, &a, 0);
}

sym_expr* sym_fun2(sym_ctx* ctx, sym_fn fn, sym_expr* a, sym_expr* b) {
  if (sym_is_nan(a) || sym_is_nan(b)) return ctx->nan;
  if (a->kind == SYM_NUM && b->kind == SYM_NUM) {
    double v = sym_fold_fn(fn, a->num, b->num);
    if (!isfinite(v)) return sym_fail(ctx, "invalid arguments of a function");
    return sym_num(ctx, v);
  }
  if ((fn == SYM_MIN || fn == SYM_MAX) && a == b) return a;
  sym_expr* args[2] = {a, b};
  return sym_intern_node(ctx, SYM_FUN, fn, 0.0, 2, args, 0);
}

sym_expr* sym_if(sym_ctx* ctx, int rel, sym_expr* c, sym_expr* a, sym_expr* b) {
  if (sym_is_nan(c) || sym_is_nan(a) || sym_is_nan(b)) return ctx->nan;
  if (c->kind == SYM_NUM) return (rel == SYM_REL_GE ? c->num >= 0 : c->num > 0) ? a : b;
  if (a == b) return a;
  sym_expr* args[3] = {c, a, b};
  return sym_intern_node(ctx, SYM_IF, rel, 0.0, 3, args, 0);
}

/* ---- intermediate variables and constants ---- */
/* not worth a name: a leaf, or a number times a single factor (the number folds into the user) */
static int trivial(const sym_expr* e) {
  if (e->kind == SYM_NUM || e->kind == SYM_SYMBOL) return 1;
  return e->kind == SYM_MUL && e->n == 1 && e->args[0]->kind != SYM_ADD;
}

static sym_expr* named(sym_ctx* ctx, sym_expr* e, int kind, idmap* map, const char* prefix) {
  sym_expr* z = idmap_get(map, e->id);
  if (z) return z;
  int index = ctx->nsyms[kind];
  char name[32];
  snprintf(name, sizeof name, "%s%d", prefix, index + 1);
  z = sym_symbol(ctx, kind, index, name);
  z->def = e;
  z->small = e->small;
  if (kind == SYM_CONST) z->flags |= SYM_F_CONST;
  idmap_put(map, e->id, z);
  return z;
}

sym_expr* sym_const(sym_ctx* ctx, sym_expr* e) {
  if (trivial(e) || sym_is_nan(e)) return e;
  return named(ctx, e, SYM_CONST, &ctx->const_of, "P");
}

sym_expr* sym_interm(sym_ctx* ctx, sym_expr* e) {
  if (trivial(e) || sym_is_nan(e)) return e;
  if (e->flags & SYM_F_CONST) return sym_const(ctx, e);
  return named(ctx, e, SYM_INTERM, &ctx->interm_of, "Z");
}

/* ---- printing for listings ---- */
static void print_prec(base_buf* b, const sym_expr* e, int prec);

static void print_factor(base_buf* b, const sym_expr* f, double ex) {
  if (ex == 1.0) {
    print_prec(b, f, 3);
  } else {
    print_prec(b, f, 4);
    base_buf_putc(b, '^');
    if (ex < 0) base_buf_putc(b, '(');
    base_buf_double(b, ex);
    if (ex < 0) base_buf_putc(b, ')');
  }
}

/* prec: 1 sum, 2 product operand sign, 3 factor, 4 power base */
static void print_prec(base_buf* b, const sym_expr* e, int prec) {
  switch (e->kind) {
    case SYM_NUM:
      if (e->num < 0 && prec > 1) base_buf_putc(b, '(');
      base_buf_double(b, e->num);
      if (e->num < 0 && prec > 1) base_buf_putc(b, ')');
      return;
    case SYM_SYMBOL:
      base_buf_puts(b, e->name);
      return;
    case SYM_ADD: {
      if (prec > 1) base_buf_putc(b, '(');
      for (uint32_t i = 0; i < e->n; i++) {
        const sym_expr* t = e->args[i];
        if (i > 0) {
          if (t->kind == SYM_MUL && t->num < 0) {
            base_buf_puts(b, " - ");
            if (t->num != -1.0) {
              base_buf_double(b, -t->num);
              base_buf_putc(b, '*');
            }
            for (uint32_t k = 0; k < t->n; k++) {
              if (k) base_buf_putc(b, '*');
              print_prec(b, t->args[k], 3);
            }
            continue;
          }
          base_buf_puts(b, " + ");
        }
        print_prec(b, t, 2);
      }
      if (e->num != 0.0) {
        base_buf_puts(b, e->num < 0 ? " - " : " + ");
        base_buf_double(b, fabs(e->num));
      }
      if (prec > 1) base_buf_putc(b, ')');
      return;
    }
    case SYM_MUL: {
      int paren = prec > 2 || (e->num < 0 && prec > 1);
      if (paren) base_buf_putc(b, '(');
      int first = 1;
      if (e->num == -1.0) {
        base_buf_putc(b, '-');
      } else if (e->num != 1.0) {
        base_buf_double(b, e->num);
        first = 0;
      }
      for (uint32_t i = 0; i < e->n; i++) {
        if (!first) base_buf_putc(b, '*');
        first = 0;
        print_prec(b, e->args[i], 3);
      }
      if (paren) base_buf_putc(b, ')');
      return;
    }
    case SYM_POW:
      if (e->args[1]->kind == SYM_NUM) {
        if (prec > 3) base_buf_putc(b, '(');
        print_factor(b, e->args[0], e->args[1]->num);
        if (prec > 3) base_buf_putc(b, ')');
      } else {
        if (prec > 3) base_buf_putc(b, '(');
        print_prec(b, e->args[0], 4);
        base_buf_putc(b, '^');
        print_prec(b, e->args[1], 4);
        if (prec > 3) base_buf_putc(b, ')');
      }
      return;
    case SYM_FUN:
      base_buf_puts(b, sym_fn_table[e->fn].name);
      base_buf_putc(b, '(');
      for (uint32_t i = 0; i < e->n; i++) {
        if (i) base_buf_puts(b, ", ");
        print_prec(b, e->args[i], 0);
      }
      base_buf_putc(b, ')');
      return;
    case SYM_IF:
      base_buf_puts(b, "if(");
      print_prec(b, e->args[0], 0);
      base_buf_puts(b, e->fn == SYM_REL_GE ? " >= 0, " : " > 0, ");
      print_prec(b, e->args[1], 0);
      base_buf_puts(b, ", ");
      print_prec(b, e->args[2], 0);
      base_buf_putc(b, ')');
      return;
  }
}

void sym_print(base_buf* b, const sym_expr* e) { print_prec(b, e, 0); }
