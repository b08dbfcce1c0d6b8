/* sym/vec: vectors and dyadics over a frame tree, direction cosines through the tree */
#include "sym/vec.h"

#include "sym/internal.h"

#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
  int a, b; /* frame ids, -1 = empty */
  sym_expr* m[9];
} cos_entry;

struct vec_sys {
  sym_ctx* ctx;
  base_arena arena;
  int nframes; /* frames are in the arena; ids count them */
  cos_entry* cache;
  int cache_cap, cache_n;
  char err[160];
};

vec_sys* vec_sys_new(sym_ctx* ctx) {
  vec_sys* s = calloc(1, sizeof *s);
  if (!s) return NULL;
  s->ctx = ctx;
  base_arena_init(&s->arena);
  return s;
}

void vec_sys_free(vec_sys* s) {
  if (!s) return;
  base_arena_free(&s->arena);
  base_free_counted(s->cache, (size_t)s->cache_cap, sizeof *s->cache);
  free(s);
}

const char* vec_error(const vec_sys* s) { return s->err[0] ? s->err : NULL; }

static void vfail(vec_sys* s, const char* msg) {
  if (!s->err[0]) snprintf(s->err, sizeof s->err, "%s", msg);
}

/* an allocation failed: the system keeps the error (vec_error), the caller's stage reports it */
static sym_vec vec_oom(vec_sys* s) {
  vfail(s, base_oom_message());
  return vec_zero();
}

static sym_expr* vec_oom_scalar(vec_sys* s) {
  vfail(s, base_oom_message());
  return sym_fail(s->ctx, base_oom_message());
}

static const vec_frame* add_frame(vec_sys* s, const char* name, const vec_frame* parent,
                                  sym_expr* const R[9]) {
  if (s->nframes == INT_MAX) {
    vfail(s, "too many frames");
    return NULL;
  }
  if (parent && parent->sys != s) {
    vfail(s, "parent frame is not in this frame tree");
    return NULL;
  }
  vec_frame* f = base_arena_alloc(&s->arena, sizeof *f);
  if (!f) {
    vfail(s, base_oom_message());
    return NULL;
  }
  f->id = s->nframes;
  f->name = base_arena_strdup(&s->arena, name);
  f->parent = parent;
  f->depth = parent ? parent->depth + 1 : 0;
  f->sys = s;
  for (int k = 0; k < 9; k++)
    f->R[k] = R ? R[k] : (k % 4 == 0 ? sym_one(s->ctx) : sym_zero(s->ctx));
  s->nframes++;
  return f;
}

const vec_frame* vec_root(vec_sys* s, const char* name) { return add_frame(s, name, NULL, NULL); }

const vec_frame* vec_frame_new(vec_sys* s, const char* name, const vec_frame* parent,
                               sym_expr* const R[9]) {
  if (!parent) {
    vfail(s, "a rotated frame needs a parent");
    return NULL;
  }
  return add_frame(s, name, parent, R);
}

/* ---- direction cosines, cached per ordered frame pair ---- */
static cos_entry* cache_slot(vec_sys* s, int a, int b, int create) {
  if (create && 2 * (s->cache_n + 1) > s->cache_cap) {
    int cap = s->cache_cap ? 2 * s->cache_cap : 256;
    cos_entry* c = base_calloc_counted((size_t)cap, sizeof *c);
    if (!c) {
      vfail(s, base_oom_message());
      return NULL;
    }
    for (int i = 0; i < cap; i++) c[i].a = -1;
    for (int i = 0; i < s->cache_cap; i++) {
      if (s->cache[i].a < 0) continue;
      unsigned h = ((unsigned)s->cache[i].a * 4099u + (unsigned)s->cache[i].b) & (unsigned)(cap - 1);
      while (c[h].a >= 0) h = (h + 1) & (unsigned)(cap - 1);
      c[h] = s->cache[i];
    }
    base_free_counted(s->cache, (size_t)s->cache_cap, sizeof *s->cache);
    s->cache = c;
    s->cache_cap = cap;
  }
  if (!s->cache_cap) return NULL;
  unsigned h = ((unsigned)a * 4099u + (unsigned)b) & (unsigned)(s->cache_cap - 1);
  while (s->cache[h].a >= 0) {
    if (s->cache[h].a == a && s->cache[h].b == b) return &s->cache[h];
    h = (h + 1) & (unsigned)(s->cache_cap - 1);
  }
  if (!create) return NULL;
  s->cache[h].a = a;
  s->cache[h].b = b;
  s->cache_n++;
  return &s->cache[h];
}

