/* sym/tape_factor: common factors taken out of sums (stage 4 in tape.c)
 *
 * In a sum, terms c_i * x * r_i whose products are used nowhere else become one term
 * c * x * (sum (c_i/c) r_i): k terms sharing the factor x cost k multiplies for x, the factored
 * form one. c is the common magnitude of the c_i when they have one (it then costs one multiply
 * instead of k), else 1. The factor may also be a common denominator: a/x + b/x -> (a + b)/x.
 * A term counts only where taking x out saves its multiply or division: x * y (one product
 * item left) and x * y * z do, x / y (x the only numerator item) does not. The most frequent
 * factor goes first, ties to the lowest node; the sum that is left and the new inner sum are
 * factored again, so nested forms x*(y*(a + b) + c) appear when they pay.
 * A product that is an intermediate variable's definition is left as it is: it keeps its name. */
#include "sym/tape_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
  int32_t f;    /* the factor's node */
  double e;     /* its exponent, +-1 */
  uint32_t pos; /* the term's position in the sum */
} fitem;

static int cmp_fitem(const void* a, const void* b) {
  const fitem *x = a, *y = b;
  if (x->f != y->f) return x->f < y->f ? -1 : 1;
  if (x->e != y->e) return x->e < y->e ? -1 : 1;
  return x->pos < y->pos ? -1 : x->pos > y->pos;
}

typedef struct {
  ir* g;
  uint32_t* uses;
  uint32_t uses_cap;
  fitem* it;
  uint32_t it_cap;
  int32_t* work; /* sums still to look at */
  uint32_t nwork, work_cap;
  int32_t* ta; /* scratch for new nodes' items */
  double* tc;
  uint32_t ta_cap, tc_cap;
  uint32_t* ht; /* live sums and products by their items as a set: node + 1, 0 empty */
  uint32_t ht_cap, ht_n;
  int32_t* dead; /* stack of nodes whose last use went */
  uint32_t dead_cap;
  struct fkey_* ky; /* scratch: a node's items as sorted keys */
  uint32_t ky_cap;
} fctx;

/* ---- a node's items as a set, so that y + x finds x + y ---- */
typedef struct fkey_ {
  int32_t a;
  double c;
} fkey;

static int cmp_fkey(const void* x, const void* y) {
  const fkey *p = x, *q = y;
  if (p->a != q->a) return p->a < q->a ? -1 : 1;
  return p->c < q->c ? -1 : p->c > q->c;
}

/* sorts the items in place; a sum is keyed by the sign that makes its first item's coefficient
 * positive, so that -x - y finds x + y; returns the hash of kind, number and items */
static uint64_t set_hash(int kind, double num, uint32_t n, fkey* k) {
  qsort(k, n, sizeof *k, cmp_fkey);
  double sg = kind == IK_ADD && n && k[0].c < 0 ? -1.0 : 1.0;
  uint64_t h = mix((uint64_t)kind, dbits(num == 0.0 ? 0.0 : sg * num)); /* no -0.0 */
  for (uint32_t i = 0; i < n; i++) h = mix(mix(h, (uint64_t)(uint32_t)k[i].a), dbits(sg * k[i].c));
  return mix(h, n);
}

/* node v is the sorted items k (times *sign, -1 only for sums) */
static int set_equal(const ir* g, uint32_t v, int kind, double num, uint32_t n, const fkey* k,
                     double* sign) {
  const irnode* d = &g->nd[v];
  if (d->kind != kind || d->n != n) return 0;
  double sg = 0.0;
  for (uint32_t i = 0; i < n; i++) {
    uint32_t j = 0;
    while (j < n && g->arg[d->off + j] != k[i].a) j++;
    if (j == n) return 0;
    if (sg == 0.0) sg = g->cf[d->off + j] == k[i].c ? 1.0 : -1.0;
    if (g->cf[d->off + j] != sg * k[i].c || (sg < 0 && kind != IK_ADD)) return 0;
  }
  if (sg == 0.0) sg = 1.0;
  if (dbits(d->num) != dbits(sg * num) && !(d->num == 0.0 && num == 0.0)) return 0;
  *sign = sg;
  return 1;
}

/* a term's product that may give up a factor: a MUL used only by this sum, no intermediate */
static int takes_part(const fctx* f, int32_t a) {
  const irnode* d = &f->g->nd[a];
  return d->kind == IK_MUL && d->n >= 2 && f->uses[a] == 1 && !(d->flags & IF_INTERM);
}

/* taking item i out of product a saves an operation: a denominator item always (a division or
 * a multiply of denominators), a numerator item when another numerator item is left */
