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
 *  4. optionally, factors common to several terms of a sum whose products are used nowhere else
 *     are taken out of it (tape_factor.c: a*x + b*x -> (a + b)*x), and aliases bypassed again;
 *  5. the IR is scheduled (post-order DFS over the outputs, a temporary for every node used
 *     twice or more and every intermediate-variable definition) and each statement is turned
 *     into a small tree of C operators (ctree). References carry a sign, which sums, products
 *     and odd powers absorb; a temporary whose value is negative holds its magnitude when all
 *     its consumers can take the sign. The printer, the op counter and the evaluator all walk
 *     the ctrees, so the counts are exactly the operators in the printed text.
 * Every rewrite is exact in IEEE arithmetic except reassociation (pairs, like terms, factors),
 * which changes results by rounding only.
 *
 * Sign function: printed as `kf_sign(x)` (sym_fn_table's c_name); the emitter must define
 *   static double kf_sign(double x) { return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0); }
 * and it is counted as one function call.
 * Deviations from tape.h: an expression nested more than TAPE_MAX_DEPTH levels inline also gets
 * a temporary, so that no statement is unreadably (or, for the compiler, dangerously) deep; an
 * intermediate that is only +-u gets none.
 */
#include "sym/tape_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ================================================================================================
 * ctree: the C operators of each statement, shared by printer, counter and evaluator
 * ============================================================================================== */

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
    tape_ir_dfs(g, nout, out_ir, order, &norder, out_pos, uses);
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
    int interm = (d->flags & IF_INTERM) && tape_alias_of(g, (int32_t)x, &sg) < 0;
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
  int factor = !(opts && opts->no_factor);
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
  if (g.ok) tape_lower_all(&g, nout, outs, out_ir);
  if (g.ok) tape_alias_bypass(&g, nout, out_ir);
  if (g.ok && pairs) tape_pair_cse(&g, nout, out_ir);
  if (g.ok && pairs) tape_alias_bypass(&g, nout, out_ir); /* pairs can leave -t behind */
  if (g.ok && factor) tape_factor_sums(&g, nout, out_ir);
  if (g.ok && factor) tape_alias_bypass(&g, nout, out_ir); /* and factors -y */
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