static void cos_matrix(vec_sys* s, const vec_frame* a, const vec_frame* b, sym_expr* out[9]);

static sym_expr* compose(vec_sys* s, sym_expr* x) {
  /* a composed cosine (a sum of products) is named once and shared */
  if (x->kind == SYM_ADD) return sym_interm(s->ctx, x);
  return x;
}

static void cos_matrix(vec_sys* s, const vec_frame* a, const vec_frame* b, sym_expr* out[9]) {
  sym_ctx* c = s->ctx;
  if (a == b) {
    for (int k = 0; k < 9; k++) out[k] = k % 4 == 0 ? sym_one(c) : sym_zero(c);
    return;
  }
  cos_entry* e = cache_slot(s, a->id, b->id, 0);
  if (e) {
    memcpy(out, e->m, sizeof e->m);
    return;
  }
  sym_expr* m[9];
  if (a->depth >= b->depth && a->parent) {
    /* a_i = sum_k R_a[i][k] p_k, so a_i.b_j = sum_k R_a[i][k] (p_k.b_j) */
    sym_expr* pb[9];
    cos_matrix(s, a->parent, b, pb);
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 3; j++) {
        sym_expr* t[3];
        for (int k = 0; k < 3; k++) t[k] = sym_mul(c, a->R[3 * i + k], pb[3 * k + j]);
        m[3 * i + j] = a->parent == b ? sym_addn(c, 3, t) : compose(s, sym_addn(c, 3, t));
      }
  } else if (b->parent) {
    /* b_j = sum_k R_b[j][k] q_k, so a_i.b_j = sum_k R_b[j][k] (a_i.q_k) */
    sym_expr* aq[9];
    cos_matrix(s, a, b->parent, aq);
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 3; j++) {
        sym_expr* t[3];
        for (int k = 0; k < 3; k++) t[k] = sym_mul(c, b->R[3 * j + k], aq[3 * i + k]);
        m[3 * i + j] = b->parent == a ? sym_addn(c, 3, t) : compose(s, sym_addn(c, 3, t));
      }
  } else {
    vfail(s, "frames are not in one tree");
    for (int k = 0; k < 9; k++) m[k] = sym_zero(c);
  }
  e = cache_slot(s, a->id, b->id, 1);
  if (e) memcpy(e->m, m, sizeof m);
  cos_entry* t = cache_slot(s, b->id, a->id, 1);
  if (t)
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 3; j++) t->m[3 * j + i] = m[3 * i + j];
  memcpy(out, m, sizeof m);
}

sym_expr* vec_cos(vec_sys* s, const vec_frame* a, int i, const vec_frame* b, int j) {
  if (a->sys != s || b->sys != s) {
    vfail(s, "frame is not in this frame tree");
    return sym_zero(s->ctx);
  }
  if (a == b) return i == j ? sym_one(s->ctx) : sym_zero(s->ctx);
  sym_expr* m[9];
  cos_matrix(s, a, b, m);
  return m[3 * i + j];
}

/* ---- vectors ---- */
static int cmp_vterm(const void* x, const void* y) {
  const vec_term *a = x, *b = y;
  if (a->f->id != b->f->id) return a->f->id < b->f->id ? -1 : 1;
  return a->i - b->i;
}

/* sorts, merges and stores terms (tmp is scratch owned by the caller) */
static sym_vec vec_make(vec_sys* s, vec_term* tmp, int n) {
  qsort(tmp, (size_t)n, sizeof *tmp, cmp_vterm);
  int w = 0;
  for (int k = 0; k < n;) {
    vec_term t = tmp[k++];
    while (k < n && tmp[k].f == t.f && tmp[k].i == t.i) t.c = sym_add(s->ctx, t.c, tmp[k++].c);
    if (!sym_is_zero(t.c)) tmp[w++] = t;
  }
  sym_vec v = {0, NULL};
  if (!w) return v;
  vec_term* st = base_arena_alloc(&s->arena, (size_t)w * sizeof *st);
  if (!st) return vec_oom(s);
  memcpy(st, tmp, (size_t)w * sizeof *st);
  v.n = w;
  v.t = st;
  return v;
}

sym_vec vec_zero(void) {
  sym_vec v = {0, NULL};
  return v;
}

int vec_is_zero(sym_vec v) { return v.n == 0; }