static int saves(const ir* g, int32_t a, uint32_t i) {
  const irnode* d = &g->nd[a];
  if (g->cf[d->off + i] < 0) return 1;
  for (uint32_t j = 0; j < d->n; j++)
    if (j != i && g->cf[d->off + j] > 0) return 1;
  return 0;
}

/* node v has no use left: its items lose one each, and those left with none die too */
static void kill(fctx* f, int32_t v) {
  ir* g = f->g;
  uint32_t sp = 0;
  VGROW(g->ok, f->dead, f->dead_cap, 1);
  if (!g->ok) return;
  f->uses[v] = 0;
  f->dead[sp++] = v;
  while (sp && g->ok) {
    int32_t w = f->dead[--sp];
    const irnode* d = &g->nd[w];
    if (d->kind == IK_LEAF || d->kind == IK_NUM) continue;
    uint32_t m = (d->kind == IK_POWK && (d->num == 2.0 || d->num == 3.0)) ? (uint32_t)d->num : 1;
    for (uint32_t i = 0; i < g->nd[w].n && g->ok; i++) {
      int32_t b = g->arg[g->nd[w].off + i];
      f->uses[b] -= m;
      if (f->uses[b]) continue;
      VGROW(g->ok, f->dead, f->dead_cap, sp + 1);
      if (g->ok) f->dead[sp++] = b;
    }
  }
}

/* the items of v as sorted keys in f->ky; the hash of kind, number and items */
static uint32_t node_hash(fctx* f, int kind, double num, uint32_t n, const int32_t* a,
                          const double* c) {
  ir* g = f->g;
  VGROW(g->ok, f->ky, f->ky_cap, n ? n : 1);
  if (!g->ok) return 0;
  for (uint32_t i = 0; i < n; i++) f->ky[i] = (fkey){a[i], c[i]};
  return (uint32_t)set_hash(kind, num, n, f->ky);
}

static void ht_put(fctx* f, int32_t v) {
  ir* g = f->g;
  if (2 * (f->ht_n + 1) > f->ht_cap) {
    uint32_t cap = f->ht_cap ? 2 * f->ht_cap : 1024;
    uint32_t* t = calloc(cap, sizeof *t);
    if (!t) {
      g->ok = 0;
      return;
    }
    uint32_t *old = f->ht, oc = f->ht_cap;
    f->ht = t;
    f->ht_cap = cap;
    f->ht_n = 0;
    for (uint32_t i = 0; i < oc; i++)
      if (old[i]) ht_put(f, (int32_t)old[i] - 1);
    free(old);
    if (!g->ok) return;
  }
  const irnode* d = &g->nd[v];
  uint32_t h = node_hash(f, d->kind, d->num, d->n, g->arg + d->off, g->cf + d->off);
  for (h &= f->ht_cap - 1; f->ht[h]; h = (h + 1) & (f->ht_cap - 1)) {
  }
  f->ht[h] = (uint32_t)v + 1;
  f->ht_n++;
}

/* the live sum or product with these items, or a new one whose items gain a use each; the
 * caller counts its own use of the result. A sum found may be the negative of the one asked for:
 * *sign is -1 then, else 1 */
static int32_t make_signed(fctx* f, int kind, double num, uint32_t n, const int32_t* a,
                           const double* c, double* sign) {
  ir* g = f->g;
  uint32_t h = node_hash(f, kind, num, n, a, c);
  *sign = 1.0;
  if (!g->ok) return 0;
  for (h &= f->ht_cap - 1; f->ht[h]; h = (h + 1) & (f->ht_cap - 1)) {
    uint32_t v = f->ht[h] - 1;
    if (f->uses[v] && set_equal(g, v, kind, num, n, f->ky, sign)) return (int32_t)v;
  }
  int32_t r = tape_ir_append(g, kind, 0, num, NULL, n, a, c);
  VGROW(g->ok, f->uses, f->uses_cap, g->nn);
  if (!g->ok) return 0;
  f->uses[r] = 0;
  for (uint32_t i = 0; i < n; i++) f->uses[a[i]]++;
  ht_put(f, r);
  return r;
}

/* a product: never found with a sign */
static int32_t make(fctx* f, int kind, double num, uint32_t n, const int32_t* a, const double* c) {
  double sign;
  return make_signed(f, kind, num, n, a, c, &sign);
}

