/* sym/tape: straight-line C for a set of outputs, with operation counts.
 *
 * Stages:
 *  1. the DAG is lowered into a tape IR, hash-consed again so that shapes the expression engine
 *     keeps apart become shared: a sum term c*(x*y) refers to the unit product x*y, and a
 *     standalone 2*x*y is the wrapper 2*(x*y) of that same node; x^-2 is 1/(x^2); integer powers
 *     of 4 and more become squares of smaller powers (binary powering). Intermediates are looked
 *     through, so an intermediate and its own expansion become like terms and are collected;
 *  2. aliases (one-term sums and products +-u) are bypassed: +u everywhere, -u where the sign
 *     is free (a sum's coefficient, a product's coefficient, fabs, cos, squares);
 *  3. optionally, pairs of factors (or terms) common to several n-ary products (or sums) are
 *     extracted greedily into new nodes (Re-Pair: most frequent pair first, bucket queue), and
 *     the aliases this leaves are bypassed again;
 *  4. the IR is scheduled (post-order DFS over the outputs, a temporary for every node used
 *     twice or more and every intermediate-variable definition) and each statement is turned
 *     into a small tree of C operators (ctree). References carry a sign, which sums, products
 *     and odd powers absorb; a temporary whose value is negative holds its magnitude when all
 *     its consumers can take the sign. The printer, the op counter and the evaluator all walk
 *     the ctrees, so the counts are exactly the operators in the printed text.
 * Every rewrite is exact in IEEE arithmetic except reassociation (pairs, like terms), which
 * changes results by rounding only.
 *
 * Sign function: printed as `kf_sign(x)` (sym_fn_table's c_name); the emitter must define
 *   static double kf_sign(double x) { return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0); }
 * and it is counted as one function call.
 * Deviations from tape.h: an expression nested more than TAPE_MAX_DEPTH levels inline also gets
 * a temporary, so that no statement is unreadably (or, for the compiler, dangerously) deep; an
 * intermediate that is only +-u gets none.
 */
#include "sym/tape.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum {
  TAPE_MAX_DEPTH = 32,
  PAIR_MAX_ITEMS = 64
};

/* grows arr (of cap elements) to hold need elements; clears ok on failure */
#define VGROW(ok, arr, cap, need)                              \
  do {                                                         \
    if ((need) > (cap) || !(arr)) { /* never NULL: arr + 0 is defined */ \
      uint32_t nc_ = (cap) ? (cap) : 16;                       \
      while (nc_ < (need)) nc_ *= 2;                           \
      void* np_ = realloc((arr), (size_t)nc_ * sizeof *(arr)); \
      if (np_) {                                               \
        (arr) = np_;                                           \
        (cap) = nc_;                                           \
      } else {                                                 \
        (ok) = 0;                                              \
      }                                                        \
    }                                                          \
  } while (0)

/* multiply, then fold the high half down: table indices take the low bits */
static uint64_t mix(uint64_t h, uint64_t v) {
  h = (h ^ v) * 0x9e3779b97f4a7c15ull;
  return h ^ (h >> 31);
}
static uint64_t dbits(double d) {
  uint64_t u;
  memcpy(&u, &d, sizeof u);
  return u;
}
static int is_int(double k) { return k == floor(k); }

/* ================================================================================================
 * tape IR
 * ============================================================================================== */

enum {
  IK_LEAF,
  IK_NUM,
  IK_ADD,
  IK_MUL,
  IK_POWK,
  IK_POW,
  IK_FUN,
  IK_IF
};
enum {
  IF_INTERM = 1,
  IF_PAIRABLE = 2
};

/* ADD: num + sum cf[i]*arg[i]; MUL: num * prod arg[i]^cf[i] with cf[i] = +-1;
 * POWK: arg[0]^num (num a number); POW: arg[0]^arg[1]; FUN: aux(arg...); IF: arg[0] aux 0 ? ...
 * LEAF: sym; NUM: num */
typedef struct {
  uint8_t kind, aux, flags;
  uint32_t n, off;
  double num;
  const sym_expr* sym;
  const sym_expr* src; /* the first DAG node lowered to it, for sym_tape_print_c_notes */
} irnode;

typedef struct {
  int ok;
  irnode* nd;
  uint32_t nn, nd_cap;
  int32_t* arg;
  double* cf;
  uint32_t na, arg_cap, cf_cap;
  uint32_t* ht; /* hash-cons table: node index + 1, 0 empty */
  uint32_t ht_cap, ht_n;
  int32_t* of_id; /* DAG node id -> IR node, -1 not lowered yet */
  uint32_t nid;
  int32_t *ta, *fa; /* lowering scratch: a sum's terms, a product's factors */
  double *tc, *fx;
  uint32_t ta_cap, tc_cap, fa_cap, fx_cap;
} ir;

static uint64_t ir_hash(int kind, int aux, double num, const sym_expr* sym, uint32_t n,
                        const int32_t* args, const double* cf) {
  uint64_t h = mix((uint64_t)kind * 131 + (uint64_t)aux, dbits(num));
  h = mix(h, (uint64_t)(uintptr_t)sym);
  h = mix(h, n);
  for (uint32_t i = 0; i < n; i++) {
    h = mix(h, (uint64_t)(uint32_t)args[i]);
    if (cf) h = mix(h, dbits(cf[i]));
  }
  return h;
}

static uint64_t ir_node_hash(const ir* g, uint32_t i) {
  const irnode* d = &g->nd[i];
  return ir_hash(d->kind, d->aux, d->num, d->sym, d->n, g->arg + d->off, g->cf + d->off);
}

static int ir_equal(const ir* g, uint32_t i, int kind, int aux, double num, const sym_expr* sym,
                    uint32_t n, const int32_t* args, const double* cf) {
  const irnode* d = &g->nd[i];
  if (d->kind != kind || d->aux != aux || d->n != n || d->sym != sym) return 0;
  if (dbits(d->num) != dbits(num)) return 0;
  for (uint32_t k = 0; k < n; k++) {
    if (g->arg[d->off + k] != args[k]) return 0;
    if (dbits(g->cf[d->off + k]) != dbits(cf[k])) return 0;
  }
  return 1;
}

static void ht_grow(ir* g) {
  uint32_t cap = g->ht_cap ? 2 * g->ht_cap : 1024;
  uint32_t* t = calloc(cap, sizeof *t);
  if (!t) {
    g->ok = 0;
    return;
  }
  for (uint32_t i = 0; i < g->ht_cap; i++) {
    if (!g->ht[i]) continue;
    uint32_t h = (uint32_t)ir_node_hash(g, g->ht[i] - 1) & (cap - 1);
    while (t[h]) h = (h + 1) & (cap - 1);
    t[h] = g->ht[i];
  }
  free(g->ht);
  g->ht = t;
  g->ht_cap = cap;
}

/* appends a node without interning (used by the pairwise pass) */
static int32_t ir_append(ir* g, int kind, int aux, double num, const sym_expr* sym, uint32_t n,
                         const int32_t* args, const double* cf) {
  VGROW(g->ok, g->nd, g->nd_cap, g->nn + 1);
  VGROW(g->ok, g->arg, g->arg_cap, g->na + n);
  VGROW(g->ok, g->cf, g->cf_cap, g->na + n);
  if (!g->ok) return 0;
  irnode* d = &g->nd[g->nn];
  memset(d, 0, sizeof *d);
  d->kind = (uint8_t)kind;
  d->aux = (uint8_t)aux;
  d->num = num;
  d->sym = sym;
  d->n = n;
  d->off = g->na;
  for (uint32_t k = 0; k < n; k++) {
    g->arg[g->na + k] = args[k];
    g->cf[g->na + k] = cf ? cf[k] : 0.0;
  }
  g->na += n;
  return (int32_t)g->nn++;
}

/* finds or creates a node; cf NULL means all zero */
static int32_t ir_make(ir* g, int kind, int aux, double num, const sym_expr* sym, uint32_t n,
                       const int32_t* args, const double* cf) {
  double zeros[4] = {0, 0, 0, 0};
  if (!cf) cf = zeros; /* only FUN/IF/POW/POWK pass NULL, with n <= 3 */
  if (!g->ok) return 0;
  if (2 * (g->ht_n + 1) > g->ht_cap) ht_grow(g);
  if (!g->ok) return 0;
  uint32_t h = (uint32_t)ir_hash(kind, aux, num, sym, n, args, cf) & (g->ht_cap - 1);
  while (g->ht[h]) {
    if (ir_equal(g, g->ht[h] - 1, kind, aux, num, sym, n, args, cf)) return (int32_t)g->ht[h] - 1;
    h = (h + 1) & (g->ht_cap - 1);
  }
  int32_t r = ir_append(g, kind, aux, num, sym, n, args, cf);
  if (!g->ok) return 0;
  g->ht[h] = (uint32_t)r + 1;
  g->ht_n++;
  return r;
}

/* a product; a unit product of one plain item is that item */
static int32_t ir_mul(ir* g, double coef, uint32_t n, const int32_t* args, const double* ex) {
  if (coef == 1.0 && n == 1 && ex[0] == 1.0) return args[0];
  return ir_make(g, IK_MUL, 0, coef, NULL, n, args, ex);
}

