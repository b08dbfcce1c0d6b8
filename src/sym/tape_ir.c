/* sym/tape_ir: the tape IR (hash-consed operator nodes), lowering from the DAG, and
 * bypassing aliases (stages 1 and 2 in tape.c) */
#include "sym/tape_internal.h"

#include <math.h>
#include <stdlib.h>

static int is_int(double k) { return k == floor(k); }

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

int32_t tape_ir_append(ir* g, int kind, int aux, double num, const sym_expr* sym, uint32_t n,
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
  int32_t r = tape_ir_append(g, kind, aux, num, sym, n, args, cf);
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

void tape_lower_all(ir* g, int nout, sym_expr* const* outs, int32_t* out_ir) {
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

void tape_ir_dfs(ir* g, int nout, const int32_t* out_ir, uint32_t* order, uint32_t* norder,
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

int32_t tape_alias_of(const ir* g, int32_t x, double* sign) {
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
  while ((u = tape_alias_of(g, x, &s)) >= 0) {
    x = u;
    *sign *= s;
  }
  return x;
}

void tape_alias_bypass(ir* g, int nout, int32_t* out_ir) {
  uint32_t* order = malloc((g->nn ? g->nn : 1) * sizeof *order);
  uint32_t norder = 0;
  double sg, u;
  if (!order) {
    g->ok = 0;
    return;
  }
  tape_ir_dfs(g, nout, out_ir, order, &norder, NULL, NULL);
  for (uint32_t k = 0; k < norder && g->ok; k++) {
    int32_t m = (int32_t)order[k];
    irnode* d = &g->nd[m];
    if (tape_alias_of(g, m, &u) >= 0) continue;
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
