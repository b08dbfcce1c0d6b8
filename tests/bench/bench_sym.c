/* bench_sym: interning, differentiating and CSE-ing an expression set of about 10^5 nodes.
 *
 * Issue requirement: each stage under 1 s, the whole run under 100 MB.
 *
 * The set, over 32 symbols (q0..q11, u0..u11, p0..p7), is made of
 *  - rotation chains: 4 serial chains of 8 hinge joints (axes z, y, x in turn), each link's
 *    rotation R_k = R_{k-1} Rot(axis_k, q_k), position r_k = r_{k-1} + R_k (l_k, 0, 0), and the
 *    velocity-like sums v_k = sum_j u_j dr_k/dq_j built later by differentiation;
 *  - mass-matrix-like trig polynomials: entries sum_t c_t f_t1 ... f_tm with 2..5 factors taken
 *    from one body's local set {cos q_k, sin q_k, cos q_k+1, sin q_k+1, u_k, p_k, p_k+1} half of
 *    the time (the repeated pairs that pairwise CSE is for) and from all 32 symbols and their
 *    sines and cosines otherwise, with small integer or decimal coefficients;
 * until the context holds 10^5 nodes. Everything is built twice: the second time every node is
 * a hash-cons hit. Then all outputs are differentiated w.r.t. q0, q5, q11 and u3, and the tape is
 * built (with and without pairwise CSE), counted and printed for outputs and derivatives.
 *
 * Times are process CPU time, the best of three runs (interning in three fresh contexts;
 * differentiation once, as a second run would be all hits), so that a loaded machine distorts them
 * less.
 *
 * usage: bench_sym [target_nodes]
 */
#define _XOPEN_SOURCE 700
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#include "sym/expr.h"
#include "sym/tape.h"

enum {
  NQ = 12,
  NP = 8,
  CHAINS = 4,
  LINKS = 8,
  MAXOUT = 1 << 16
};

typedef struct {
  uint64_t s;
} rng;
static uint32_t rnd(rng* r) {
  r->s = r->s * 6364136223846793005ull + 1442695040888963407ull;
  return (uint32_t)(r->s >> 33);
}

typedef struct {
  sym_ctx* c;
  sym_expr *q[NQ], *u[NQ], *p[NP], *sq[NQ], *cq[NQ];
} syms;

static void make_syms(syms* s, sym_ctx* c) {
  char name[16];
  s->c = c;
  for (int i = 0; i < NQ; i++) {
    snprintf(name, sizeof name, "q%d", i);
    s->q[i] = sym_symbol(c, SYM_COORD, i, name);
    snprintf(name, sizeof name, "u%d", i);
    s->u[i] = sym_symbol(c, SYM_SPEED, i, name);
    s->sq[i] = sym_fun1(c, SYM_SIN, s->q[i]);
    s->cq[i] = sym_fun1(c, SYM_COS, s->q[i]);
  }
  for (int i = 0; i < NP; i++) {
    snprintf(name, sizeof name, "p%d", i);
    s->p[i] = sym_symbol(c, SYM_PARAM, i, name);
  }
}

/* r = a b for 3x3 matrices */
static void matmul(sym_ctx* c, sym_expr* r[3][3], sym_expr* a[3][3], sym_expr* b[3][3]) {
  sym_expr* m[3][3];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      sym_expr* t[3];
      for (int k = 0; k < 3; k++) t[k] = sym_mul(c, a[i][k], b[k][j]);
      m[i][j] = sym_addn(c, 3, t);
    }
  memcpy(r, m, sizeof m);
}

static void rot(const syms* s, sym_expr* r[3][3], int axis, int k) {
  sym_ctx* c = s->c;
  sym_expr *z = sym_zero(c), *o = sym_one(c), *cs = s->cq[k], *sn = s->sq[k];
  sym_expr* ns = sym_neg(c, sn);
  sym_expr* m[3][3][3] = {
      {{o, z, z}, {z, cs, ns}, {z, sn, cs}}, /* x */
      {{cs, z, sn}, {z, o, z}, {ns, z, cs}}, /* y */
      {{cs, ns, z}, {sn, cs, z}, {z, z, o}}, /* z */
  };
  memcpy(r, m[axis], sizeof m[axis]);
}