/* product a without its item (x, e): the remaining item itself when that is all there is */
static int32_t without_item(fctx* f, int32_t a, int32_t x, double e) {
  ir* g = f->g;
  uint32_t n = g->nd[a].n, off = g->nd[a].off, m = 0;
  double num = g->nd[a].num;
  VGROW(g->ok, f->ta, f->ta_cap, n);
  VGROW(g->ok, f->tc, f->tc_cap, n);
  if (!g->ok) return 0;
  int taken = 0;
  for (uint32_t j = 0; j < n; j++) {
    if (!taken && g->arg[off + j] == x && g->cf[off + j] == e) {
      taken = 1; /* once: the alias pass can leave x*x as two items */
      continue;
    }
    f->ta[m] = g->arg[off + j];
    f->tc[m++] = g->cf[off + j];
  }
  if (m == 1 && num == 1.0 && f->tc[0] == 1.0) return f->ta[0];
  return make(f, IK_MUL, num, m, f->ta, f->tc);
}

/* item j of product a is one of its earlier items again (x*x as two items): a term is counted
 * once for each factor */
static int repeated(const ir* g, int32_t a, uint32_t j) {
  const irnode* d = &g->nd[a];
  for (uint32_t i = 0; i < j; i++)
    if (g->arg[d->off + i] == g->arg[d->off + j] && g->cf[d->off + i] == g->cf[d->off + j])
      return 1;
  return 0;
}

/* a product item that is itself a product used only there (a pair the pairwise pass named whose
 * other users are gone): x*(y*z) -> x*y*z, the same operations, so that y and z can be taken out */
static int nested(const fctx* f, int32_t a, uint32_t j) {
  const ir* g = f->g;
  int32_t b = g->arg[g->nd[a].off + j];
  const irnode* d = &g->nd[b];
  if (g->cf[g->nd[a].off + j] != 1.0 || d->kind != IK_MUL || d->num != 1.0 || f->uses[b] != 1 ||
      (d->flags & IF_INTERM))
    return 0;
  for (uint32_t k = 0; k < d->n; k++) /* no item twice: that would need an exponent of 2 */
    for (uint32_t m = 0; m < g->nd[a].n; m++)
      if (g->arg[d->off + k] == g->arg[g->nd[a].off + m]) return 0;
  return 1;
}

/* product a (used once, by the caller) with its nested products spliced in; a itself when it has
 * none */
static int32_t flattened(fctx* f, int32_t a) {
  ir* g = f->g;
  uint32_t n = g->nd[a].n, m = 0, any = 0;
  for (uint32_t j = 0; j < n; j++) {
    int nest = nested(f, a, j);
    any |= nest;
    m += nest ? g->nd[g->arg[g->nd[a].off + j]].n : 1;
  }
  if (!any) return a;
  VGROW(g->ok, f->ta, f->ta_cap, m);
  VGROW(g->ok, f->tc, f->tc_cap, m);
  if (!g->ok) return a;
  m = 0;
  for (uint32_t j = 0; j < n; j++) {
    uint32_t off = g->nd[a].off;
    int32_t b = g->arg[off + j];
    if (nested(f, a, j)) {
      for (uint32_t k = 0; k < g->nd[b].n; k++) {
        f->ta[m] = g->arg[g->nd[b].off + k];
        f->tc[m++] = g->cf[g->nd[b].off + k];
      }
    } else {
      f->ta[m] = b;
      f->tc[m++] = g->cf[off + j];
    }
  }
  int32_t r = make(f, IK_MUL, g->nd[a].num, m, f->ta, f->tc);
  if (!g->ok) return a;
  f->uses[r]++;
  kill(f, a);
  return r;
}