/* b^k for k > 0 (or a negative k printed with pow); integer k >= 4 by squaring */
static int32_t ir_powk(ir* g, int32_t b, double k) {
  if (k == 1.0) return b;
  if (is_int(k) && k >= 4 && k <= 64) {
    int32_t q = ir_powk(g, b, floor(k / 2));
    int32_t sq = ir_make(g, IK_POWK, 0, 2.0, NULL, 1, &q, NULL);
    if (fmod(k, 2.0) == 0.0) return sq;
    int32_t a[2] = {sq, b};
    double e[2] = {1.0, 1.0};
    return ir_mul(g, 1.0, 2, a, e);
  }
  return ir_make(g, IK_POWK, 0, k, NULL, 1, &b, NULL);
}

/* b^k as a product item (node, exponent +-1): a negative integer or -1/2 goes to the
 * denominator, every other negative exponent stays a pow() in the numerator */
static int32_t ir_pow_item(ir* g, int32_t b, double k, double* ex) {
  if (k < 0 && ((is_int(k) && k >= -64) || k == -0.5)) {
    *ex = -1.0;
    return ir_powk(g, b, -k);
  }
  *ex = 1.0;
  return ir_powk(g, b, k);
}

static int32_t of(const ir* g, const sym_expr* e) { return g->of_id[e->id]; }

static int is_numpow(const sym_expr* f) {
  return f->kind == SYM_POW && f->args[1]->kind == SYM_NUM;
}

/* ---- like terms: an intermediate and its expanded definition meet only in the IR ---- */
typedef struct {
  int32_t a;
  uint32_t pos;
} apos;

static int cmp_apos(const void* x, const void* y) {
  const apos *p = x, *q = y;
  if (p->a != q->a) return p->a < q->a ? -1 : 1;
  return p->pos < q->pos ? -1 : p->pos > q->pos;
}

/* collects repeated children (coefficients, or exponents, add up) in first-occurrence order and
 * drops the ones that cancel; returns the new count, or UINT32_MAX when out of memory */
static uint32_t merge_items(int32_t* a, double* c, uint32_t n) {
  int dup = n > 32;
  for (uint32_t i = 0; i < n && !dup; i++)
    for (uint32_t j = i + 1; j < n && !dup; j++) dup = a[i] == a[j];
  if (!dup) return n;
  apos* t = malloc(n * sizeof *t);
  uint8_t* gone = calloc(n, 1);
  if (!t || !gone) {
    free(t);
    free(gone);
    return UINT32_MAX;
  }
  for (uint32_t i = 0; i < n; i++) t[i] = (apos){a[i], i};
  qsort(t, n, sizeof *t, cmp_apos);
  for (uint32_t i = 0; i < n;) {
    uint32_t j = i + 1, first = t[i].pos;
    while (j < n && t[j].a == t[i].a) {
      c[first] += c[t[j].pos];
      gone[t[j].pos] = 1;
      j++;
    }
    if (c[first] == 0.0) gone[first] = 1;
    i = j;
  }
  uint32_t w = 0;
  for (uint32_t i = 0; i < n; i++)
    if (!gone[i]) {
      a[w] = a[i];
      c[w++] = c[i];
    }
  free(t);
  free(gone);
  return w;
}

/* the coefficient-free product of a MUL node's factors */
static int32_t lower_unit(ir* g, const sym_expr* e, int32_t* a, double* x) {
  for (uint32_t i = 0; i < e->n; i++) {
    const sym_expr* f = e->args[i];
    if (is_numpow(f)) {
      a[i] = ir_pow_item(g, of(g, f->args[0]), f->args[1]->num, &x[i]);
    } else {
      a[i] = of(g, f);
      x[i] = 1.0;
    }
  }
  uint32_t n = merge_items(a, x, e->n);
  if (n == UINT32_MAX) {
    g->ok = 0;
    return 0;
  }
  for (uint32_t i = 0; i < n && g->ok; i++)
    if (x[i] != 1.0 && x[i] != -1.0) a[i] = ir_pow_item(g, a[i], x[i], &x[i]);
  if (n == 0) return ir_make(g, IK_NUM, 0, 1.0, NULL, 0, NULL, NULL);
  return ir_mul(g, 1.0, n, a, x);
}

/* lowers one DAG node whose children are all lowered */
static int32_t lower_node(ir* g, const sym_expr* e) {
  uint32_t n = e->n > 3 ? e->n : 3;
  VGROW(g->ok, g->fa, g->fa_cap, n);
  VGROW(g->ok, g->fx, g->fx_cap, n);
  if (!g->ok) return 0;
  int32_t* a = g->fa;
  double* x = g->fx;
  switch (e->kind) {
    case SYM_NUM: return ir_make(g, IK_NUM, 0, e->num, NULL, 0, NULL, NULL);
    case SYM_SYMBOL:
      if (e->fn == SYM_INTERM && e->def) {
        int32_t r = of(g, e->def);
        if (g->ok && g->nd[r].kind != IK_LEAF && g->nd[r].kind != IK_NUM)
          g->nd[r].flags |= IF_INTERM;
        return r;
      }
      return ir_make(g, IK_LEAF, 0, 0.0, e, 0, NULL, NULL);
    case SYM_ADD: {
      VGROW(g->ok, g->ta, g->ta_cap, e->n);
      VGROW(g->ok, g->tc, g->tc_cap, e->n);
      int32_t* ta = g->ta;
      double* tc = g->tc;
      int32_t r = 0;
      for (uint32_t i = 0; g->ok && i < e->n; i++) {
        const sym_expr* t = e->args[i];
        if (t->kind == SYM_MUL) {
          VGROW(g->ok, g->fa, g->fa_cap, t->n);
          VGROW(g->ok, g->fx, g->fx_cap, t->n);
          if (!g->ok) break;
          tc[i] = t->num;
          ta[i] = lower_unit(g, t, g->fa, g->fx);
        } else {
          tc[i] = 1.0;
          ta[i] = of(g, t);
        }
      }
      double cst = e->num;
      uint32_t n = 0;
      for (uint32_t i = 0; g->ok && i < e->n; i++) {
        if (g->nd[ta[i]].kind == IK_NUM) {
          cst += tc[i] * g->nd[ta[i]].num; /* a product that cancelled to a number */
        } else {
          ta[n] = ta[i];
          tc[n++] = tc[i];
        }
      }
      if (g->ok) n = merge_items(ta, tc, n);
      if (n == UINT32_MAX) g->ok = 0;
      if (g->ok) {
        if (n == 0)
          r = ir_make(g, IK_NUM, 0, cst, NULL, 0, NULL, NULL);
        else if (cst == 0.0 && n == 1 && tc[0] == 1.0)
          r = ta[0];
        else
          r = ir_make(g, IK_ADD, 0, cst, NULL, n, ta, tc);
      }
      return r;
    }
    case SYM_MUL: {
      int32_t u = lower_unit(g, e, a, x);
      if (e->num == 1.0) return u;
      if (g->ok && g->nd[u].kind == IK_NUM)
        return ir_make(g, IK_NUM, 0, e->num * g->nd[u].num, NULL, 0, NULL, NULL);
      double one = 1.0;
      return ir_make(g, IK_MUL, 0, e->num, NULL, 1, &u, &one);
    }
    case SYM_POW:
      if (is_numpow(e)) {
        double ex;
        int32_t p = ir_pow_item(g, of(g, e->args[0]), e->args[1]->num, &ex);
        return ex > 0 ? p : ir_mul(g, 1.0, 1, &p, &ex);
      }
      a[0] = of(g, e->args[0]);
      a[1] = of(g, e->args[1]);
      return ir_make(g, IK_POW, 0, 0.0, NULL, 2, a, NULL);
    case SYM_FUN:
    case SYM_IF:
      for (uint32_t i = 0; i < e->n; i++) a[i] = of(g, e->args[i]);
      return ir_make(g, e->kind == SYM_FUN ? IK_FUN : IK_IF, e->fn, 0.0, NULL, e->n, a, NULL);
  }
  return ir_make(g, IK_NUM, 0, NAN, NULL, 0, NULL, NULL);
}

typedef struct {
  const sym_expr* e;
  int state;
} lstack;