sym_vec vec_unit(vec_sys* s, const vec_frame* f, int i) {
  vec_term t = {sym_one(s->ctx), f, i};
  return vec_make(s, &t, 1);
}

sym_vec vec_in(vec_sys* s, const vec_frame* f, sym_expr* const c[3]) {
  vec_term t[3];
  for (int i = 0; i < 3; i++) t[i] = (vec_term){c[i], f, i};
  return vec_make(s, t, 3);
}

sym_vec vec_add(vec_sys* s, sym_vec a, sym_vec b) {
  if (!a.n) return b;
  if (!b.n) return a;
  vec_term* t = malloc((size_t)(a.n + b.n) * sizeof *t);
  if (!t) return vec_oom(s);
  memcpy(t, a.t, (size_t)a.n * sizeof *t);
  memcpy(t + a.n, b.t, (size_t)b.n * sizeof *t);
  sym_vec r = vec_make(s, t, a.n + b.n);
  free(t);
  return r;
}

sym_vec vec_scale(vec_sys* s, sym_expr* k, sym_vec v) {
  if (sym_is_one(k)) return v;
  if (!v.n) return v;
  vec_term* t = malloc((size_t)v.n * sizeof *t);
  if (!t) return vec_oom(s);
  for (int i = 0; i < v.n; i++) t[i] = (vec_term){sym_mul(s->ctx, k, v.t[i].c), v.t[i].f, v.t[i].i};
  sym_vec r = vec_make(s, t, v.n);
  free(t);
  return r;
}

sym_vec vec_neg(vec_sys* s, sym_vec v) { return vec_scale(s, sym_num(s->ctx, -1), v); }
sym_vec vec_sub(vec_sys* s, sym_vec a, sym_vec b) { return vec_add(s, a, vec_neg(s, b)); }

sym_expr* vec_dot(vec_sys* s, sym_vec a, sym_vec b) {
  sym_ctx* c = s->ctx;
  int n = a.n * b.n;
  if (!n) return sym_zero(c);
  sym_expr** t = malloc((size_t)n * sizeof *t);
  if (!t) return vec_oom_scalar(s);
  int m = 0;
  for (int i = 0; i < a.n; i++)
    for (int j = 0; j < b.n; j++) {
      sym_expr* d = vec_cos(s, a.t[i].f, a.t[i].i, b.t[j].f, b.t[j].i);
      if (sym_is_zero(d)) continue;
      sym_expr* f[3] = {a.t[i].c, b.t[j].c, d};
      t[m++] = sym_muln(c, 3, f);
    }
  sym_expr* r = sym_addn(c, m, t);
  free(t);
  return r;
}

sym_vec vec_cross(vec_sys* s, sym_vec a, sym_vec b) {
  sym_ctx* c = s->ctx;
  int cap = 3 * a.n * b.n;
  if (!cap) return vec_zero();
  vec_term* t = malloc((size_t)cap * sizeof *t);
  if (!t) return vec_oom(s);
  int m = 0;
  for (int p = 0; p < a.n; p++)
    for (int q = 0; q < b.n; q++) {
      const vec_frame* f = a.t[p].f;
      int i = a.t[p].i;
      sym_expr* cc = sym_mul(c, a.t[p].c, b.t[q].c);
      for (int k = 0; k < 3; k++) {
        /* b's unit vector written in a's frame: sum_k (f_k . g_j) f_k */
        sym_expr* d = b.t[q].f == f ? (k == b.t[q].i ? sym_one(c) : sym_zero(c))
                                    : vec_cos(s, f, k, b.t[q].f, b.t[q].i);
        if (sym_is_zero(d) || k == i) continue;
        /* f_i x f_k = +-f_l */
        int l = 3 - i - k;
        double sign = ((i + 1) % 3 == k) ? 1.0 : -1.0;
        sym_expr* fs[3] = {sym_num(c, sign), cc, d};
        t[m++] = (vec_term){sym_muln(c, 3, fs), f, l};
      }
    }
  sym_vec r = vec_make(s, t, m);
  free(t);
  return r;
}

