/* sym/tape_cse: pairwise CSE over the tape IR (stage 3 in tape.c) */
#include "sym/tape_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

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

void tape_pair_cse(ir* g, int nout, const int32_t* out_ir) {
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
  tape_ir_dfs(g, nout, out_ir, order, &norder, NULL, NULL);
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
      t = tape_ir_append(g, k.kind, 0, k.kind == IK_ADD ? 0.0 : 1.0, NULL, 2, a, c);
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