/* post-order DFS over the outputs (iterative: DAGs can be deep) */
static void lower_all(ir* g, int nout, sym_expr* const* outs, int32_t* out_ir) {
  lstack* st = NULL;
  uint32_t sp = 0, cap = 0;
  for (int o = 0; o < nout && g->ok; o++) {
    VGROW(g->ok, st, cap, 1);
    st[sp++] = (lstack){outs[o], 0};
    while (sp && g->ok) {
      const sym_expr* e = st[sp - 1].e;
      if (g->of_id[e->id] >= 0) {
        sp--;
        continue;
      }
      if (st[sp - 1].state == 0) {
        st[sp - 1].state = 1;
        /* children in reverse so that they are lowered in order */
        const sym_expr* kids[3];
        uint32_t nk = 0;
        if (e->kind == SYM_SYMBOL) {
          if (e->fn == SYM_INTERM && e->def) kids[nk++] = e->def;
          for (uint32_t k = nk; k-- > 0;) {
            VGROW(g->ok, st, cap, sp + 1);
            if (g->ok) st[sp++] = (lstack){kids[k], 0};
          }
          continue;
        }
        if (e->kind == SYM_NUM) continue;
        for (uint32_t i = e->n; i-- > 0 && g->ok;) {
          const sym_expr* t = e->args[i];
          int flat = (e->kind == SYM_ADD && t->kind == SYM_MUL) || e->kind == SYM_MUL;
          if (e->kind == SYM_MUL) {
            VGROW(g->ok, st, cap, sp + 1);
            if (g->ok) st[sp++] = (lstack){is_numpow(t) ? t->args[0] : t, 0};
          } else if (flat) {
            for (uint32_t k = t->n; k-- > 0;) {
              const sym_expr* f = t->args[k];
              VGROW(g->ok, st, cap, sp + 1);
              if (g->ok) st[sp++] = (lstack){is_numpow(f) ? f->args[0] : f, 0};
            }
          } else if (e->kind == SYM_POW && i == 1 && is_numpow(e)) {
            continue;
          } else {
            VGROW(g->ok, st, cap, sp + 1);
            if (g->ok) st[sp++] = (lstack){t, 0};
          }
        }
        continue;
      }
      sp--;
      int32_t r = lower_node(g, e);
      if (g->ok) g->of_id[e->id] = r;
      if (g->ok && !g->nd[r].src) g->nd[r].src = e;
    }
    if (g->ok) out_ir[o] = of(g, outs[o]);
  }
  free(st);
}

/* children of an IR node, with multiplicity (x^2 and x^3 print x two or three times) */
static uint32_t ir_nkids(const ir* g, uint32_t i) {
  uint8_t k = g->nd[i].kind;
  return (k == IK_LEAF || k == IK_NUM) ? 0 : g->nd[i].n;
}
static uint32_t ir_mult(const ir* g, uint32_t i) {
  const irnode* d = &g->nd[i];
  return (d->kind == IK_POWK && (d->num == 2.0 || d->num == 3.0)) ? (uint32_t)d->num : 1;
}

typedef struct {
  uint32_t node, next;
} dstack;

/* post-order DFS from the outputs: order, per-output end positions, use counts */
static void ir_dfs(ir* g, int nout, const int32_t* out_ir, uint32_t* order, uint32_t* norder,
                   uint32_t* out_pos, uint32_t* uses) {
  uint8_t* seen = calloc(g->nn ? g->nn : 1, 1);
  dstack* st = NULL;
  uint32_t sp = 0, cap = 0, n = 0;
  if (!seen) g->ok = 0;
  for (int o = 0; o < nout && g->ok; o++) {
    uint32_t r = (uint32_t)out_ir[o];
    if (uses) uses[r]++;
    if (!seen[r]) {
      seen[r] = 1;
      VGROW(g->ok, st, cap, 1);
      if (g->ok) st[sp++] = (dstack){r, 0};
    }
    while (sp && g->ok) {
      dstack* t = &st[sp - 1];
      if (t->next < ir_nkids(g, t->node)) {
        uint32_t c = (uint32_t)g->arg[g->nd[t->node].off + t->next++];
        if (uses) uses[c] += ir_mult(g, t->node);
        if (!seen[c]) {
          seen[c] = 1;
          VGROW(g->ok, st, cap, sp + 1);
          if (g->ok) st[sp++] = (dstack){c, 0};
        }
      } else {
        order[n++] = t->node;
        sp--;
      }
    }
    if (out_pos) out_pos[o] = n;
  }
  *norder = n;
  free(seen);
  free(st);
}

/* ---- aliases: a node +-u (a one-term sum or product) is bypassed where the sign is free ---- */

/* u when x is +-u, with the sign in *sign; -1 otherwise */
static int32_t alias_of(const ir* g, int32_t x, double* sign) {
  const irnode* d = &g->nd[x];
  if (d->n != 1) return -1;
  if (d->kind == IK_MUL && (d->num == 1.0 || d->num == -1.0) && g->cf[d->off] == 1.0) {
    *sign = d->num;
    return g->arg[d->off];
  }
  if (d->kind == IK_ADD && d->num == 0.0 && (g->cf[d->off] == 1.0 || g->cf[d->off] == -1.0)) {
    *sign = g->cf[d->off];
    return g->arg[d->off];
  }
  return -1;
}

/* follows alias chains; *sign gets the product of the signs */
static int32_t alias_resolve(const ir* g, int32_t x, double* sign) {
  double s;
  int32_t u;
  *sign = 1.0;
  while ((u = alias_of(g, x, &s)) >= 0) {
    x = u;
    *sign *= s;
  }
  return x;
}

/* every consumer takes +u for an alias of u; sums flip the term's coefficient, products their
 * own coefficient, fabs, cos and squares drop the sign of -u. Every node keeps its value (the
 * aliases themselves are left as they are, so chains resolve the same way) */
static void alias_bypass(ir* g, int nout, int32_t* out_ir) {
  uint32_t* order = malloc((g->nn ? g->nn : 1) * sizeof *order);
  uint32_t norder = 0;
  double sg, u;
  if (!order) {
    g->ok = 0;
    return;
  }
  ir_dfs(g, nout, out_ir, order, &norder, NULL, NULL);
  for (uint32_t k = 0; k < norder && g->ok; k++) {
    int32_t m = (int32_t)order[k];
    irnode* d = &g->nd[m];
    if (alias_of(g, m, &u) >= 0) continue;
    int32_t* a = g->arg + d->off;
    double* c = g->cf + d->off;
    int even = (d->kind == IK_FUN && (d->aux == SYM_ABS || d->aux == SYM_COS)) ||
               (d->kind == IK_POWK && d->num == 2.0);
    int changed = 0;
    for (uint32_t i = 0; i < ir_nkids(g, (uint32_t)m); i++) {
      int32_t r = alias_resolve(g, a[i], &sg);
      if (r == a[i]) continue;
      if (sg > 0 || even) {
        a[i] = r;
      } else if (d->kind == IK_ADD) {
        a[i] = r;
        c[i] = -c[i];
      } else if (d->kind == IK_MUL) {
        a[i] = r;
        d->num = -d->num;
      } else {
        continue;
      }
      changed = 1;
    }
    if (changed && d->kind == IK_ADD) {
      uint32_t n = merge_items(a, c, d->n);
      if (n == UINT32_MAX) {
        g->ok = 0;
        break;
      }
      d->n = n;
      if (n == 0) d->kind = IK_NUM; /* value: the constant */
    }
  }
  for (int i = 0; i < nout; i++) {
    int32_t r = alias_resolve(g, out_ir[i], &sg);
    if (sg > 0) out_ir[i] = r;
  }
  free(order);
}

/* ================================================================================================
 * pairwise CSE: pairs of factors (terms) shared by several products (sums)
 * ============================================================================================== */

/* a pair, normalised: x < y; for sums the coefficient of x is positive (the occurrence carries
 * the sign), for products both items are on the same side of the fraction bar */
typedef struct {
  int32_t x, y;
  double cx, cy;
  uint8_t kind;
} pkey;

typedef struct {
  pkey k;
  int32_t count;
  int32_t occ;        /* head of the occurrence list, -1 none */
  int32_t prev, next; /* in the bucket of its count, when that is 2 or more */
  int32_t bucket;     /* count it is linked under, 0 when not linked */
} pent;

typedef struct {
  int32_t node, next;
} pocc;

typedef struct {
  ir* g;
  pent* e;
  uint32_t ne, e_cap;
  uint32_t* ht;
  uint32_t ht_cap;
  pocc* o;
  uint32_t no, o_cap;
  int32_t* head; /* bucket queue: entries by count, most recently changed first */
  uint32_t head_cap, maxc;
  uint32_t* stamp;
  uint32_t stamp_cap, cur;
  uint8_t* elig; /* per item slot (parallel to ir.arg): the item occurs in two nodes or more */
  uint32_t elig_cap;
  long extracted;
} pcse;

static uint64_t pkey_hash(const pkey* k) {
  uint64_t h = mix(k->kind, (uint64_t)(uint32_t)k->x);
  h = mix(h, (uint64_t)(uint32_t)k->y);
  h = mix(h, dbits(k->cx));
  return mix(h, dbits(k->cy));
}
static int pkey_eq(const pkey* a, const pkey* b) {
  return a->kind == b->kind && a->x == b->x && a->y == b->y && dbits(a->cx) == dbits(b->cx) &&
         dbits(a->cy) == dbits(b->cy);
}

/* pairs of eligible items only: an item found in one node cannot be part of a repeated pair */
static int pair_ok(const pcse* p, uint32_t node, uint32_t i, uint32_t j) {
  const ir* g = p->g;
  const irnode* d = &g->nd[node];
  if (!p->elig[d->off + i] || !p->elig[d->off + j]) return 0;
  if (g->arg[d->off + i] == g->arg[d->off + j]) return 0;
  return d->kind == IK_ADD || g->cf[d->off + i] == g->cf[d->off + j];
}

static pkey pair_key(const ir* g, uint32_t node, uint32_t i, uint32_t j, double* sign) {
  const irnode* d = &g->nd[node];
  int32_t a = g->arg[d->off + i], b = g->arg[d->off + j];
  double ca = g->cf[d->off + i], cb = g->cf[d->off + j];
  if (a > b) {
    int32_t t = a;
    a = b;
    b = t;
    double c = ca;
    ca = cb;
    cb = c;
  }
  pkey k;
  memset(&k, 0, sizeof k);
  k.kind = d->kind;
  k.x = a;
  k.y = b;
  if (d->kind == IK_ADD) {
    double s = ca > 0 ? 1.0 : -1.0;
    k.cx = ca * s;
    k.cy = cb * s;
    *sign = s;
  } else {
    k.cx = k.cy = 1.0;
    *sign = ca;
  }
  return k;
}