sym_vec vec_express(vec_sys* s, sym_vec v, const vec_frame* f) {
  if (!v.n) return v;
  vec_term* t = malloc((size_t)(3 * v.n) * sizeof *t);
  if (!t) return vec_oom(s);
  int m = 0;
  for (int p = 0; p < v.n; p++) {
    if (v.t[p].f == f) {
      t[m++] = v.t[p];
      continue;
    }
    for (int k = 0; k < 3; k++) {
      sym_expr* d = vec_cos(s, f, k, v.t[p].f, v.t[p].i);
      if (sym_is_zero(d)) continue;
      t[m++] = (vec_term){sym_mul(s->ctx, v.t[p].c, d), f, k};
    }
  }
  sym_vec r = vec_make(s, t, m);
  free(t);
  return r;
}

sym_expr* vec_comp(vec_sys* s, sym_vec v, const vec_frame* f, int i) {
  return vec_dot(s, vec_unit(s, f, i), v);
}

sym_vec vec_map(vec_sys* s, sym_vec v, vec_coef_fn fn, void* ud) {
  if (!v.n) return v;
  vec_term* t = malloc((size_t)v.n * sizeof *t);
  if (!t) return vec_oom(s);
  for (int i = 0; i < v.n; i++) t[i] = (vec_term){fn(ud, s->ctx, v.t[i].c), v.t[i].f, v.t[i].i};
  sym_vec r = vec_make(s, t, v.n);
  free(t);
  return r;
}

static sym_expr* interm_coef(void* ud, sym_ctx* c, sym_expr* e) {
  (void)ud;
  return sym_interm(c, e);
}

sym_vec vec_interm(vec_sys* s, sym_vec v) { return vec_map(s, v, interm_coef, NULL); }

/* ---- dyadics ---- */
static int cmp_dterm(const void* x, const void* y) {
  const dyad_term *a = x, *b = y;
  if (a->f1->id != b->f1->id) return a->f1->id < b->f1->id ? -1 : 1;
  if (a->i1 != b->i1) return a->i1 - b->i1;
  if (a->f2->id != b->f2->id) return a->f2->id < b->f2->id ? -1 : 1;
  return a->i2 - b->i2;
}

static sym_dyad dyad_make(vec_sys* s, dyad_term* tmp, int n) {
  qsort(tmp, (size_t)n, sizeof *tmp, cmp_dterm);
  int w = 0;
  for (int k = 0; k < n;) {
    dyad_term t = tmp[k++];
    while (k < n && !cmp_dterm(&tmp[k], &t)) t.c = sym_add(s->ctx, t.c, tmp[k++].c);
    if (!sym_is_zero(t.c)) tmp[w++] = t;
  }
  sym_dyad d = {0, NULL};
  if (!w) return d;
  dyad_term* st = base_arena_alloc(&s->arena, (size_t)w * sizeof *st);
  if (!st) {
    vfail(s, base_oom_message());
    return d;
  }
  memcpy(st, tmp, (size_t)w * sizeof *st);
  d.n = w;
  d.t = st;
  return d;
}

sym_dyad dyad_zero(void) {
  sym_dyad d = {0, NULL};
  return d;
}

sym_dyad dyad_in(vec_sys* s, const vec_frame* f, sym_expr* const M[9]) {
  dyad_term t[9];
  for (int k = 0; k < 9; k++) t[k] = (dyad_term){M[k], f, k / 3, f, k % 3};
  return dyad_make(s, t, 9);
}

sym_dyad dyad_basis(vec_sys* s, const vec_frame* f) {
  dyad_term t[3];
  for (int k = 0; k < 3; k++) t[k] = (dyad_term){sym_one(s->ctx), f, k, f, k};
  return dyad_make(s, t, 3);
}

sym_dyad dyad_outer(vec_sys* s, sym_vec a, sym_vec b) {
  int n = a.n * b.n;
  if (!n) return dyad_zero();
  dyad_term* t = malloc((size_t)n * sizeof *t);
  if (!t) {
    vfail(s, base_oom_message());
    return dyad_zero();
  }
  int m = 0;
  for (int i = 0; i < a.n; i++)
    for (int j = 0; j < b.n; j++)
      t[m++] = (dyad_term){sym_mul(s->ctx, a.t[i].c, b.t[j].c), a.t[i].f, a.t[i].i, b.t[j].f,
                           b.t[j].i};
  sym_dyad d = dyad_make(s, t, m);
  free(t);
  return d;
}

sym_dyad dyad_add(vec_sys* s, sym_dyad a, sym_dyad b) {
  if (!a.n) return b;
  if (!b.n) return a;
  dyad_term* t = malloc((size_t)(a.n + b.n) * sizeof *t);
  if (!t) {
    vfail(s, base_oom_message());
    return dyad_zero();
  }
  memcpy(t, a.t, (size_t)a.n * sizeof *t);
  memcpy(t + a.n, b.t, (size_t)b.n * sizeof *t);
  sym_dyad d = dyad_make(s, t, a.n + b.n);
  free(t);
  return d;
}