/* the rotation chains: rotation entries and positions of every link are outputs */
static int chains(const syms* s, sym_expr** out) {
  sym_ctx* c = s->c;
  int n = 0;
  for (int ch = 0; ch < CHAINS; ch++) {
    sym_expr* R[3][3];
    sym_expr* r[3] = {sym_zero(c), sym_zero(c), sym_zero(c)};
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 3; j++) R[i][j] = i == j ? sym_one(c) : sym_zero(c);
    for (int k = 0; k < LINKS; k++) {
      int qi = (ch * 3 + k) % NQ;
      sym_expr* Rk[3][3];
      rot(s, Rk, (k + ch) % 3, qi);
      matmul(c, R, R, Rk);
      sym_expr* len = s->p[(ch + k) % NP];
      for (int i = 0; i < 3; i++) r[i] = sym_add(c, r[i], sym_mul(c, R[i][0], len));
    }
    for (int i = 0; i < 3; i++) {
      out[n++] = r[i];
      for (int j = 0; j < 3; j++) out[n++] = R[i][j];
    }
  }
  return n;
}

static sym_expr* factor(const syms* s, rng* r, int body) {
  if (rnd(r) % 2 == 0) {
    int k = body % NQ, k1 = (body + 1) % NQ;
    switch (rnd(r) % 7) {
      case 0: return s->cq[k];
      case 1: return s->sq[k];
      case 2: return s->cq[k1];
      case 3: return s->sq[k1];
      case 4: return s->u[k];
      case 5: return s->p[body % NP];
      default: return s->p[(body + 1) % NP];
    }
  }
  uint32_t i = rnd(r) % (NQ * 4 + NP);
  if (i < NQ) return s->q[i];
  if (i < 2 * NQ) return s->u[i - NQ];
  if (i < 3 * NQ) return s->sq[i - 2 * NQ];
  if (i < 4 * NQ) return s->cq[i - 3 * NQ];
  return s->p[i - 4 * NQ];
}

/* one trig-polynomial entry of 8..31 terms */
static sym_expr* poly(const syms* s, rng* r) {
  static const double coefs[] = {1, -1, 2, -2, 3, 0.5, -0.25, 1.5};
  sym_ctx* c = s->c;
  int body = (int)(rnd(r) % NQ);
  int nt = 8 + (int)(rnd(r) % 24);
  sym_expr* terms[32];
  for (int t = 0; t < nt; t++) {
    sym_expr* f[6];
    int m = 2 + (int)(rnd(r) % 4);
    for (int k = 0; k < m; k++) f[k] = factor(s, r, body);
    f[m] = sym_num(c, coefs[rnd(r) % 8]);
    terms[t] = sym_muln(c, m + 1, f);
  }
  return sym_addn(c, nt, terms);
}

/* builds the whole set; with target 0, builds npoly polynomials (the replay) */
static int build_set(sym_ctx* c, uint32_t target, int* npoly, sym_expr** out) {
  syms s;
  make_syms(&s, c);
  int n = chains(&s, out);
  rng r = {2024};
  int k = 0;
  while (n < MAXOUT && (target ? sym_node_count(c) < target : k < *npoly)) {
    out[n++] = poly(&s, &r);
    k++;
  }
  *npoly = k;
  return n;
}

/* distinct nodes reachable from the outputs, through intermediate definitions */
static uint32_t dag_size(sym_ctx* c, int n, sym_expr* const* es) {
  uint32_t cap = sym_node_count(c);
  uint8_t* seen = calloc(cap, 1);
  const sym_expr** st = malloc(cap * sizeof *st);
  uint32_t sp = 0, cnt = 0;
  if (!seen || !st) return 0;
  for (int i = 0; i < n; i++) {
    if (seen[es[i]->id]) continue;
    seen[es[i]->id] = 1;
    st[sp++] = es[i];
    while (sp) {
      const sym_expr* e = st[--sp];
      cnt++;
      if (e->kind == SYM_SYMBOL) {
        if (e->def && !seen[e->def->id]) {
          seen[e->def->id] = 1;
          st[sp++] = e->def;
        }
        continue;
      }
      for (uint32_t k = 0; k < e->n; k++)
        if (!seen[e->args[k]->id]) {
          seen[e->args[k]->id] = 1;
          st[sp++] = e->args[k];
        }
    }
  }
  free(seen);
  free(st);
  return cnt;
}

static double minf(double a, double b) { return a < b ? a : b; }