/* moves entry id to the bucket of count c (Re-Pair's bucket queue: O(1) per change) */
static void set_count(pcse* p, int32_t id, int32_t c) {
  pent* e = &p->e[id];
  if (e->bucket) {
    if (e->prev >= 0)
      p->e[e->prev].next = e->next;
    else
      p->head[e->bucket] = e->next;
    if (e->next >= 0) p->e[e->next].prev = e->prev;
    e->bucket = 0;
  }
  e->count = c;
  if (c < 2) return;
  if ((uint32_t)c >= p->head_cap) {
    uint32_t old = p->head_cap;
    int ok = 1;
    VGROW(ok, p->head, p->head_cap, (uint32_t)c + 1);
    if (!ok) {
      p->g->ok = 0;
      return;
    }
    for (uint32_t i = old; i < p->head_cap; i++) p->head[i] = -1;
    e = &p->e[id];
  }
  e->bucket = c;
  e->prev = -1;
  e->next = p->head[c];
  if (e->next >= 0) p->e[e->next].prev = id;
  p->head[c] = id;
  if ((uint32_t)c > p->maxc) p->maxc = (uint32_t)c;
}

/* the entry of the highest count (2 or more), unlinked; -1 when none is left */
static int32_t pop_max(pcse* p) {
  while (p->maxc >= 2 && p->head[p->maxc] < 0) p->maxc--;
  if (p->maxc < 2) return -1;
  int32_t id = p->head[p->maxc];
  set_count(p, id, 0);
  p->e[id].count = (int32_t)p->maxc;
  return id;
}

/* entry of a key; created (count 0) when create is set, -1 when absent */
static int32_t pent_find(pcse* p, const pkey* k, int create) {
  if (create && 2 * (p->ne + 1) > p->ht_cap) {
    uint32_t cap = p->ht_cap ? 2 * p->ht_cap : 4096;
    uint32_t* t = calloc(cap, sizeof *t);
    if (!t) {
      p->g->ok = 0;
      return -1;
    }
    for (uint32_t i = 0; i < p->ht_cap; i++) {
      if (!p->ht[i]) continue;
      uint32_t h = (uint32_t)pkey_hash(&p->e[p->ht[i] - 1].k) & (cap - 1);
      while (t[h]) h = (h + 1) & (cap - 1);
      t[h] = p->ht[i];
    }
    free(p->ht);
    p->ht = t;
    p->ht_cap = cap;
  }
  if (!p->ht_cap) return -1;
  uint32_t h = (uint32_t)pkey_hash(k) & (p->ht_cap - 1);
  while (p->ht[h]) {
    if (pkey_eq(&p->e[p->ht[h] - 1].k, k)) return (int32_t)p->ht[h] - 1;
    h = (h + 1) & (p->ht_cap - 1);
  }
  if (!create) return -1;
  int ok = 1;
  VGROW(ok, p->e, p->e_cap, p->ne + 1);
  if (!ok) {
    p->g->ok = 0;
    return -1;
  }
  p->e[p->ne] = (pent){*k, 0, -1, -1, -1, 0};
  p->ht[h] = ++p->ne;
  return (int32_t)p->ne - 1;
}

static void pair_inc(pcse* p, uint32_t node, uint32_t i, uint32_t j) {
  double s;
  pkey k = pair_key(p->g, node, i, j, &s);
  int32_t id = pent_find(p, &k, 1);
  if (id < 0) return;
  int ok = 1;
  VGROW(ok, p->o, p->o_cap, p->no + 1);
  if (!ok) {
    p->g->ok = 0;
    return;
  }
  p->o[p->no] = (pocc){(int32_t)node, p->e[id].occ};
  p->e[id].occ = (int32_t)p->no++;
  set_count(p, id, p->e[id].count + 1);
}

static void pair_dec(pcse* p, uint32_t node, uint32_t i, uint32_t j) {
  double s;
  pkey k = pair_key(p->g, node, i, j, &s);
  int32_t id = pent_find(p, &k, 0);
  if (id < 0) return;
  set_count(p, id, p->e[id].count - 1);
}

typedef struct {
  uint32_t node, i, j;
  double s;
} pvalid;

/* positions of the pair k in node, with the occurrence's sign; 0 if not there */
static int pair_find(const ir* g, uint32_t node, const pkey* k, uint32_t* pi, uint32_t* pj,
                     double* s) {
  const irnode* d = &g->nd[node];
  const int32_t* a = g->arg + d->off;
  const double* c = g->cf + d->off;
  for (uint32_t i = 0; i < d->n; i++) {
    if (a[i] != k->x) continue;
    for (uint32_t j = 0; j < d->n; j++) {
      if (a[j] != k->y) continue;
      if (d->kind == IK_ADD) {
        double sg = c[i] > 0 ? 1.0 : -1.0;
        if (c[i] != sg * k->cx || c[j] != sg * k->cy) continue;
        *s = sg;
      } else {
        if (c[i] != c[j]) continue;
        *s = c[i];
      }
      *pi = i;
      *pj = j;
      return 1;
    }
  }
  return 0;
}

/* node's items i and j become one item (t, s) */
static void pair_replace(pcse* p, uint32_t node, uint32_t i, uint32_t j, double s, int32_t t) {
  ir* g = p->g;
  uint32_t n = g->nd[node].n, off = g->nd[node].off;
  for (uint32_t q = 0; q < n; q++) {
    if (q == i || q == j) continue;
    if (pair_ok(p, node, i, q)) pair_dec(p, node, i, q);
    if (pair_ok(p, node, j, q)) pair_dec(p, node, j, q);
  }
  pair_dec(p, node, i, j);
  uint32_t lo = i < j ? i : j, hi = i < j ? j : i;
  g->arg[off + lo] = t;
  g->cf[off + lo] = s;
  p->elig[off + lo] = 1;
  for (uint32_t q = hi; q + 1 < n; q++) {
    g->arg[off + q] = g->arg[off + q + 1];
    g->cf[off + q] = g->cf[off + q + 1];
    p->elig[off + q] = p->elig[off + q + 1];
  }
  g->nd[node].n = --n;
  for (uint32_t q = 0; q < n && g->ok; q++)
    if (q != lo && pair_ok(p, node, lo, q)) pair_inc(p, node, lo, q);
}

static int cmp_pvalid(const void* a, const void* b) {
  uint32_t x = ((const pvalid*)a)->node, y = ((const pvalid*)b)->node;
  return x < y ? -1 : x > y;
}

/* marks the item slots of pairable nodes whose item (node, |coefficient| for sums) occurs in two
 * nodes or more */
static void mark_eligible(pcse* p) {
  ir* g = p->g;
  uint32_t nitems = 0;
  for (uint32_t v = 0; v < g->nn; v++)
    if (g->nd[v].flags & IF_PAIRABLE) nitems += g->nd[v].n;
  uint32_t cap = 64;
  while (cap < 2 * nitems) cap *= 2;
  uint64_t* key = calloc(cap, sizeof *key); /* (arg + 1) << 32 | kind; 0 empty */
  double* kc = calloc(cap, sizeof *kc);
  uint32_t* cnt = calloc(cap, sizeof *cnt);
  int ok = key && kc && cnt;
  VGROW(ok, p->elig, p->elig_cap, g->na);
  if (!ok) {
    g->ok = 0;
    free(key);
    free(kc);
    free(cnt);
    return;
  }
  if (p->elig_cap) memset(p->elig, 0, p->elig_cap);
  for (int pass = 0; pass < 2; pass++)
    for (uint32_t v = 0; v < g->nn; v++) {
      const irnode* d = &g->nd[v];
      if (!(d->flags & IF_PAIRABLE)) continue;
      for (uint32_t i = 0; i < d->n; i++) {
        double c = d->kind == IK_ADD ? fabs(g->cf[d->off + i]) : 0.0;
        uint64_t k = ((uint64_t)(uint32_t)g->arg[d->off + i] + 1) << 32 | d->kind;
        uint32_t h = (uint32_t)mix(k, dbits(c)) & (cap - 1);
        while (key[h] && !(key[h] == k && dbits(kc[h]) == dbits(c))) h = (h + 1) & (cap - 1);
        if (pass == 0) {
          key[h] = k;
          kc[h] = c;
          cnt[h]++;
        } else {
          p->elig[d->off + i] = cnt[h] >= 2;
        }
      }
    }
  free(key);
  free(kc);
  free(cnt);
}