/* one factoring of sum s; 0 when no factor is shared by two of its terms */
static int factor_once(fctx* f, int32_t s) {
  ir* g = f->g;
  uint32_t n = g->nd[s].n, ni = 0;
  for (uint32_t i = 0; i < n; i++) {
    if (!takes_part(f, g->arg[g->nd[s].off + i])) continue;
    int32_t a = flattened(f, g->arg[g->nd[s].off + i]);
    if (!g->ok) return 0;
    g->arg[g->nd[s].off + i] = a;
    if (!takes_part(f, a)) continue; /* the flattened product may be shared */
    const irnode* d = &g->nd[a];
    VGROW(g->ok, f->it, f->it_cap, ni + d->n);
    if (!g->ok) return 0;
    for (uint32_t j = 0; j < d->n; j++)
      if (saves(g, a, j) && !repeated(g, a, j))
        f->it[ni++] = (fitem){g->arg[d->off + j], g->cf[d->off + j], i};
  }
  if (ni < 2) return 0;
  qsort(f->it, ni, sizeof *f->it, cmp_fitem);
  uint32_t best = 0, bestk = 1;
  for (uint32_t i = 0; i < ni;) {
    uint32_t j = i + 1;
    while (j < ni && f->it[j].f == f->it[i].f && f->it[j].e == f->it[i].e) j++;
    if (j - i > bestk) {
      best = i;
      bestk = j - i;
    }
    i = j;
  }
  if (bestk < 2) return 0;
  const fitem* take = f->it + best; /* sorted by position within (f, e) */
  int32_t x = take[0].f;
  double e = take[0].e;
  /* the inner sum of the remainders, over the common magnitude of the coefficients */
  uint32_t off = g->nd[s].off;
  double mag = fabs(g->cf[off + take[0].pos]);
  for (uint32_t k = 1; k < bestk; k++)
    if (fabs(g->cf[off + take[k].pos]) != mag) mag = 1.0;
  int32_t* ra = malloc(2 * bestk * sizeof *ra);
  double* rc = malloc(bestk * sizeof *rc);
  if (!ra || !rc) {
    free(ra);
    free(rc);
    g->ok = 0;
    return 0;
  }
  int32_t* taken = ra + bestk;
  for (uint32_t k = 0; k < bestk && g->ok; k++) {
    taken[k] = g->arg[g->nd[s].off + take[k].pos];
    ra[k] = without_item(f, taken[k], x, e);
    rc[k] = g->cf[g->nd[s].off + take[k].pos] / mag;
  }
  double si = 1.0;
  int32_t inner = g->ok ? make_signed(f, IK_ADD, 0.0, bestk, ra, rc, &si) : 0;
  for (uint32_t k = 0; k < bestk && g->ok; k++)
    if (!f->uses[ra[k]]) kill(f, ra[k]); /* a remainder made for an inner sum that existed */
  int32_t pa[2] = {x, inner};
  double pe[2] = {e, 1.0};
  int32_t prod = g->ok ? make(f, IK_MUL, 1.0, 2, pa, pe) : 0;
  if (g->ok && !f->uses[inner]) kill(f, inner);
  if (g->ok) f->uses[prod]++;
  for (uint32_t k = 0; k < bestk && g->ok; k++) kill(f, taken[k]);
  /* the sum keeps its other terms and gains +-mag * prod in the place of the first one taken */
  off = g->nd[s].off;
  uint32_t w = 0, k = 0;
  for (uint32_t i = 0; i < n && g->ok; i++) {
    int gone = k < bestk && take[k].pos == i;
    if (gone) k++;
    if (i == take[0].pos) {
      g->arg[off + w] = prod;
      g->cf[off + w++] = si * mag;
    } else if (!gone) {
      g->arg[off + w] = g->arg[off + i];
      g->cf[off + w++] = g->cf[off + i];
    }
  }
  free(ra);
  free(rc);
  if (!g->ok) return 0;
  g->nd[s].n = w;
  VGROW(g->ok, f->work, f->work_cap, f->nwork + 1);
  if (g->ok && g->nd[inner].kind == IK_ADD) f->work[f->nwork++] = inner;
  return g->ok;
}

void tape_factor_sums(ir* g, int nout, const int32_t* out_ir) {
  fctx f;
  memset(&f, 0, sizeof f);
  f.g = g;
  uint32_t* order = malloc((g->nn ? g->nn : 1) * sizeof *order);
  uint32_t norder = 0;
  VGROW(g->ok, f.uses, f.uses_cap, g->nn ? g->nn : 1);
  if (!order) g->ok = 0;
  if (g->ok) {
    memset(f.uses, 0, f.uses_cap * sizeof *f.uses);
    tape_ir_dfs(g, nout, out_ir, order, &norder, NULL, f.uses);
  }
  for (uint32_t k = 0; k < norder && g->ok; k++) {
    uint8_t kind = g->nd[order[k]].kind;
    if (kind == IK_ADD || kind == IK_MUL) ht_put(&f, (int32_t)order[k]);
  }
  for (uint32_t k = 0; k < norder && g->ok; k++) {
    int32_t s = (int32_t)order[k];
    if (g->nd[s].kind != IK_ADD || !f.uses[s]) continue;
    f.nwork = 0;
    VGROW(g->ok, f.work, f.work_cap, 1);
    if (!g->ok) break;
    f.work[f.nwork++] = s;
    while (f.nwork && g->ok) {
      int32_t w = f.work[--f.nwork];
      while (g->ok && g->nd[w].n >= 2 && factor_once(&f, w)) {
      }
    }
  }
  free(order);
  free(f.uses);
  free(f.it);
  free(f.work);
  free(f.ta);
  free(f.tc);
  free(f.ht);
  free(f.ky);
  free(f.dead);
}