/* process CPU time: on a shared machine it depends far less on the other jobs than wall time */
static double cpu_ms(void) {
  struct timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static long peak_rss_kb(void) {
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss;
}

static void row(const char* stage, double nodes, double ms) {
  printf("| %-44s | %9.0f | %8.1f | %10.3g |\n", stage, nodes, ms, ms > 0 ? nodes / ms * 1e3 : 0);
}

static void name_fn(void* ud, base_buf* b, const sym_expr* s) {
  (void)ud;
  static const char* arr[SYM_NSYMKINDS] = {"p", "q", "u", "ud", "in", "t", "zi", "c"};
  base_buf_printf(b, "%s[%d]", arr[s->fn], (int)s->index);
}

typedef struct {
  sym_opcount k;
  double build_ms, count_ms, print_ms;
  size_t bytes;
  int temps;
} tape_run;

static tape_run run_tape(sym_ctx* c, int n, sym_expr* const* es, int pair) {
  tape_run r;
  memset(&r, 0, sizeof r);
  r.build_ms = r.count_ms = r.print_ms = 1e300;
  sym_tape_opts opts = {!pair, 0};
  sym_tape* t = NULL;
  for (int rep = 0; rep < 3; rep++) {
    sym_tape_free(t);
    double t0 = cpu_ms();
    t = sym_tape_build_opts(c, n, es, &opts);
    r.build_ms = minf(r.build_ms, cpu_ms() - t0);
    if (!t) {
      fprintf(stderr, "tape build failed\n");
      exit(1);
    }
    t0 = cpu_ms();
    sym_opcount k2 = sym_count(c, n, es);
    r.count_ms = minf(r.count_ms, cpu_ms() - t0);
    if (k2.muls != sym_tape_count(t).muls || k2.adds != sym_tape_count(t).adds)
      fprintf(stderr, "sym_count disagrees\n");
  }
  r.k = sym_tape_count(t);
  r.temps = sym_tape_ntemps(t);
  const char** tg = malloc((size_t)n * sizeof *tg);
  char* names = malloc((size_t)n * 16);
  for (int i = 0; i < n; i++) {
    snprintf(names + 16 * i, 16, "y[%d]", i);
    tg[i] = names + 16 * i;
  }
  for (int rep = 0; rep < 3; rep++) {
    base_buf b = {0};
    double t0 = cpu_ms();
    sym_tape_print_c(&b, t, tg, name_fn, NULL, 2);
    r.print_ms = minf(r.print_ms, cpu_ms() - t0);
    r.bytes = b.len;
    base_buf_free(&b);
  }
  free(tg);
  free(names);
  sym_tape_free(t);
  return r;
}

static void counts_line(const char* what, sym_opcount k, int temps) {
  printf("| %-28s | %7ld | %7ld | %6ld | %6ld | %7ld | %7ld | %7d |\n", what, k.adds, k.muls,
         k.divs, k.funs, k.adds + k.muls + k.divs + k.funs, k.assigns, temps);
}

int main(int argc, char** argv) {
  uint32_t target = argc > 1 ? (uint32_t)strtoul(argv[1], NULL, 10) : 100000;
  sym_expr** out = malloc(MAXOUT * sizeof *out);
  sym_expr** again = malloc(MAXOUT * sizeof *again);
  sym_expr** der = malloc(4 * (size_t)MAXOUT * sizeof *der);
  sym_expr** all = malloc(5 * (size_t)MAXOUT * sizeof *all);
  if (!out || !again || !der || !all) return 1;
  sym_ctx* c = NULL;
  FILE* la = fopen("/proc/loadavg", "r");
  double load = -1;
  if (la) {
    if (fscanf(la, "%lf", &load) != 1) load = -1;
    fclose(la);
  }
  printf("load average at start: %.2f\n\n", load);

  printf("| %-44s | %9s | %8s | %10s |\n", "stage", "nodes", "cpu ms", "nodes/s");
  printf("|%s|%s|%s|%s|\n", "----------------------------------------------", "-----------",
         "----------", "------------");

  /* (1) interning: fresh, then the same construction again (all hits) */
  int npoly = 0, n = 0;
  double best = 1e300, t0, t1;
  for (int rep = 0; rep < 3; rep++) {
    sym_ctx_free(c);
    c = sym_ctx_new();
    t0 = cpu_ms();
    n = build_set(c, target, &npoly, out);
    best = minf(best, cpu_ms() - t0);
  }
  uint32_t built = sym_node_count(c);
  row("intern: build the set (new nodes)", built, best);
  t0 = cpu_ms();
  int n2 = build_set(c, 0, &npoly, again);
  t1 = cpu_ms();
  int same = n2 == n && sym_node_count(c) == built;
  for (int i = 0; same && i < n; i++) same = out[i] == again[i];
  row(same ? "intern: build again (all hash-cons hits)" : "intern: build again (MISMATCH)", built,
      t1 - t0);
  uint32_t live = dag_size(c, n, out);

  /* (2) differentiation of every output w.r.t. four symbols */
  sym_expr* wrt[4] = {sym_symbol(c, SYM_COORD, 0, NULL), sym_symbol(c, SYM_COORD, 5, NULL),
                      sym_symbol(c, SYM_COORD, 11, NULL), sym_symbol(c, SYM_SPEED, 3, NULL)};
  uint32_t before = sym_node_count(c);
  t0 = cpu_ms();
  int nd = 0;
  for (int w = 0; w < 4; w++)
    for (int i = 0; i < n; i++) der[nd++] = sym_diff(c, out[i], wrt[w]);
  t1 = cpu_ms();
  uint32_t dnew = sym_node_count(c) - before;
  row("diff: 4 symbols x all outputs (input nodes)", 4.0 * live, t1 - t0);
  row("diff: (new nodes created)", dnew, t1 - t0);

  /* (3) tapes: outputs alone, and outputs with their derivatives */
  int na = 0;
  for (int i = 0; i < n; i++) all[na++] = out[i];
  for (int i = 0; i < nd; i++) all[na++] = der[i];
  uint32_t live_all = dag_size(c, na, all);
  tape_run to = run_tape(c, n, out, 1), tn = run_tape(c, n, out, 0);
  tape_run ta = run_tape(c, na, all, 1), tb = run_tape(c, na, all, 0);
  row("tape build, outputs (pair CSE on)", live, to.build_ms);
  row("tape build, outputs (pair CSE off)", live, tn.build_ms);
  row("sym_count, outputs (pair CSE on)", live, to.count_ms);
  row("tape print, outputs", live, to.print_ms);
  row("tape build, outputs + derivatives (CSE on)", live_all, ta.build_ms);
  row("tape build, outputs + derivatives (CSE off)", live_all, tb.build_ms);
  row("sym_count, outputs + derivatives (CSE on)", live_all, ta.count_ms);
  row("tape print, outputs + derivatives", live_all, ta.print_ms);
  if (sym_error(c)) printf("error: %s\n", sym_error(c));

  printf("\nset: %d outputs (%d rotation-chain entries, %d trig polynomials), %d derivatives\n", n,
         CHAINS * 12, npoly, nd);
  printf(
      "nodes: %u in the context after building, %u reachable from the outputs, %u with the "
      "derivatives; %u in the context at the end\n",
      built, live, live_all, sym_node_count(c));
  printf("C text: %zu bytes (outputs), %zu bytes (outputs + derivatives)\n", to.bytes, ta.bytes);
  printf("memory: sym_bytes %.1f MB, peak RSS %.1f MB\n\n", sym_bytes(c) / 1048576.0,
         peak_rss_kb() / 1024.0);

  printf("| %-28s | %7s | %7s | %6s | %6s | %7s | %7s | %7s |\n", "op counts", "adds", "muls",
         "divs", "funs", "total", "assigns", "temps");
  printf(
      "|------------------------------|---------|---------|--------|--------|---------|-----"
      "----|---------|\n");
  counts_line("outputs, pair CSE off", tn.k, tn.temps);
  counts_line("outputs, pair CSE on", to.k, to.temps);
  counts_line("outputs + derivs, CSE off", tb.k, tb.temps);
  counts_line("outputs + derivs, CSE on", ta.k, ta.temps);
  long so = (tn.k.adds + tn.k.muls + tn.k.divs + tn.k.funs) -
            (to.k.adds + to.k.muls + to.k.divs + to.k.funs);
  long sa = (tb.k.adds + tb.k.muls + tb.k.divs + tb.k.funs) -
            (ta.k.adds + ta.k.muls + ta.k.divs + ta.k.funs);
  printf(
      "\npairwise CSE saves %ld ops on the outputs (%.1f%%), %ld on outputs + derivatives "
      "(%.1f%%)\n",
      so, 100.0 * so / (double)(tn.k.adds + tn.k.muls + tn.k.divs + tn.k.funs), sa,
      100.0 * sa / (double)(tb.k.adds + tb.k.muls + tb.k.divs + tb.k.funs));

  sym_ctx_free(c);
  free(out);
  free(again);
  free(der);
  free(all);
  return 0;
}