static void pair_cse(ir* g, int nout, const int32_t* out_ir) {
  pcse p;
  memset(&p, 0, sizeof p);
  p.g = g;
  uint32_t* order = malloc((g->nn ? g->nn : 1) * sizeof *order);
  uint32_t norder = 0;
  pvalid* val = NULL;
  uint32_t val_cap = 0;
  if (!order) {
    g->ok = 0;
    return;
  }
  ir_dfs(g, nout, out_ir, order, &norder, NULL, NULL);
  /* live sums and products of a bounded size take part, in index order */
  for (uint32_t k = 0; k < norder; k++) {
    irnode* d = &g->nd[order[k]];
    if ((d->kind == IK_ADD || d->kind == IK_MUL) && d->n >= 2 && d->n <= PAIR_MAX_ITEMS)
      d->flags |= IF_PAIRABLE;
  }
  free(order);
  mark_eligible(&p);
  uint32_t nn0 = g->nn;
  for (uint32_t v = 0; v < nn0 && g->ok; v++) {
    if (!(g->nd[v].flags & IF_PAIRABLE)) continue;
    for (uint32_t i = 0; i < g->nd[v].n; i++)
      for (uint32_t j = i + 1; j < g->nd[v].n; j++)
        if (pair_ok(&p, v, i, j)) pair_inc(&p, v, i, j);
  }
  for (;;) {
    int32_t id = g->ok ? pop_max(&p) : -1;
    if (id < 0) break;
    pkey k = p.e[id].k;
    /* the occurrences that still hold the pair, in node order */
    int ok = 1;
    if (g->nn > p.stamp_cap) {
      uint32_t old = p.stamp_cap;
      VGROW(ok, p.stamp, p.stamp_cap, g->nn);
      if (ok) memset(p.stamp + old, 0, (p.stamp_cap - old) * sizeof *p.stamp);
    }
    if (!ok) {
      g->ok = 0;
      break;
    }
    p.cur++;
    uint32_t nv = 0;
    for (int32_t o = p.e[id].occ; o >= 0; o = p.o[o].next) {
      uint32_t node = (uint32_t)p.o[o].node;
      if (p.stamp[node] == p.cur) continue;
      p.stamp[node] = p.cur;
      pvalid v;
      v.node = node;
      if (!pair_find(g, node, &k, &v.i, &v.j, &v.s)) continue;
      VGROW(ok, val, val_cap, nv + 1);
      if (!ok) break;
      val[nv++] = v;
    }
    if (!ok) {
      g->ok = 0;
      break;
    }
    if (nv < 2) {
      set_count(&p, id, (int32_t)nv);
      continue;
    }
    qsort(val, nv, sizeof *val, cmp_pvalid);
    /* an occurrence that is exactly the pair becomes the shared node */
    int32_t t = -1;
    for (uint32_t q = 0; q < nv && t < 0; q++) {
      const irnode* d = &g->nd[val[q].node];
      double unit = d->kind == IK_ADD ? 0.0 : 1.0;
      if (d->n == 2 && d->num == unit && val[q].s == 1.0) t = (int32_t)val[q].node;
    }
    int fresh = t < 0;
    if (fresh) {
      int32_t a[2] = {k.x, k.y};
      double c[2] = {k.cx, k.cy};
      t = ir_append(g, k.kind, 0, k.kind == IK_ADD ? 0.0 : 1.0, NULL, 2, a, c);
      VGROW(g->ok, p.elig, p.elig_cap, g->na);
      if (!g->ok) break;
      g->nd[t].flags |= IF_PAIRABLE;
      p.elig[g->na - 2] = p.elig[g->na - 1] = 1;
    }
    for (uint32_t q = 0; q < nv && g->ok; q++)
      if ((int32_t)val[q].node != t) pair_replace(&p, val[q].node, val[q].i, val[q].j, val[q].s, t);
    if (fresh && g->ok) pair_inc(&p, (uint32_t)t, 0, 1);
    p.extracted++;
  }
  free(val);
  free(p.e);
  free(p.ht);
  free(p.o);
  free(p.head);
  free(p.stamp);
  free(p.elig);
}

/* ================================================================================================
 * ctree: the C operators of each statement, shared by printer, counter and evaluator
 * ============================================================================================== */

enum {
  CT_LIT,
  CT_SYM,
  CT_TEMP,
  CT_NEG,
  CT_ADD,
  CT_MUL,
  CT_CALL,
  CT_COND
};
enum {
  FN_POW = SYM_NFNS
}; /* CALL aux: a sym_fn, or pow */
enum {
  COND_FLIP = 2
}; /* COND aux: relation, | COND_FLIP when the condition is negated */

typedef struct {
  uint8_t type, aux;
  uint32_t n, kid; /* chains, calls, cond: kids[kid..kid+n-1]; TEMP: kid is the temp number */
  double lit;
  const sym_expr* sym;
} ctnode;

typedef struct {
  int32_t out; /* output index, -1 for a temporary */
  uint32_t root;
  const sym_expr* src; /* a temporary: the DAG node it computes, if one does */
} stmt;

struct sym_tape {
  sym_ctx* ctx;
  int nout, ntemps;
  stmt* st;
  uint32_t nst;
  ctnode* ct;
  uint32_t nct, ct_cap;
  uint32_t* kid;
  char* kop; /* chains: '+' '-' '*' '/' before each operand but the first */
  uint32_t nk, kid_cap, kop_cap;
  sym_opcount count;
};

typedef struct {
  sym_tape* t;
  const ir* g;
  const int32_t* temp; /* IR node -> temporary number, -1 inline */
  const int8_t* pol;   /* a temporary holds pol * value (-1: its consumers take the sign) */
  int ok;
} ctb;

/* operands of one node under construction; short lists stay in the struct */
typedef struct {
  uint32_t* a;
  char* op;
  uint32_t n, cap;
  uint32_t ia[8];
  char iop[8];
} kvec;

static void kv_push(ctb* b, kvec* v, uint32_t x, char op) {
  if (!v->cap) {
    v->a = v->ia;
    v->op = v->iop;
    v->cap = 8;
  }
  if (v->n == v->cap) {
    uint32_t cap = 2 * v->cap;
    uint32_t* a = malloc(cap * sizeof *a);
    char* o = malloc(cap);
    if (!a || !o) {
      free(a);
      free(o);
      b->ok = 0;
      return;
    }
    memcpy(a, v->a, v->n * sizeof *a);
    memcpy(o, v->op, v->n);
    if (v->a != v->ia) {
      free(v->a);
      free(v->op);
    }
    v->a = a;
    v->op = o;
    v->cap = cap;
  }
  v->a[v->n] = x;
  v->op[v->n++] = op;
}
static void kv_free(kvec* v) {
  if (v->a != v->ia) {
    free(v->a);
    free(v->op);
  }
}

static uint32_t ct_new(ctb* b, int type) {
  sym_tape* t = b->t;
  VGROW(b->ok, t->ct, t->ct_cap, t->nct + 1);
  if (!b->ok) return 0;
  ctnode* c = &t->ct[t->nct];
  memset(c, 0, sizeof *c);
  c->type = (uint8_t)type;
  return t->nct++;
}

static uint32_t ct_lit(ctb* b, double v) {
  uint32_t c = ct_new(b, CT_LIT);
  if (b->ok) b->t->ct[c].lit = v;
  return c;
}

/* a node with kids v[from..]; a chain of one operand is that operand */
static uint32_t ct_list(ctb* b, int type, int aux, const kvec* v, uint32_t from) {
  uint32_t n = v->n - from;
  if ((type == CT_ADD || type == CT_MUL) && n == 1) return v->a[from];
  sym_tape* t = b->t;
  VGROW(b->ok, t->kid, t->kid_cap, t->nk + n);
  VGROW(b->ok, t->kop, t->kop_cap, t->nk + n);
  uint32_t c = ct_new(b, type);
  if (!b->ok) return 0;
  t->ct[c].aux = (uint8_t)aux;
  t->ct[c].n = n;
  t->ct[c].kid = t->nk;
  for (uint32_t i = 0; i < n; i++) {
    t->kid[t->nk + i] = v->a[from + i];
    t->kop[t->nk + i] = v->op[from + i];
  }
  t->nk += n;
  return c;
}

static int is_temp(const ctb* b, int32_t x) { return b->temp[x] >= 0; }

static uint32_t ct_nodes(ctb* b, int32_t x, int* neg);
static uint32_t ct_negate(ctb* b, uint32_t c);

/* node x as an operand, up to a sign left to the caller in *neg: a name, a number, a
 * temporary, or x written inline */
static uint32_t ct_refs(ctb* b, int32_t x, int* neg) {
  const irnode* d = &b->g->nd[x];
  *neg = 0;
  if (d->kind == IK_NUM) {
    *neg = !isnan(d->num) && signbit(d->num);
    return ct_lit(b, *neg ? -d->num : d->num);
  }
  if (d->kind == IK_LEAF) {
    uint32_t c = ct_new(b, CT_SYM);
    if (b->ok) b->t->ct[c].sym = d->sym;
    return c;
  }
  if (is_temp(b, x)) {
    uint32_t c = ct_new(b, CT_TEMP);
    if (b->ok) b->t->ct[c].kid = (uint32_t)b->temp[x];
    *neg = b->pol[x] < 0;
    return c;
  }
  return ct_nodes(b, x, neg);
}

/* node x as an operand whose sign matters (function arguments, outputs) */
static uint32_t ct_ref(ctb* b, int32_t x) {
  int neg;
  uint32_t c = ct_refs(b, x, &neg);
  return neg && b->ok ? ct_negate(b, c) : c;
}

/* operands of a product: inline unit products are spliced, inline x^2 and x^3 written x*x;
 * signs of the operands accumulate in *sg */