sym_dyad dyad_scale(vec_sys* s, sym_expr* k, sym_dyad d) {
  if (!d.n || sym_is_one(k)) return d;
  dyad_term* t = malloc((size_t)d.n * sizeof *t);
  if (!t) {
    vfail(s, base_oom_message());
    return dyad_zero();
  }
  for (int i = 0; i < d.n; i++) {
    t[i] = d.t[i];
    t[i].c = sym_mul(s->ctx, k, d.t[i].c);
  }
  sym_dyad r = dyad_make(s, t, d.n);
  free(t);
  return r;
}

sym_vec vec_dot_dyad(vec_sys* s, sym_vec v, sym_dyad d) {
  int n = v.n * d.n;
  if (!n) return vec_zero();
  vec_term* t = malloc((size_t)n * sizeof *t);
  if (!t) return vec_oom(s);
  int m = 0;
  for (int p = 0; p < v.n; p++)
    for (int q = 0; q < d.n; q++) {
      sym_expr* cs = vec_cos(s, v.t[p].f, v.t[p].i, d.t[q].f1, d.t[q].i1);
      if (sym_is_zero(cs)) continue;
      sym_expr* f[3] = {v.t[p].c, d.t[q].c, cs};
      t[m++] = (vec_term){sym_muln(s->ctx, 3, f), d.t[q].f2, d.t[q].i2};
    }
  sym_vec r = vec_make(s, t, m);
  free(t);
  return r;
}

sym_vec dyad_dot_vec(vec_sys* s, sym_dyad d, sym_vec v) {
  int n = v.n * d.n;
  if (!n) return vec_zero();
  vec_term* t = malloc((size_t)n * sizeof *t);
  if (!t) return vec_oom(s);
  int m = 0;
  for (int q = 0; q < d.n; q++)
    for (int p = 0; p < v.n; p++) {
      sym_expr* cs = vec_cos(s, d.t[q].f2, d.t[q].i2, v.t[p].f, v.t[p].i);
      if (sym_is_zero(cs)) continue;
      sym_expr* f[3] = {v.t[p].c, d.t[q].c, cs};
      t[m++] = (vec_term){sym_muln(s->ctx, 3, f), d.t[q].f1, d.t[q].i1};
    }
  sym_vec r = vec_make(s, t, m);
  free(t);
  return r;
}

sym_dyad vec_cross_dyad(vec_sys* s, sym_vec v, sym_dyad d) {
  sym_dyad r = dyad_zero();
  for (int q = 0; q < d.n; q++) {
    sym_vec w = vec_cross(s, v, vec_unit(s, d.t[q].f1, d.t[q].i1));
    w = vec_scale(s, d.t[q].c, w);
    r = dyad_add(s, r, dyad_outer(s, w, vec_unit(s, d.t[q].f2, d.t[q].i2)));
  }
  return r;
}

sym_dyad dyad_express(vec_sys* s, sym_dyad d, const vec_frame* f) {
  sym_dyad r = dyad_zero();
  for (int q = 0; q < d.n; q++) {
    sym_vec a = vec_express(s, vec_unit(s, d.t[q].f1, d.t[q].i1), f);
    sym_vec b = vec_express(s, vec_unit(s, d.t[q].f2, d.t[q].i2), f);
    r = dyad_add(s, r, dyad_scale(s, d.t[q].c, dyad_outer(s, a, b)));
  }
  return r;
}

sym_dyad dyad_interm(vec_sys* s, sym_dyad d) {
  if (!d.n) return d;
  dyad_term* t = malloc((size_t)d.n * sizeof *t);
  if (!t) {
    vfail(s, base_oom_message());
    return dyad_zero();
  }
  for (int i = 0; i < d.n; i++) {
    t[i] = d.t[i];
    t[i].c = sym_interm(s->ctx, d.t[i].c);
  }
  sym_dyad r = dyad_make(s, t, d.n);
  free(t);
  return r;
}

sym_expr* dyad_comp(vec_sys* s, sym_dyad d, const vec_frame* f, int i, const vec_frame* g, int j) {
  return vec_dot(s, vec_dot_dyad(s, vec_unit(s, f, i), d), vec_unit(s, g, j));
}