static void ct_collect(ctb* b, uint32_t n, const int32_t* args, const double* ex, double side,
                       kvec* num, kvec* den, int* sg) {
  for (uint32_t i = 0; i < n && b->ok; i++) {
    int32_t x = args[i];
    double e = ex[i] * side;
    const irnode* d = &b->g->nd[x];
    kvec* to = e > 0 ? num : den;
    int ng;
    if (!is_temp(b, x) && d->kind == IK_MUL && (d->num == 1.0 || d->num == -1.0)) {
      if (d->num < 0) *sg ^= 1;
      ct_collect(b, d->n, b->g->arg + d->off, b->g->cf + d->off, e, num, den, sg);
    } else if (!is_temp(b, x) && d->kind == IK_POWK && (d->num == 2.0 || d->num == 3.0)) {
      for (int k = 0; k < (int)d->num; k++) {
        kv_push(b, to, ct_refs(b, b->g->arg[d->off], &ng), '*');
        if (k == 0 && d->num == 3.0) *sg ^= ng; /* (-x)^3 = -(x^3), (-x)^2 = x^2 */
      }
    } else {
      kv_push(b, to, ct_refs(b, x, &ng), '*');
      *sg ^= ng;
    }
  }
}

/* |coef| * product of the items; *neg tells the sign, for the caller to fold */
static uint32_t ct_product(ctb* b, double coef, uint32_t n, const int32_t* args, const double* ex,
                           int* neg) {
  kvec num = {0}, den = {0};
  double mag = fabs(coef);
  int sg = coef < 0;
  kvec all = {0};
  ct_collect(b, n, args, ex, 1.0, &num, &den, &sg);
  *neg = sg;
  if (mag != 1.0 || num.n == 0) kv_push(b, &all, ct_lit(b, mag), '*');
  for (uint32_t i = 0; i < num.n; i++) kv_push(b, &all, num.a[i], '*');
  if (den.n) kv_push(b, &all, ct_list(b, CT_MUL, 0, &den, 0), '/');
  uint32_t r = b->ok ? ct_list(b, CT_MUL, 0, &all, 0) : 0;
  kv_free(&num);
  kv_free(&den);
  kv_free(&all);
  return r;
}

/* is negating c free (a literal takes the sign)? */
static int negate_free(const sym_tape* t, uint32_t c) {
  const ctnode* d = &t->ct[c];
  if (d->type == CT_LIT) return 1;
  if (d->type == CT_ADD)
    for (uint32_t i = 1; i < d->n; i++)
      if (t->kop[d->kid + i] == '-') return 1; /* it can lead */
  return (d->type == CT_MUL || d->type == CT_ADD) && negate_free(t, t->kid[d->kid]);
}

/* -c: a literal absorbs the sign, a product puts it on its first operand, a sum flips its
 * operators and negates its first piece */
static uint32_t ct_negate(ctb* b, uint32_t c) {
  ctnode* d = &b->t->ct[c];
  if (d->type == CT_LIT) {
    d->lit = -d->lit;
    return c;
  }
  if (d->type == CT_ADD) {
    uint32_t* k = b->t->kid ? b->t->kid + d->kid : NULL;
    char* op = b->t->kop + d->kid;
    uint32_t plus = 0;
    for (uint32_t i = 1; i < d->n; i++) {
      op[i] = op[i] == '-' ? '+' : '-';
      if (!plus && op[i] == '+') plus = i;
    }
    if (plus) { /* -(b - a) = a - b: a piece that turned positive leads */
      uint32_t lead = k[plus];
      for (uint32_t i = plus; i > 0; i--) {
        k[i] = k[i - 1];
        op[i] = i == 1 ? '-' : op[i - 1];
      }
      k[0] = lead;
      return c;
    }
  }
  if (d->type == CT_MUL || d->type == CT_ADD) {
    uint32_t k = b->t->kid[d->kid];
    uint32_t nk = ct_negate(b, k);
    if (b->ok) b->t->kid[b->t->ct[c].kid] = nk;
    return c;
  }
  kvec v = {0};
  kv_push(b, &v, c, 0);
  uint32_t r = ct_list(b, CT_NEG, 0, &v, 0);
  kv_free(&v);
  return r;
}

/* a sum, up to the sign in *neg: when every piece is negative the sum of magnitudes is written
 * and the sign goes to the caller */
static uint32_t ct_sum(ctb* b, int32_t x, int* neg) {
  const irnode* d = &b->g->nd[x];
  uint32_t n = d->n;
  kvec pieces = {0};
  char* negs = malloc(n + 1);
  *neg = 0;
  if (!negs) {
    b->ok = 0;
    return 0;
  }
  for (uint32_t i = 0; i < n && b->ok; i++) {
    int ng;
    double one = 1.0;
    int32_t a = b->g->arg[d->off + i];
    double c = b->g->cf[d->off + i];
    kv_push(b, &pieces, ct_product(b, c, 1, &a, &one, &ng), 0);
    negs[i] = (char)ng;
  }
  if (d->num != 0.0 && b->ok) {
    kv_push(b, &pieces, ct_lit(b, fabs(d->num)), 0);
    if (b->ok) negs[pieces.n - 1] = d->num < 0;
  }
  uint32_t r = 0;
  if (b->ok && pieces.n) {
    uint32_t first = 0;
    while (first < pieces.n && negs[first]) first++;
    if (first == pieces.n) {
      *neg = 1;
      first = 0;
      for (uint32_t i = 0; i < pieces.n; i++) negs[i] = 0;
    }
    /* lead with a positive piece: b - a, not -a + b */
    kvec v = {0};
    kv_push(b, &v, pieces.a[first], 0);
    for (uint32_t i = 0; i < pieces.n; i++)
      if (i != first) kv_push(b, &v, pieces.a[i], negs[i] ? '-' : '+');
    if (b->ok) r = ct_list(b, CT_ADD, 0, &v, 0);
    kv_free(&v);
  }
  kv_free(&pieces);
  free(negs);
  return r;
}

/* node x written out (x itself, not a reference to its temporary), up to the sign in *neg */
static uint32_t ct_nodes(ctb* b, int32_t x, int* neg) {
  const irnode* d = &b->g->nd[x];
  const int32_t* a = b->g->arg + d->off;
  kvec v = {0};
  uint32_t r = 0;
  int ng;
  *neg = 0;
  switch (d->kind) {
    case IK_NUM:
    case IK_LEAF: return ct_refs(b, x, neg);
    case IK_ADD: return ct_sum(b, x, neg);
    case IK_MUL: return ct_product(b, d->num, d->n, a, b->g->cf + d->off, neg);
    case IK_POWK:
      if (d->num == 2.0 || d->num == 3.0) {
        for (int k = 0; k < (int)d->num; k++) kv_push(b, &v, ct_refs(b, a[0], &ng), '*');
        if (d->num == 3.0) *neg = ng;
        if (b->ok) r = ct_list(b, CT_MUL, 0, &v, 0);
      } else if (d->num == 0.5) {
        kv_push(b, &v, ct_ref(b, a[0]), 0);
        if (b->ok) r = ct_list(b, CT_CALL, SYM_SQRT, &v, 0);
      } else {
        kv_push(b, &v, ct_ref(b, a[0]), 0);
        kv_push(b, &v, ct_lit(b, d->num), 0);
        if (b->ok) r = ct_list(b, CT_CALL, FN_POW, &v, 0);
      }
      break;
    case IK_FUN:
      if (d->aux == SYM_ABS || d->aux == SYM_COS) { /* even: the argument's sign goes */
        kv_push(b, &v, ct_refs(b, a[0], &ng), 0);
        if (b->ok) r = ct_list(b, CT_CALL, d->aux, &v, 0);
        break;
      }
      /* fall through */
    case IK_POW:
    case IK_IF: {
      int aux = d->kind == IK_POW ? FN_POW : d->aux;
      for (uint32_t i = 0; i < d->n; i++) {
        if (i == 0 && d->kind == IK_IF) { /* -c > 0 is c < 0 */
          kv_push(b, &v, ct_refs(b, a[0], &ng), 0);
          if (ng) aux |= COND_FLIP;
        } else {
          kv_push(b, &v, ct_ref(b, a[i]), 0);
        }
      }
      if (b->ok) r = ct_list(b, d->kind == IK_IF ? CT_COND : CT_CALL, aux, &v, 0);
      break;
    }
  }
  kv_free(&v);
  return r;
}

/* ---- counting, printing and evaluating a ctree ---- */
static void ct_count(const sym_tape* t, uint32_t c, sym_opcount* k) {
  const ctnode* d = &t->ct[c];
  switch (d->type) {
    case CT_NEG: k->adds++; break;
    case CT_ADD: k->adds += d->n - 1; break;
    case CT_MUL:
      for (uint32_t i = 1; i < d->n; i++) {
        if (t->kop[d->kid + i] == '/')
          k->divs++;
        else
          k->muls++;
      }
      break;
    case CT_CALL: k->funs++; break;
    case CT_COND:
      k->adds++; /* the comparison */
      break;
    default: return;
  }
  for (uint32_t i = 0; i < d->n; i++) ct_count(t, t->kid[d->kid + i], k);
}

static int ct_prec(const sym_tape* t, uint32_t c) {
  const ctnode* d = &t->ct[c];
  switch (d->type) {
    case CT_LIT: return (d->lit < 0 || signbit(d->lit)) ? 3 : 4;
    case CT_NEG: return 3;
    case CT_ADD: return 1;
    case CT_MUL: return 2;
    default: return 4;
  }
}

typedef struct {
  base_buf* b;
  const sym_tape* t;
  sym_name_fn name;
  void* ud;
  const int* tstart; /* split printing: statement defining each temporary, else NULL */
  const int* slot;
  const char* scratch;
  int s0;            /* first statement of the range being printed */
  sym_note_fn note;  /* a comment after a temporary's statement, or NULL */
  void* nud;
} printer;

static void put_lit(base_buf* b, double v) {
  if (isnan(v))
    base_buf_puts(b, "NAN");
  else if (isinf(v))
    base_buf_puts(b, v < 0 ? "-INFINITY" : "INFINITY");
  else
    base_buf_double(b, v);
}

static const char* call_name(int aux) { return aux == FN_POW ? "pow" : sym_fn_table[aux].c_name; }

static void ct_print(const printer* p, uint32_t c, int minprec) {
  const sym_tape* t = p->t;
  const ctnode* d = &t->ct[c];
  base_buf* b = p->b;
  int paren = ct_prec(t, c) < minprec;
  if (paren) base_buf_putc(b, '(');
  const uint32_t* k = t->kid ? t->kid + d->kid : NULL;
  switch (d->type) {
    case CT_LIT: put_lit(b, d->lit); break;
    case CT_SYM:
      if (p->name)
        p->name(p->ud, b, d->sym);
      else
        base_buf_puts(b, d->sym->name ? d->sym->name : "?");
      break;
    case CT_TEMP:
      if (p->tstart && p->tstart[d->kid] < p->s0)
        base_buf_printf(b, "%s[%d]", p->scratch, p->slot[d->kid]);
      else
        base_buf_printf(b, "z%u", d->kid);
      break;
    case CT_NEG:
      base_buf_putc(b, '-');
      ct_print(p, k[0], 4);
      break;
    case CT_ADD:
      ct_print(p, k[0], 1);
      for (uint32_t i = 1; i < d->n; i++) {
        base_buf_puts(b, t->kop[d->kid + i] == '-' ? " - " : " + ");
        ct_print(p, k[i], 2);
      }
      break;
    case CT_MUL:
      ct_print(p, k[0], 2);
      for (uint32_t i = 1; i < d->n; i++) {
        base_buf_putc(b, t->kop[d->kid + i]);
        ct_print(p, k[i], 4);
      }
      break;
    case CT_CALL:
      base_buf_puts(b, call_name(d->aux));
      base_buf_putc(b, '(');
      for (uint32_t i = 0; i < d->n; i++) {
        if (i) base_buf_puts(b, ", ");
        ct_print(p, k[i], 0);
      }
      base_buf_putc(b, ')');
      break;
    case CT_COND:
      base_buf_putc(b, '(');
      ct_print(p, k[0], 1);
      if (d->aux & COND_FLIP)
        base_buf_puts(b, (d->aux & 1) == SYM_REL_GE ? " <= 0.0 ? " : " < 0.0 ? ");
      else
        base_buf_puts(b, (d->aux & 1) == SYM_REL_GE ? " >= 0.0 ? " : " > 0.0 ? ");
      ct_print(p, k[1], 1);
      base_buf_puts(b, " : ");
      ct_print(p, k[2], 1);
      base_buf_putc(b, ')');
      break;
  }
  if (paren) base_buf_putc(b, ')');
}

static double call_eval(int fn, double x, double y) {
  switch (fn) {
    case SYM_SIN: return sin(x);
    case SYM_COS: return cos(x);
    case SYM_TAN: return tan(x);
    case SYM_ASIN: return asin(x);
    case SYM_ACOS: return acos(x);
    case SYM_ATAN: return atan(x);
    case SYM_ATAN2: return atan2(x, y);
    case SYM_SQRT: return sqrt(x);
    case SYM_EXP: return exp(x);
    case SYM_LOG: return log(x);
    case SYM_ABS: return fabs(x);
    case SYM_SIGN: return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0);
    case SYM_MIN: return fmin(x, y);
    case SYM_MAX: return fmax(x, y);
    case FN_POW: return pow(x, y);
    default: return NAN;
  }
}

static double leaf_eval(sym_ctx* ctx, const sym_expr* s, const sym_env* env) {
  if (s->fn == SYM_TIME) return env->t;
  if (s->def) return sym_eval(ctx, (sym_expr*)s->def, env); /* as sym_eval does */
  return env->v[s->fn] ? env->v[s->fn][s->index] : NAN;
}

/* evaluates in the order the printed C does */
static double ct_eval(const sym_tape* t, uint32_t c, const double* tmp, const sym_env* env) {
  const ctnode* d = &t->ct[c];
  const uint32_t* k = t->kid ? t->kid + d->kid : NULL;
  switch (d->type) {
    case CT_LIT: return d->lit;
    case CT_SYM: return leaf_eval(t->ctx, d->sym, env);
    case CT_TEMP: return tmp[d->kid];
    case CT_NEG: return -ct_eval(t, k[0], tmp, env);
    case CT_ADD: {
      double s = ct_eval(t, k[0], tmp, env);
      for (uint32_t i = 1; i < d->n; i++) {
        double v = ct_eval(t, k[i], tmp, env);
        s = t->kop[d->kid + i] == '-' ? s - v : s + v;
      }
      return s;
    }
    case CT_MUL: {
      double s = ct_eval(t, k[0], tmp, env);
      for (uint32_t i = 1; i < d->n; i++) {
        double v = ct_eval(t, k[i], tmp, env);
        s = t->kop[d->kid + i] == '/' ? s / v : s * v;
      }
      return s;
    }
    case CT_CALL: {
      double x = ct_eval(t, k[0], tmp, env);
      double y = d->n > 1 ? ct_eval(t, k[1], tmp, env) : 0.0;
      return call_eval(d->aux, x, y);
    }
    case CT_COND: {
      double v = ct_eval(t, k[0], tmp, env);
      int ge = (d->aux & 1) == SYM_REL_GE, take;
      if (d->aux & COND_FLIP)
        take = ge ? v <= 0 : v < 0;
      else
        take = ge ? v >= 0 : v > 0;
      return ct_eval(t, take ? k[1] : k[2], tmp, env);
    }
  }
  return NAN;
}

/* ================================================================================================
 * building
 * ============================================================================================== */

void sym_tape_free(sym_tape* t) {
  if (!t) return;
  free(t->st);
  free(t->ct);
  free(t->kid);
  free(t->kop);
  free(t);
}

/* temporaries and statements; then each statement's ctree */
static int schedule(ir* g, sym_tape* t, int nout, const int32_t* out_ir) {
  uint32_t nn = g->nn ? g->nn : 1;
  uint32_t* order = malloc(nn * sizeof *order);
  uint32_t* uses = calloc(nn, sizeof *uses);
  uint32_t* depth = calloc(nn, sizeof *depth);
  int32_t* temp = malloc(nn * sizeof *temp);
  uint32_t* out_pos = malloc((nout ? (uint32_t)nout : 1) * sizeof *out_pos);
  uint32_t norder = 0;
  int ok = order && uses && depth && temp && out_pos;
  if (ok) {
    ir_dfs(g, nout, out_ir, order, &norder, out_pos, uses);
    ok = g->ok;
  }
  int ntemps = 0;
  for (uint32_t i = 0; ok && i < g->nn; i++) temp[i] = -1;
  /* children come before parents in order */
  for (uint32_t k = 0; ok && k < norder; k++) {
    uint32_t x = order[k];
    const irnode* d = &g->nd[x];
    if (d->kind == IK_LEAF || d->kind == IK_NUM) continue;
    uint32_t dep = 0;
    for (uint32_t i = 0; i < d->n; i++) {
      int32_t c = g->arg[d->off + i];
      if (temp[c] < 0 && depth[c] > dep) dep = depth[c];
    }
    depth[x] = dep + 1;
    /* an intermediate that is only +-u needs no statement of its own */
    double sg;
    int interm = (d->flags & IF_INTERM) && alias_of(g, (int32_t)x, &sg) < 0;
    if (uses[x] >= 2 || interm || depth[x] > TAPE_MAX_DEPTH) temp[x] = ntemps++;
  }
  /* statements: temporaries in order, each output as soon as its DFS is done */
  if (ok) {
    t->st = malloc(((size_t)ntemps + (size_t)nout + 1) * sizeof *t->st);
    ok = t->st != NULL;
  }
  int o = 0;
  for (uint32_t k = 0; ok && k <= norder; k++) {
    while (o < nout && out_pos[o] == k) t->st[t->nst++] = (stmt){o++, 0, NULL};
    if (k < norder && temp[order[k]] >= 0)
      t->st[t->nst++] = (stmt){-1, order[k], g->nd[order[k]].src};
  }
  /* consumers that need a node's sign: function arguments (but fabs, cos), conditions and
   * branches, powers other than squares and cubes, outputs */
  int8_t* pol = ok ? malloc(nn) : NULL;
  uint32_t* nabs = ok ? calloc(nn, sizeof *nabs) : NULL;
  if (!pol || !nabs) ok = 0;
  for (uint32_t k = 0; ok && k < norder; k++) {
    const irnode* d = &g->nd[order[k]];
    pol[order[k]] = 1;
    int takes = d->kind == IK_ADD || d->kind == IK_MUL ||
                (d->kind == IK_POWK && (d->num == 2.0 || d->num == 3.0)) ||
                (d->kind == IK_FUN && (d->aux == SYM_ABS || d->aux == SYM_COS));
    if (!takes && d->kind != IK_LEAF && d->kind != IK_NUM)
      for (uint32_t i = 0; i < d->n; i++) nabs[g->arg[d->off + i]]++;
  }
  for (int i = 0; ok && i < nout; i++) nabs[out_ir[i]]++;
  ctb b = {t, g, temp, pol, ok};
  for (uint32_t s = 0; b.ok && s < t->nst; s++) {
    stmt* st = &t->st[s];
    if (st->out >= 0) {
      st->root = ct_ref(&b, out_ir[st->out]);
      continue;
    }
    /* a negative temporary holds its magnitude when all its consumers take the sign for free */
    int32_t x = (int32_t)st->root;
    int neg;
    st->root = ct_nodes(&b, x, &neg);
    if (!b.ok || !neg) continue;
    if (nabs[x] == 0 && !negate_free(t, st->root))
      pol[x] = -1;
    else
      st->root = ct_negate(&b, st->root);
  }
  ok = b.ok;
  free(pol);
  free(nabs);
  t->ntemps = ntemps;
  free(order);
  free(uses);
  free(depth);
  free(temp);
  free(out_pos);
  return ok;
}

sym_tape* sym_tape_build(sym_ctx* ctx, int nout, sym_expr* const* outs) {
  return sym_tape_build_opts(ctx, nout, outs, NULL);
}

sym_tape* sym_tape_build_opts(sym_ctx* ctx, int nout, sym_expr* const* outs,
                              const sym_tape_opts* opts) {
  int pairs = !(opts && opts->no_pair_cse);
  sym_tape* t = calloc(1, sizeof *t);
  if (!t) return NULL;
  t->ctx = ctx;
  t->nout = nout;
  ir g;
  memset(&g, 0, sizeof g);
  g.ok = 1;
  g.nid = sym_node_count(ctx);
  g.of_id = malloc((g.nid ? g.nid : 1) * sizeof *g.of_id);
  int32_t* out_ir = malloc((nout > 0 ? (size_t)nout : 1) * sizeof *out_ir);
  if (!g.of_id || !out_ir) g.ok = 0;
  for (uint32_t i = 0; g.ok && i < g.nid; i++) g.of_id[i] = -1;
  if (g.ok) lower_all(&g, nout, outs, out_ir);
  if (g.ok) alias_bypass(&g, nout, out_ir);
  if (g.ok && pairs) pair_cse(&g, nout, out_ir);
  if (g.ok && pairs) alias_bypass(&g, nout, out_ir); /* pairs can leave -t behind */
  int ok = g.ok && schedule(&g, t, nout, out_ir);
  free(g.nd);
  free(g.arg);
  free(g.cf);
  free(g.ht);
  free(g.of_id);
  free(g.ta);
  free(g.tc);
  free(g.fa);
  free(g.fx);
  free(out_ir);
  if (!ok) {
    sym_tape_free(t);
    return NULL;
  }
  for (uint32_t s = 0; s < t->nst; s++) ct_count(t, t->st[s].root, &t->count);
  t->count.assigns = t->nst;
  return t;
}

sym_opcount sym_tape_count(const sym_tape* t) { return t->count; }
int sym_tape_ntemps(const sym_tape* t) { return t->ntemps; }

int sym_tape_nstmts(const sym_tape* t) { return (int)t->nst; }

/* the temporaries a ctree reads, reported through last[] as used by statement s */
static void ct_temps(const sym_tape* t, uint32_t c, int s, int* last) {
  const ctnode* d = &t->ct[c];
  if (d->type == CT_TEMP) {
    last[d->kid] = s;
    return;
  }
  if (d->type == CT_LIT || d->type == CT_SYM) return;
  for (uint32_t i = 0; i < d->n; i++) ct_temps(t, t->kid[d->kid + i], s, last);
}

/* statement defining each temporary */
static int* temp_starts(const sym_tape* t) {
  int* start = malloc(((size_t)t->ntemps + 1) * sizeof *start);
  if (!start) return NULL;
  int k = 0;
  for (uint32_t s = 0; s < t->nst; s++)
    if (t->st[s].out < 0) start[k++] = (int)s;
  return start;
}

int sym_tape_slots(const sym_tape* t, int nranges, const int* bounds, int* slot) {
  int nt = t->ntemps;
  int* last = malloc(((size_t)nt + 1) * sizeof *last);
  int* start = temp_starts(t);
  int* range_of = malloc(((size_t)t->nst + 1) * sizeof *range_of);
  int* free_at = malloc(((size_t)nt + 1) * sizeof *free_at); /* slot -> range after which free */
  int nslots = -1;
  if (!last || !start || !range_of || !free_at) goto done;
  for (int k = 0; k < nt; k++) last[k] = -1;
  for (uint32_t s = 0; s < t->nst; s++) ct_temps(t, t->st[s].root, (int)s, last);
  for (int r = 0; r < nranges; r++)
    for (int s = bounds[r]; s < bounds[r + 1]; s++) range_of[s] = r;
  nslots = 0;
  /* temporaries in order of definition; a slot is reused once its value's last range is past */
  for (int k = 0; k < nt; k++) {
    slot[k] = -1;
    if (last[k] < 0) continue;
    int r0 = range_of[start[k]], r1 = range_of[last[k]];
    if (r1 == r0) continue;
    int found = -1;
    for (int q = 0; q < nslots; q++)
      if (free_at[q] < r0) {
        found = q;
        break;
      }
    if (found < 0) found = nslots++;
    slot[k] = found;
    free_at[found] = r1;
  }
done:
  free(last);
  free(start);
  free(range_of);
  free(free_at);
  return nslots;
}

/* statements [s0, s1); with p->tstart, temporaries of earlier statements are read from the
 * scratch array and those with a slot are stored there too */
static void print_stmts(const printer* p, const char* const* targets, int indent, int s0, int s1) {
  const sym_tape* t = p->t;
  base_buf* b = p->b;
  int k = 0;
  for (int s = 0; s < s0; s++) k += t->st[s].out < 0;
  for (int s = s0; s < s1 && s < (int)t->nst; s++) {
    const stmt* st = &t->st[s];
    for (int i = 0; i < indent; i++) base_buf_putc(b, ' ');
    if (st->out < 0) {
      base_buf_printf(b, "const double z%d = ", k);
    } else if (targets) {
      base_buf_printf(b, "%s = ", targets[st->out]);
    } else {
      base_buf_printf(b, "out[%d] = ", (int)st->out);
    }
    ct_print(p, st->root, 0);
    base_buf_putc(b, ';');
    if (p->note && st->out < 0 && st->src) p->note(p->nud, b, st->src);
    base_buf_putc(b, '\n');
    if (st->out < 0 && p->slot && p->slot[k] >= 0) {
      for (int i = 0; i < indent; i++) base_buf_putc(b, ' ');
      base_buf_printf(b, "%s[%d] = z%d;\n", p->scratch, p->slot[k], k);
    }
    if (st->out < 0) k++;
  }
}

void sym_tape_print_c_range(base_buf* b, const sym_tape* t, const char* const* targets,
                            sym_name_fn name, void* ud, int indent, int s0, int s1,
                            const int* slot, const char* scratch, sym_note_fn note, void* nud) {
  int* start = temp_starts(t);
  if (!start) {
    b->failed = 1;
    return;
  }
  printer p = {b, t, name, ud, start, slot, scratch, s0, note, nud};
  print_stmts(&p, targets, indent, s0, s1);
  free(start);
}

void sym_tape_print_c(base_buf* b, const sym_tape* t, const char* const* targets, sym_name_fn name,
                      void* ud, int indent) {
  sym_tape_print_c_notes(b, t, targets, name, ud, indent, NULL, NULL);
}

void sym_tape_print_c_notes(base_buf* b, const sym_tape* t, const char* const* targets,
                            sym_name_fn name, void* ud, int indent, sym_note_fn note, void* nud) {
  printer p = {b, t, name, ud, NULL, NULL, NULL, 0, note, nud};
  print_stmts(&p, targets, indent, 0, (int)t->nst);
}

void sym_tape_eval(const sym_tape* t, const sym_env* env, double* out) {
  double* tmp = malloc(((size_t)t->ntemps + 1) * sizeof *tmp);
  if (!tmp) {
    for (int i = 0; i < t->nout; i++) out[i] = NAN;
    return;
  }
  int k = 0;
  for (uint32_t s = 0; s < t->nst; s++) {
    double v = ct_eval(t, t->st[s].root, tmp, env);
    if (t->st[s].out < 0)
      tmp[k++] = v;
    else
      out[t->st[s].out] = v;
  }
  free(tmp);
}

sym_opcount sym_count(sym_ctx* ctx, int n, sym_expr* const* es) {
  sym_opcount c = {0, 0, 0, 0, 0};
  sym_tape* t = sym_tape_build(ctx, n, es);
  if (t) c = t->count;
  sym_tape_free(t);
  return c;
}
