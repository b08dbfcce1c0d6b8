/* emit/cgen: model.c from the formalism's equations, through sym/tape */
#define _POSIX_C_SOURCE 200809L
#include "emit/cgen.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "emit/modeldesc.h"

/* how leaves are spelt in the generated functions: by the enum constant of their position,
 * x[X_q_theta], p[P_m], in[IN_T], c[C_P3] (the constant's name in equations.txt), as the FMI
 * Reference FMUs name their variables */
typedef struct {
  const mdl_model* m;
  int n;           /* dofs */
  int nq;          /* coordinates: q_k is x[k], u_i is x[nq + i] */
  const int* cmap; /* constant index -> position in c[] */
  const char* const* cnames; /* position in c[] -> the constant's name */
  struct seg_list* segs;     /* where model.c splits into parts (below) */
} names;

/* A large model.c is compiled in parts, side by side: `kanefmu build` compiles it once per part
 * with -DKF_PART=k, each compile seeing the whole file but optimising only its part's pieces
 * (the compiler's time is in optimisation, not parsing). The text is recorded as segments:
 * common (declarations every part needs: macros, enums, prototypes), part one's (definitions
 * that must exist once: tables, wrappers) and pieces of split functions, which go to parts in
 * order, PART_STMTS statements to a part. Without KF_PART the file is the whole model, as any
 * other compiler of the sources sees it. */
enum { PART_STMTS = 6000 };
typedef enum { SEG_COMMON, SEG_ONE, SEG_PIECE } seg_kind;
typedef struct {
  size_t end; /* the segment is out[previous end, end) */
  seg_kind kind;
  int stmts;
} seg;
typedef struct seg_list {
  seg* v;
  int n, cap;
  int failed;
} seg_list;

/* closes the text written since the last mark as a segment of this kind */
static void seg_mark(seg_list* l, const base_buf* out, seg_kind kind, int stmts) {
  if (!l) return;
  size_t start = l->n ? l->v[l->n - 1].end : 0;
  if (out->len == start) return;
  if (l->n == l->cap) {
    int cap = l->cap ? 2 * l->cap : 64;
    seg* v = realloc(l->v, (size_t)cap * sizeof *v);
    if (!v) {
      l->failed = 1;
      return;
    }
    l->v = v;
    l->cap = cap;
  }
  l->v[l->n++] = (seg){out->len, kind, stmts};
}

/* the parts: 1 when the pieces' statements fit one part, and then the text as written */
static int seg_parts(const seg_list* l) {
  long total = 0;
  for (int i = 0; i < l->n; i++)
    if (l->v[i].kind == SEG_PIECE) total += l->v[i].stmts;
  return total > PART_STMTS ? (int)((total + PART_STMTS - 1) / PART_STMTS) : 1;
}

/* the text with each part's segments inside #if guards (nparts > 1) */
static void seg_assemble(base_buf* dst, const char* text, const seg_list* l, int nparts) {
  base_buf_printf(dst,
                  "/* compiled in %d parts side by side by kanefmu build (-DKF_PART=1..%d, each "
                  "part's pieces\n * optimised by one compiler); without KF_PART this file is the "
                  "whole model */\n",
                  nparts, nparts);
  long cum = 0;
  int open = 0; /* the part whose #if is open, 0 none */
  size_t start = 0;
  for (int i = 0; i < l->n; i++) {
    const seg* g = &l->v[i];
    int part = 0;
    if (g->kind == SEG_ONE) part = 1;
    if (g->kind == SEG_PIECE) {
      part = 1 + (int)(cum / PART_STMTS);
      if (part > nparts) part = nparts;
      cum += g->stmts;
    }
    if (part != open && open) base_buf_printf(dst, "#endif /* KF_PART %d */\n", open);
    if (part != open && part) base_buf_printf(dst, "#if !defined(KF_PART) || KF_PART == %d\n", part);
    open = part;
    base_buf_printf(dst, "%.*s", (int)(g->end - start), text + start);
    start = g->end;
  }
  if (open) base_buf_printf(dst, "#endif /* KF_PART %d */\n", open);
}

static int is_ident_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
}

static int is_identifier(const char* s) {
  if (!s || !*s || (*s >= '0' && *s <= '9')) return 0;
  for (; *s; s++)
    if (!is_ident_char(*s)) return 0;
  return 1;
}

/* "X_q_theta" for state i (q_k, then u_i); a number when the name is no C identifier */
static void state_name(base_buf* b, const names* nm, int i) {
  const char* name = i < nm->nq ? nm->m->coords[i].name : nm->m->dofs[i - nm->nq].name;
  if (is_identifier(name))
    base_buf_printf(b, i < nm->nq ? "X_%s" : "X_u_%s", name);
  else
    base_buf_printf(b, "%d", i);
}

static void indexed_name(base_buf* b, const char* prefix, const char* name, int i) {
  if (is_identifier(name))
    base_buf_printf(b, "%s%s", prefix, name);
  else
    base_buf_printf(b, "%d", i);
}

static void leaf_name(void* ud, base_buf* b, const sym_expr* s) {
  const names* nm = ud;
  switch (s->fn) {
    case SYM_COORD:
    case SYM_SPEED:
      base_buf_puts(b, "x[");
      state_name(b, nm, s->fn == SYM_COORD ? s->index : nm->nq + s->index);
      base_buf_putc(b, ']');
      break;
    case SYM_PARAM:
      base_buf_puts(b, "p[");
      indexed_name(b, "P_", nm->m->params[s->index].name, s->index);
      base_buf_putc(b, ']');
      break;
    case SYM_INPUT:
      base_buf_puts(b, "in[");
      indexed_name(b, "IN_", nm->m->inputs[s->index].name, s->index);
      base_buf_putc(b, ']');
      break;
    case SYM_TIME: base_buf_puts(b, "t"); break;
    case SYM_CONST:
      base_buf_puts(b, "c[");
      indexed_name(b, "C_", s->name, nm->cmap[s->index]);
      base_buf_putc(b, ']');
      break;
    case SYM_SEED: /* the direction: s[state], then s[2n + input] */
      base_buf_puts(b, "s[");
      if (s->index < nm->nq + nm->n)
        state_name(b, nm, s->index);
      else
        base_buf_printf(b, "%d", s->index);
      base_buf_putc(b, ']');
      break;
    default: base_buf_printf(b, "/* unexpected symbol %s */ 0.0", s->name); break;
  }
}

static void free_targets(char** t, int n) {
  for (int i = 0; t && i < n; i++) free(t[i]);
  free(t);
}

/* "array[name]" targets, one per output of a tape; free with free_targets */
typedef void (*target_name_fn)(base_buf* b, const names* nm, int i);
static char** make_targets(const char* array, int n, target_name_fn fn, const names* nm) {
  char** t = calloc((size_t)(n ? n : 1), sizeof *t);
  for (int i = 0; t && i < n; i++) {
    base_buf b = {0};
    base_buf_printf(&b, "%s[", array);
    fn(&b, nm, i);
    base_buf_putc(&b, ']');
    t[i] = b.data;
    if (b.failed || !b.data) {
      base_buf_free(&b);
      t[i] = NULL;
      free_targets(t, i);
      return NULL; /* out of memory: the caller marks its output failed */
    }
  }
  return t;
}

static void output_name(base_buf* b, const names* nm, int i) {
  indexed_name(b, "Y_", nm->m->outputs[i].name, i);
}

static void const_name(base_buf* b, const names* nm, int i) {
  indexed_name(b, "C_", nm->cnames[i], i);
}

static void number_name(base_buf* b, const names* nm, int i) {
  (void)nm;
  base_buf_printf(b, "%d", i);
}

/* enum { PREFIX_name = k, ... } for the names that are C identifiers */
static void print_enum(base_buf* out, const char* what, const char* prefix, int n,
                       const char* const* nms) {
  int any = 0;
  for (int i = 0; i < n; i++) any |= is_identifier(nms[i]);
  if (!any) return;
  base_buf_printf(out, "/* positions in %s */\nenum {\n", what);
  for (int i = 0; i < n; i++)
    if (is_identifier(nms[i])) base_buf_printf(out, "  %s%s = %d,\n", prefix, nms[i], i);
  base_buf_puts(out, "};\n\n");
}

/* ---- walking the DAG: constants used, conditions of ifs ---- */
typedef struct {
  char* seen;
  sym_expr** consts;
  int nconsts;
  sym_expr** conds;
  int nconds;
} walk;

static void walk_rec(walk* w, sym_expr* e) {
  if (e->kind == SYM_NUM || w->seen[e->id]) return;
  w->seen[e->id] = 1;
  if (e->kind == SYM_SYMBOL) {
    if (e->fn == SYM_CONST) {
      walk_rec(w, e->def);
      w->consts[w->nconsts++] = e;
    } else if (e->def) {
      walk_rec(w, e->def);
    }
    return;
  }
  for (uint32_t i = 0; i < e->n; i++) walk_rec(w, e->args[i]);
  if (e->kind == SYM_IF) {
    /* one event indicator per distinct condition */
    for (int k = 0; k < w->nconds; k++)
      if (w->conds[k] == e->args[0]) return;
    w->conds[w->nconds++] = e->args[0];
  }
}

/* free symbols of kind `kind` reachable from e, as a 0/1 array by index */
static void reach_rec(sym_expr* e, char* seen, int kind, char* hit) {
  if (e->kind == SYM_NUM || seen[e->id]) return;
  seen[e->id] = 1;
  if (e->kind == SYM_SYMBOL) {
    if (e->fn == kind) hit[e->index] = 1;
    if (e->def) reach_rec(e->def, seen, kind, hit);
    return;
  }
  for (uint32_t i = 0; i < e->n; i++) reach_rec(e->args[i], seen, kind, hit);
}

/* labels of DAG nodes by id ("M[2][5]"), appended as comments to the statements computing them */
typedef struct {
  char** text;
  uint32_t cap;
} labels;

static void note_label(void* ud, base_buf* b, const sym_expr* e) {
  const labels* lb = ud;
  if (lb && e->id < lb->cap && lb->text[e->id]) base_buf_printf(b, " /* %s */", lb->text[e->id]);
}

static void print_tape_notes(base_buf* out, sym_ctx* ctx, int n, sym_expr* const* es,
                             const char* array, target_name_fn target, names* nm,
                             sym_opcount* count, const labels* lb) {
  char** targets = make_targets(array, n, target, nm);
  sym_tape* t = targets ? sym_tape_build(ctx, n, es) : NULL;
  if (t) {
    sym_tape_print_c_notes(out, t, (const char* const*)targets, leaf_name, nm, 2,
                           lb ? note_label : NULL, (void*)lb);
    if (count) *count = sym_tape_count(t);
    sym_tape_free(t);
  } else {
    out->failed = 1;
  }
  free_targets(targets, n);
}

static void print_tape(base_buf* out, sym_ctx* ctx, int n, sym_expr* const* es, const char* array,
                       target_name_fn target, names* nm, sym_opcount* count) {
  print_tape_notes(out, ctx, n, es, array, target, nm, count, NULL);
}

/* "M[6][7]" on the node e (and, for an intermediate, its definition); equal entries are one
 * node: "M[6][7], M[7][7]" */
static void set_label(labels* lb, sym_expr* h, const char* fmt, int i, int j) {
  for (int k = 0; k < 2 && h && h->kind != SYM_NUM;
       k++, h = h->kind == SYM_SYMBOL ? h->def : NULL) {
    if (h->id >= lb->cap) continue;
    base_buf b = {0};
    if (lb->text[h->id]) base_buf_printf(&b, "%s, ", lb->text[h->id]);
    base_buf_printf(&b, fmt, i, j);
    free(lb->text[h->id]);
    lb->text[h->id] = b.data;
  }
}

/* the quantities of Step 3 that equations.txt lists, by the names it gives them: the mass
 * matrix entries M[i][j] and the force array f[i] (1-based, model order), and the factors L and
 * 1/D of the solve (rows and columns named by the dofs, in the elimination order), as they
 * appear in the hoisted equations */
static labels step3_labels(const mb_system* s) {
  if (s->formulation != MB_FORM_KANE || !s->M || !s->f) return (labels){NULL, 0};
  int n = s->n, ne = n * n + n + n + n * n;
  sym_expr** e = malloc((size_t)(ne + 1) * sizeof *e);
  if (!e) return (labels){NULL, 0};
  int k = 0;
  for (int i = 0; i < n * n; i++) e[k++] = s->M[i];
  for (int i = 0; i < n; i++) e[k++] = s->f[i];
  for (int i = 0; i < n; i++) e[k++] = s->invD ? s->invD[i] : s->f[i];
  for (int i = 0; i < n * n; i++) e[k++] = s->L ? s->L[i] : s->f[0];
  sym_hoist_consts(s->ctx, ne, e, e);
  labels lb = {NULL, sym_node_count(s->ctx) + 1};
  lb.text = calloc(lb.cap, sizeof *lb.text);
  if (!lb.text) {
    free(e);
    return (labels){NULL, 0};
  }
  sym_expr **M = e, **f = e + n * n, **invD = f + n, **L = invD + n;
  for (int i = 0; i < n; i++)
    for (int j = i; j < n; j++)
      if (!sym_is_zero(M[i * n + j])) set_label(&lb, M[i * n + j], "M[%d][%d]", i + 1, j + 1);
  for (int i = 0; i < n; i++) set_label(&lb, f[i], "f[%d]%.0d", i + 1, 0);
  for (int i = 0; i < n && s->order && s->invD && s->L; i++) {
    set_label(&lb, invD[i], "1/D[%d]%.0d", s->order[i] + 1, 0);
    for (int j = 0; j < i; j++)
      set_label(&lb, L[i * n + j], "L[%d][%d]", s->order[i] + 1, s->order[j] + 1);
  }
  free(e);
  return lb;
}

static void free_labels(labels* lb) {
  for (uint32_t i = 0; lb->text && i < lb->cap; i++) free(lb->text[i]);
  free(lb->text);
}

/* the nq + n derivative expressions (q', u'), their parameter-only parts named as constants so
 * that kf_constants computes them once, not every step */
static sym_expr** derivative_exprs(const mb_system* s) {
  sym_expr** d = malloc((size_t)(s->nq + s->n + 1) * sizeof *d);
  for (int i = 0; d && i < s->nq; i++) d[i] = s->qdot[i];
  for (int i = 0; d && i < s->n; i++) d[s->nq + i] = s->udot[i];
  sym_hoist_consts(s->ctx, s->nq + s->n, d, d);
  return d;
}

/* kf_derivatives' body with the section comments of equations.txt: the tape computes each q'
 * (Step 2) as soon as all it needs is there and before any u', so everything up to the last q'
 * is kinematics, and the rest the dynamics of Step 3 */
static void derivative_sections(base_buf* out, const base_buf* body, const mb_system* s,
                                const names* nm, int first) {
  const char* text = body->data ? body->data : "";
  base_buf last = {0};
  base_buf_puts(&last, "  dx[");
  state_name(&last, nm, s->nq - 1);
  base_buf_puts(&last, "] = ");
  const char* at = s->nq ? strstr(text, last.data) : NULL;
  const char* split = at ? strchr(at, '\n') : NULL;
  base_buf_free(&last);
  if (s->n && first) base_buf_puts(out, "  /* kinematical equations (Step 2): q' = S^-1 v */\n");
  if (!split) {
    base_buf_puts(out, text);
    return;
  }
  split++;
  base_buf_printf(out, "%.*s", (int)(split - text), text);
  if (s->formulation == MB_FORM_KANE && s->order) {
    base_buf_printf(out,
                    "  /* dynamical equations (Step 3): the mass matrix M (Eqs. 43, 44) and the force array f\n"
                    "   * (Eq. 46) down the tree, %s = L D L^T in the elimination order",
                    s->ncomb ? "T^T M T" : "M");
    for (int i = 0; i < s->n; i++) base_buf_printf(out, " %d", s->order[i] + 1);
    base_buf_puts(out, s->ncomb ? ",\n   * then u' = T L^-T D^-1 L^-1 T^T f, T the speeds combined (equations.txt lists\n"
                                  "   * them, M and f) */\n"
                                : ",\n   * then u' = L^-T D^-1 L^-1 f; equations.txt lists M and f */\n");
  } else if (s->formulation == MB_FORM_MIXED) {
    base_buf_puts(out,
                  "  /* dynamical equations (Step 3): each subtree under N by Kane's mass matrix or by\n"
                  "   * the articulated-body algorithm, the leaner mix (equations.txt names which) */\n");
  } else {
    base_buf_puts(out,
                  "  /* dynamical equations (Step 3) by the articulated-body algorithm: articulated\n"
                  "   * inertias and bias forces from the leaves inwards, then u' from the root outwards\n"
                  "   * (src/mb/recursive.c) */\n");
  }
  base_buf_puts(out, split);
}

sym_opcount emit_count_derivatives(const mb_system* s) {
  sym_expr** d = derivative_exprs(s);
  sym_opcount c;
  memset(&c, 0, sizeof c);
  if (d) c = sym_count(s->ctx, s->nq + s->n, d);
  free(d);
  return c;
}

static void print_doubles(base_buf* out, const char* decl, int n, const double* v) {
  base_buf_printf(out, "const double %s[] = {", decl);
  if (!n) base_buf_puts(out, "0.0");
  for (int i = 0; i < n; i++) {
    if (i) base_buf_puts(out, ", ");
    base_buf_double(out, v[i]);
  }
  base_buf_puts(out, "};\n");
}

/* text inside a C block comment: "*" "/" would end it (and what follows would be compiled), so
 * it is written "*\/"; control characters become '?' */
static void comment_text(base_buf* out, const char* s) {
  for (; *s; s++) {
    unsigned char ch = (unsigned char)*s;
    base_buf_putc(out, ch < 0x20 || ch == 0x7f ? '?' : (char)ch);
    if (ch == '*' && s[1] == '/') base_buf_putc(out, '\\');
  }
}

static void c_string(base_buf* out, const char* s) {
  base_buf_putc(out, '"');
  for (; *s; s++) {
    if (*s == '"' || *s == '\\') base_buf_putc(out, '\\');
    base_buf_putc(out, *s);
  }
  base_buf_putc(out, '"');
}

/* whether the C text names `id` as a whole identifier outside its comments */
static int mentions(const char* text, const char* id) {
  size_t n = strlen(id);
  for (const char* p = text; p && *p;) {
    if (p[0] == '/' && p[1] == '*') {
      const char* end = strstr(p + 2, "*/");
      p = end ? end + 2 : NULL;
    } else if (!strncmp(p, id, n) && !(p > text && is_ident_char(p[-1])) && !is_ident_char(p[n])) {
      return 1;
    } else {
      p++;
    }
  }
  return 0;
}

/* a function body, after `(void)` for exactly the arguments (of the NULL-terminated list) that
 * it does not use */
static void put_body(base_buf* out, const char* const* args, const base_buf* body) {
  for (int i = 0; args[i]; i++)
    if (!mentions(body->data, args[i])) base_buf_printf(out, "  (void)%s;\n", args[i]);
  if (body->data) base_buf_puts(out, body->data);
  if (body->failed) out->failed = 1;
}

/* Long functions are split into pieces of at most PIECE_STMTS statements, each its own
 * (not inlined) function, so that the compiler's time stays proportional to the code: its
 * optimisers are superlinear in the size of one function (a 50-link chain's kf_derivatives of
 * 7000 statements took most of a minute at -O2). Values a later piece needs pass through a
 * scratch array on the caller's stack. */
enum { PIECE_STMTS = 400 };

typedef struct {
  const char* attr;              /* qualifiers before the return type, e.g. "static" or "" */
  int hot;                       /* KF_HOT on the function, or on its pieces when it has them */
  const char* pattr;             /* qualifiers of the pieces (which are static) */
  const char* name;              /* function name */
  const char* params;            /* parameter list, without parentheses */
  const char* const* argn;       /* the parameters' names, NULL-terminated */
  const char* out;               /* the output array's name */
  target_name_fn target;         /* names of the output array's elements */
  const labels* lb;              /* comments on the statements, or NULL */
  const mb_system* sections;     /* kf_derivatives: the section comments of equations.txt */
} fn_sig;

/* one function (or its pieces and the function calling them) computing es into f->out */
static void emit_split_fn(base_buf* out, sym_ctx* ctx, const fn_sig* f, int n, sym_expr* const* es,
                          names* nm, sym_opcount* count) {
  char** targets = make_targets(f->out, n, f->target, nm);
  sym_tape* t = targets ? sym_tape_build(ctx, n, es) : NULL;
  if (!t) out->failed = 1; /* reported by emit_model_body */
  int nst = t ? sym_tape_nstmts(t) : 0;
  int npieces = nst > PIECE_STMTS ? (nst + PIECE_STMTS - 1) / PIECE_STMTS : 1;
  if (t && count) *count = sym_tape_count(t);
  sym_note_fn note = f->lb ? note_label : NULL;
  const char* const* tg = (const char* const*)targets;
  int* bounds = npieces > 1 ? malloc((size_t)(npieces + 1) * sizeof *bounds) : NULL;
  int* slot = npieces > 1 ? malloc((size_t)(sym_tape_ntemps(t) + 1) * sizeof *slot) : NULL;
  int nslots = 0;
  if (npieces > 1 && (!bounds || !slot)) out->failed = 1;
  if (npieces > 1 && bounds && slot) {
    for (int i = 0; i <= npieces; i++) bounds[i] = (int)((long)nst * i / npieces);
    nslots = sym_tape_slots(t, npieces, bounds, slot);
    if (nslots < 0) out->failed = 1;
  }
  seg_mark(nm->segs, out, SEG_ONE, 0); /* what came before: a comment on the function */
  if (npieces == 1 || out->failed) {
    base_buf_printf(out, "%s%s%svoid %s(%s) {\n", f->hot ? "KF_HOT " : "", f->attr,
                    *f->attr ? " " : "", f->name, f->params);
    base_buf body = {0};
    if (t && !out->failed)
      sym_tape_print_c_notes(&body, t, tg, leaf_name, nm, 2, note, (void*)f->lb);
    if (f->sections) {
      base_buf sec = {0};
      derivative_sections(&sec, &body, f->sections, nm, 1);
      put_body(out, f->argn, &sec);
      base_buf_free(&sec);
    } else {
      put_body(out, f->argn, &body);
    }
    base_buf_free(&body);
    base_buf_puts(out, "}\n\n");
  } else {
    int na = 0;
    while (f->argn[na]) na++;
    const char* pargn[16];
    for (int i = 0; i < na && i < 14; i++) pargn[i] = f->argn[i];
    pargn[na < 14 ? na : 14] = "kf_w";
    pargn[(na < 14 ? na : 14) + 1] = NULL;
    /* the pieces have external linkage (hidden by the build's -fvisibility): the parts of a
     * model.c compiled in parts call each other's */
    /* declared without KF_HOT: GCC makes a dispatcher wherever it sees target_clones, and one
     * in a part that does not define the piece would call clones it cannot see */
    for (int i = 0; i < npieces; i++)
      base_buf_printf(out, "%s%sKF_PIECE void %s_part%d(%s, double* restrict kf_w);\n", f->pattr,
                      *f->pattr ? " " : "", f->name, i, f->params);
    base_buf_puts(out, "\n");
    seg_mark(nm->segs, out, SEG_COMMON, 0);
    for (int i = 0; i < npieces; i++) {
      base_buf_printf(out, "/* %s, part %d of %d */\n", f->name, i + 1, npieces);
      base_buf_printf(out, "%s%s%sKF_PIECE void %s_part%d(%s, double* restrict kf_w) {\n",
                      f->hot ? "KF_HOT " : "", f->pattr, *f->pattr ? " " : "", f->name, i,
                      f->params);
      base_buf body = {0};
      sym_tape_print_c_range(&body, t, tg, leaf_name, nm, 2, bounds[i], bounds[i + 1], slot,
                             "kf_w", note, (void*)f->lb);
      if (f->sections) {
        base_buf sec = {0};
        derivative_sections(&sec, &body, f->sections, nm, i == 0);
        base_buf_free(&body);
        body = sec;
      }
      put_body(out, pargn, &body);
      base_buf_free(&body);
      base_buf_puts(out, "}\n\n");
      seg_mark(nm->segs, out, SEG_PIECE, bounds[i + 1] - bounds[i]);
    }
    base_buf_printf(out, "%s%svoid %s(%s) {\n  double kf_w[%d];\n", f->attr, *f->attr ? " " : "",
                    f->name, f->params, nslots > 0 ? nslots : 1);
    for (int i = 0; i < npieces; i++) {
      base_buf_printf(out, "  %s_part%d(", f->name, i);
      for (int k = 0; f->argn[k]; k++) base_buf_printf(out, "%s, ", f->argn[k]);
      base_buf_puts(out, "kf_w);\n");
    }
    base_buf_puts(out, "}\n\n");
  }
  seg_mark(nm->segs, out, SEG_ONE, 0);
  free(bounds);
  free(slot);
  sym_tape_free(t);
  free_targets(targets, n);
}

/* seeds of the directional derivatives: s[j] for state j, s[nx + k] for input k */
typedef struct {
  int nq, nx;
} seeds;

static sym_expr* seed_of(void* ud, sym_ctx* ctx, sym_expr* sym) {
  const seeds* sd = ud;
  switch (sym->fn) {
    case SYM_COORD: return sym_symbol(ctx, SYM_SEED, sym->index, NULL);
    case SYM_SPEED: return sym_symbol(ctx, SYM_SEED, sd->nq + sym->index, NULL);
    case SYM_INPUT: return sym_symbol(ctx, SYM_SEED, sd->nx + sym->index, NULL);
    default: return NULL;
  }
}

/* Jacobians by forward-mode differentiation of the equations: a tangent function computes the
 * directional derivative along a seed (exact, and about three times the cost of the function),
 * and the dense Jacobian is one tangent evaluation per column. Unlike a symbolic entry per
 * Jacobian element, the code stays proportional to the model's own. */
static void tangent_and_jacobian(base_buf* out, sym_ctx* ctx, const char* fname, int ne,
                                 sym_expr* const* es, target_name_fn target, const char* jx,
                                 const char* ju, const seeds* sd, int ni, names* nm,
                                 sym_opcount* count) {
  sym_expr** d = malloc((size_t)(ne + 1) * sizeof *d);
  if (!d) {
    out->failed = 1; /* reported by emit_model_body */
    return;
  }
  sym_jvp(ctx, ne, es, seed_of, (void*)sd, d);
  sym_hoist_consts(ctx, ne, d, d);
  const char* args = "double t, const double* x, const double* p, const double* c, const double* in";
  base_buf_printf(out,
                  "/* ds = the directional derivative of kf_%s along s (states, then inputs), by\n"
                  " * forward-mode differentiation of the same equations; kf_jac_%s takes one\n"
                  " * direction per column */\n",
                  fname + 8, fname + 8);
  static const char* const targn[] = {"t", "x", "p", "c", "in", "s", "ds", NULL};
  char params[160];
  snprintf(params, sizeof params, "%s, const double* s, double* ds", args);
  fn_sig sig = {"KF_RARELY_RUN static", 0, "KF_RARELY_RUN", fname, params, targn, "ds", target,
                NULL, NULL};
  emit_split_fn(out, ctx, &sig, ne, d, nm, count);
  int nv = sd->nx + ni;
  base_buf_printf(out,
                  "void kf_jac_%s(%s, double* %s, double* %s) {\n"
                  "  double s[%d] = {0};\n"
                  "  for (int j = 0; j < %d; j++) {\n"
                  "    s[j] = 1.0;\n"
                  "    %s(t, x, p, c, in, s, j < %d ? %s + %d * j : %s + %d * (j - %d));\n"
                  "    s[j] = 0.0;\n"
                  "  }\n}\n\n",
                  fname + 8, args, jx, ju, nv > 0 ? nv : 1, ne > 0 ? nv : 0, fname, sd->nx, jx, ne,
                  ju, ne, sd->nx);
  free(d);
}

/* the margin (kf_margins) below which the runtime warns: sin 5 deg, so a 1-2-3 sequence warns
 * within 5 deg of q2 = +-90 deg */
#define MARGIN_LOW 0.087155742747658166

/* kf_project (Euler parameters back to unit norm) and kf_margins (distances of 3-angle joints
 * to their singular attitudes), with what the runtime logs for each margin */
static void state_checks(base_buf* out, sym_ctx* ctx, const mb_system* s, names* nm) {
  const mdl_model* m = s->model;
  base_buf_puts(out,
                "/* after a completed step: each joint's Euler parameters back to unit norm where it has\n"
                " * drifted by more than tol (the equations use e/|e|, so this only keeps the numbers\n"
                " * scaled); returns 1 when x changed */\n"
                "int kf_project(double* x, double tol) {\n  int changed = 0;\n");
  int any = 0;
  for (int b = 0; b < m->nbodies; b++) {
    if (!m->bodies[b].euler) continue;
    int k0 = m->dof_coord[m->bodies[b].rot_dof[0]];
    char e[4][160];
    for (int k = 0; k < 4; k++) {
      base_buf xb = {0};
      state_name(&xb, nm, k0 + k);
      snprintf(e[k], sizeof e[k], "x[%s]", xb.data ? xb.data : "0");
      base_buf_free(&xb);
    }
    base_buf_puts(out, "  { /* body ");
    comment_text(out, m->bodies[b].name);
    base_buf_puts(out, " */\n    const double n = sqrt(");
    for (int k = 0; k < 4; k++) base_buf_printf(out, "%s%s * %s", k ? " + " : "", e[k], e[k]);
    base_buf_puts(out, ");\n    if (n > 0.0 && fabs(n - 1.0) > tol) {\n");
    for (int k = 0; k < 4; k++) base_buf_printf(out, "      %s /= n;\n", e[k]);
    base_buf_puts(out, "      changed = 1;\n    }\n  }\n");
    any = 1;
  }
  if (!any) base_buf_puts(out, "  (void)x;\n  (void)tol;\n");
  base_buf_puts(out, "  return changed;\n}\n\n");

  base_buf_printf(out, "const int kf_nm = %d;\nconst double kf_margin_low = %.17g;\n", s->nsing,
                  MARGIN_LOW);
  base_buf_puts(out, "const char* const kf_margin_what[] = {\n");
  for (int k = 0; k < s->nsing; k++) {
    const mdl_body* b = &m->bodies[s->sing_body[k]];
    const char *a = m->dofs[b->rot_dof[0]].name, *q2 = m->dofs[b->rot_dof[1]].name,
               *c = m->dofs[b->rot_dof[2]].name;
    int proper = b->rot_axes[0] == b->rot_axes[2];
    char text[600];
    snprintf(text, sizeof text,
             "the angles q_%s q_%s q_%s of body '%s' (axes %d %d %d) are within 5 deg of their "
             "singular attitude q_%s = %s, where q_%s' and q_%s' grow without bound; "
             "coordinates=\"euler\" has no singularity",
             a, q2, c, b->name, b->rot_axes[0], b->rot_axes[1], b->rot_axes[2], q2,
             proper ? "0 or 180 deg" : "+-90 deg", a, c);
    base_buf_puts(out, "    ");
    c_string(out, text);
    base_buf_puts(out, ",\n");
  }
  base_buf_puts(out, "    0};\n");
  base_buf_puts(out, "/* 0 at the singular attitude of each 3-angle joint, 1 farthest from it */\n"
                     "void kf_margins(const double* x, double* m) {\n");
  base_buf body = {0};
  print_tape(&body, ctx, s->nsing, s->sing, "m", number_name, nm, NULL);
  put_body(out, (const char* const[]){"x", "m", NULL}, &body);
  base_buf_free(&body);
  base_buf_puts(out, "}\n\n");
}

base_code emit_model_body(base_buf* out, base_diags* diags, const mb_system* s, emit_vartable* t,
                          emit_cgen_stats* stats) {
  sym_ctx* ctx = s->ctx;
  const mdl_model* m = s->model;
  int n = s->n, nq = s->nq, nx = nq + n, np = m->nparams, ni = m->ninputs, ny = m->noutputs;
  emit_cgen_stats st;
  memset(&st, 0, sizeof st);
  sym_expr** dx = derivative_exprs(s);
  sym_expr** ys = malloc((size_t)(ny + 1) * sizeof *ys);
  /* tangents first: they may introduce constants and conditions too */
  seeds sd = {nq, nx};
  sym_expr** tdx = malloc((size_t)(nx + 1) * sizeof *tdx);
  sym_expr** ty = malloc((size_t)(ny + 1) * sizeof *ty);
  if (!dx || !ys || !tdx || !ty) {
    free(dx);
    free(ys);
    free(tdx);
    free(ty);
    return base_error(diags, BASE_ERR_MEMORY, (base_loc){m->file, 0, 0},
                      "cannot write the generated C: %s", base_oom_message());
  }
  sym_hoist_consts(ctx, ny, s->outputs, ys);
  sym_jvp(ctx, nx, dx, seed_of, &sd, tdx);
  sym_jvp(ctx, ny, ys, seed_of, &sd, ty);
  sym_hoist_consts(ctx, nx, tdx, tdx);
  sym_hoist_consts(ctx, ny, ty, ty);
  if (sym_error(ctx)) {
    base_error(diags, BASE_ERR_MATH, (base_loc){m->file, 0, 0}, "%s", sym_error(ctx));
    return BASE_ERR_MATH;
  }

  /* constants and event indicators reachable from everything emitted */
  uint32_t cap = sym_node_count(ctx) + 1;
  walk w = {calloc(cap, 1), malloc(cap * sizeof(sym_expr*)), 0, malloc(cap * sizeof(sym_expr*)), 0};
  if (!w.seen || !w.consts || !w.conds) {
    free(w.seen);
    free(w.consts);
    free(w.conds);
    free(dx);
    free(tdx);
    free(ty);
    return base_error(diags, BASE_ERR_MEMORY, (base_loc){m->file, 0, 0},
                      "cannot write the generated C: %s", base_oom_message());
  }
  for (int i = 0; i < nx; i++) walk_rec(&w, dx[i]);
  for (int i = 0; i < ny; i++) walk_rec(&w, ys[i]);
  for (int i = 0; i < nx; i++) walk_rec(&w, tdx[i]);
  for (int i = 0; i < ny; i++) walk_rec(&w, ty[i]);
  int nconst_sym = sym_symbols_of_kind(ctx, SYM_CONST, NULL, 0);
  int* cmap = calloc((size_t)nconst_sym + 1, sizeof *cmap);
  /* constants in order of their index, which is an order in which each depends on earlier ones */
  sym_expr** cdefs = malloc((size_t)(w.nconsts + 1) * sizeof *cdefs);
  const char** cnames = malloc((size_t)(w.nconsts + 1) * sizeof *cnames);
  char* used = calloc((size_t)nconst_sym + 1, 1);
  sym_expr** all = malloc((size_t)(nconst_sym + 1) * sizeof *all);
  double* v = calloc((size_t)(nx + np + ni + 1), sizeof *v);
  if (!cmap || !cdefs || !cnames || !used || !all || !v) {
    free(cmap), free(cdefs), free(cnames), free(used), free(all), free(v);
    free(w.seen), free(w.consts), free(w.conds);
    free(dx), free(tdx), free(ty), free(ys);
    return base_error(diags, BASE_ERR_MEMORY, (base_loc){m->file, 0, 0},
                      "cannot write the generated C: %s", base_oom_message());
  }
  {
    for (int k = 0; k < w.nconsts; k++) used[w.consts[k]->index] = 1;
    sym_symbols_of_kind(ctx, SYM_CONST, all, nconst_sym);
    int nc = 0;
    for (int k = 0; k < nconst_sym; k++) {
      if (!used[all[k]->index]) continue;
      cmap[all[k]->index] = nc;
      cnames[nc] = all[k]->name;
      cdefs[nc++] = sym_expand_interm(ctx, all[k]->def);
    }
    st.nc = nc;
    free(used);
    free(all);
  }
  st.nz = w.nconds;
  t->n_event_indicators = st.nz;
  seg_list segs = {0};
  names nm = {m, n, nq, cmap, cnames, &segs};
  /* written to raw, then into out as one text or in parts (seg_assemble) */
  base_buf* final = out;
  base_buf raw = {0};
  out = &raw;

  /* sizes and tables */
  base_buf_puts(out, "#include <math.h>\n\n#include \"kf_model.h\"\n\n");
  base_buf_puts(out,
                "static inline double kf_sign(double x) { return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0); }\n\n"
                "/* the tangent (Jacobian) code runs rarely; optimised for size it compiles in half the\n"
                " * time, which dominates the build of a large model */\n"
                "#if defined(__GNUC__) && !defined(__clang__)\n"
                "#define KF_RARELY_RUN __attribute__((optimize(\"Os\")))\n"
                "#else\n"
                "#define KF_RARELY_RUN\n"
                "#endif\n"
                "/* the derivative code is compiled twice on x86-64 Linux, for AVX and for the baseline,\n"
                " * and the loader picks one by the CPU (GNU ifunc): the same IEEE operations in the same\n"
                " * order (AVX alone has no FMA), so both give the same bits; AVX's three-operand form\n"
                " * saves the register copies. GCC only: clang 14 names the dispatcher of an external\n"
                " * function kf_derivatives.ifunc, not kf_derivatives. -DKF_NO_CLONES: the baseline */\n"
                "#if defined(__x86_64__) && defined(__linux__) && defined(__GLIBC__) && \\\n"
                "    !defined(KF_NO_CLONES) && !defined(__clang__) && __GNUC__ >= 8\n"
                "#define KF_HOT __attribute__((target_clones(\"avx\", \"default\")))\n"
                "#else\n"
                "#define KF_HOT\n"
                "#endif\n"
                "/* pieces of a long function stay functions of their own (bounded compile time) */\n"
                "#if defined(__GNUC__)\n"
                "#define KF_PIECE __attribute__((noinline))\n"
                "#else\n"
                "#define KF_PIECE\n"
                "#endif\n\n");
  seg_mark(&segs, out, SEG_COMMON, 0);
  base_buf_printf(out,
                  "const int kf_nx = %d;\nconst int kf_np = %d;\nconst int kf_ni = %d;\n"
                  "const int kf_ny = %d;\nconst int kf_nc = %d;\nconst int kf_nz = %d;\n\n",
                  nx, np, ni, ny, st.nc, st.nz);
  seg_mark(&segs, out, SEG_ONE, 0);
  {
    const char** nms = calloc((size_t)(nx + np + ni + ny + 1), sizeof *nms);
    base_buf* xn = calloc((size_t)nx + 1, sizeof *xn);
    for (int i = 0; i < nx; i++) {
      if (i < nq)
        base_buf_puts(&xn[i], m->coords[i].name);
      else
        base_buf_printf(&xn[i], "u_%s", m->dofs[i - nq].name);
      nms[i] = xn[i].data;
    }
    print_enum(out, "x[] (states) and dx[] (their derivatives)", "X_", nx, nms);
    for (int i = 0; i < nx; i++) base_buf_free(&xn[i]);
    free(xn);
    for (int k = 0; k < np; k++) nms[k] = m->params[k].name;
    print_enum(out, "p[] (parameters)", "P_", np, nms);
    for (int k = 0; k < ni; k++) nms[k] = m->inputs[k].name;
    print_enum(out, "in[] (inputs)", "IN_", ni, nms);
    for (int k = 0; k < ny; k++) nms[k] = m->outputs[k].name;
    print_enum(out, "y[] (outputs)", "Y_", ny, nms);
    print_enum(out, "c[] (parameter-only subexpressions, named as in equations.txt)", "C_", st.nc,
               cnames);
    free(nms);
  }
  seg_mark(&segs, out, SEG_COMMON, 0);
  base_buf_puts(out, "const char kf_model_name[] = ");
  c_string(out, m->name);
  base_buf_puts(out, ";\n");
  for (int i = 0; i < nq; i++) v[i] = m->coord_start ? m->coord_start[i] : 0.0;
  for (int i = 0; i < n; i++) v[nq + i] = m->u_start ? m->u_start[i] : 0.0;
  print_doubles(out, "kf_x_start", nx, v);
  for (int i = 0; i < nq; i++) v[i] = m->coord_nominal ? m->coord_nominal[i] : 1.0;
  for (int i = 0; i < n; i++) v[nq + i] = mdl_state_nominal(m, 1, i);
  print_doubles(out, "kf_x_nominal", nx, v);
  base_buf_printf(out, "const double kf_default_tolerance = %.17g;\n", m->tolerance);
  for (int k = 0; k < np; k++) v[k] = m->params[k].value;
  print_doubles(out, "kf_p_start", np, v);
  for (int k = 0; k < ni; k++) v[k] = m->inputs[k].start;
  print_doubles(out, "kf_in_start", ni, v);
  free(v);
  base_buf_puts(out, "const char* const kf_real_names[] = {\n");
  for (int i = 0; i < t->nvars; i++) {
    const emit_var* var = &t->vars[i];
    if (var->type != EMIT_REAL || var->kind == EMIT_KIND_SETTING || var->kind == EMIT_KIND_OTHER)
      continue;
    base_buf_puts(out, "    ");
    c_string(out, var->name);
    base_buf_puts(out, ",\n");
  }
  base_buf_puts(out, "    0};\n\n");

  /* constants */
  base_buf_puts(out, "/* parameter-only subexpressions, recomputed when a parameter changes */\n");
  base_buf_puts(out, "int kf_constants(const double* p, double* c) {\n");
  base_buf body = {0};
  print_tape(&body, ctx, st.nc, cdefs, "c", const_name, &nm, &st.constants);
  if (st.nc)
    base_buf_printf(&body, "  for (int k = 0; k < %d; k++)\n    if (!isfinite(c[k])) return 1;\n",
                    st.nc);
  put_body(out, (const char* const[]){"p", "c", NULL}, &body);
  base_buf_puts(out, "  return 0;\n}\n\n");

  const char* args = "double t, const double* x, const double* p, const double* c, const double* in";
  static const char* const dx_args[] = {"t", "x", "p", "c", "in", "dx", NULL};
  static const char* const y_args[] = {"t", "x", "p", "c", "in", "y", NULL};
  const char* const z_args[] = {"t", "x", "p", "c", "in", "z", NULL};
  base_buf_printf(out, "/* the state derivatives: q' from the kinematical equations, u' from the "
                       "dynamical ones */\n");
  char params_dx[160], params_y[160];
  snprintf(params_dx, sizeof params_dx, "%s, double* dx", args);
  snprintf(params_y, sizeof params_y, "%s, double* y", args);
  labels lb = step3_labels(s);
  fn_sig sig_dx = {"", 1, "", "kf_derivatives", params_dx, dx_args, "dx", state_name,
                   lb.text ? &lb : NULL, s};
  emit_split_fn(out, ctx, &sig_dx, nx, dx, &nm, &st.derivatives);
  free_labels(&lb);

  base_buf_puts(out, "/* the outputs of the model file, in its order */\n");
  fn_sig sig_y = {"", 0, "", "kf_outputs", params_y, y_args, "y", output_name, NULL, NULL};
  emit_split_fn(out, ctx, &sig_y, ny, ys, &nm, &st.outputs);

  base_buf_puts(out, "/* one indicator per condition of a piecewise if: it changes sign at the switch */\n");
  base_buf_printf(out, "void kf_event_indicators(%s, double* z) {\n", args);
  base_buf_free(&body);
  print_tape(&body, ctx, st.nz, w.conds, "z", number_name, &nm, &st.events);
  put_body(out, z_args, &body);
  base_buf_free(&body);
  base_buf_puts(out, "}\n\n");

  state_checks(out, ctx, s, &nm);

  tangent_and_jacobian(out, ctx, "tangent_derivatives", nx, dx, state_name, "dfdx", "dfdin", &sd,
                       ni, &nm, &st.tangent_derivatives);
  tangent_and_jacobian(out, ctx, "tangent_outputs", ny, ys, output_name, "dydx", "dydin", &sd, ni,
                       &nm, &st.tangent_outputs);

  /* ModelStructure: the states, inputs and parameters each unknown reaches in the DAG */
  int nhit = nx > np ? nx : np;
  if (ni > nhit) nhit = ni;
  char* hit = calloc((size_t)nhit + 1, 1);
  int* deps = malloc((size_t)(nx + ni + np + 1) * sizeof *deps);
  static const int kinds[4] = {SYM_COORD, SYM_SPEED, SYM_INPUT, SYM_PARAM};
  for (int which = 0; which < 2 && hit && deps; which++) {
    int ne = which == 0 ? nx : ny;
    sym_expr** es = which == 0 ? dx : ys;
    for (int i = 0; i < ne; i++) {
      int nd = 0;
      for (int k = 0; k < 4; k++) {
        memset(hit, 0, (size_t)nhit + 1);
        memset(w.seen, 0, cap);
        reach_rec(es[i], w.seen, kinds[k], hit);
        int cnt = kinds[k] == SYM_INPUT ? ni : kinds[k] == SYM_PARAM ? np
                : kinds[k] == SYM_COORD ? nq : n;
        int base = kinds[k] == SYM_COORD ? 0 : kinds[k] == SYM_SPEED ? nq
                 : kinds[k] == SYM_PARAM ? 2 * nx : 2 * nx + np;
        for (int j = 0; j < cnt; j++)
          if (hit[j]) deps[nd++] = base + j;
      }
      int var = which == 0 ? nx + i : 2 * nx + np + ni + i;
      emit_vartable_set_deps(t, var, nd, deps);
    }
  }
  free(hit);
  free(deps);
  free(w.seen);
  free(w.consts);
  free(w.conds);
  free(cmap);
  free(cdefs);
  free(cnames);
  free(tdx);
  free(ty);
  free(ys);
  free(dx);
  seg_mark(&segs, out, SEG_ONE, 0);
  st.nparts = segs.failed ? 1 : seg_parts(&segs);
  if (st.nparts > 1)
    seg_assemble(final, raw.data, &segs, st.nparts);
  else if (raw.data)
    base_buf_puts(final, raw.data);
  if (raw.failed || segs.failed) final->failed = 1;
  free(segs.v);
  base_buf_free(&raw);
  out = final;
  if (stats) *stats = st;
  if (out->failed || !hit || !deps)
    return base_error(diags, BASE_ERR_MEMORY, (base_loc){m->file, 0, 0},
                      "cannot write the generated C: %s", base_oom_message());
  return BASE_OK;
}

base_code emit_model_c(base_buf* out, base_diags* diags, const mb_system* s, emit_vartable* t,
                       char guid[39], emit_cgen_stats* stats) {
  base_buf body = {0};
  emit_cgen_stats own;
  if (!stats) stats = &own;
  base_code rc = emit_model_body(&body, diags, s, t, stats);
  if (rc != BASE_OK) {
    base_buf_free(&body);
    return rc;
  }
  emit_guid(guid, body.data, body.len);
  int parts = stats->nparts;
  base_buf_puts(out, "/* model.c -- equations of motion of the model '");
  comment_text(out, s->model->name);
  base_buf_puts(out, "' (");
  comment_text(out, s->model->file ? s->model->file : "?");
  base_buf_puts(out, "),\n * generated by ");
  comment_text(out, t->generation_tool);
  base_buf_puts(out,
                " with Sayers' vector/dyadic formalism on Kane's method.\n"
                " * Implements templates/kf_model.h. Do not edit: regenerate from the model. */\n");
  if (parts > 1) base_buf_puts(out, "#if !defined(KF_PART) || KF_PART == 1\n");
  base_buf_puts(out, "const char kf_guid[] = \"");
  base_buf_puts(out, guid);
  base_buf_puts(out, "\";\n");
  if (parts > 1) base_buf_puts(out, "#endif\n");
  base_buf_puts(out, body.data);
  base_buf_free(&body);
  if (out->failed)
    return base_error(diags, BASE_ERR_MEMORY, (base_loc){s->model->file, 0, 0},
                      "cannot write the generated C: %s", base_oom_message());
  return BASE_OK;
}

void emit_vartable_for_model(emit_vartable* t, base_arena* arena, const mb_system* s,
                             const char* version) {
  const mdl_model* m = s->model;
  emit_vartable_init(t, arena, m->name, NULL, version);
  t->description = m->description && m->description[0] ? m->description : NULL;
  t->has_experiment = m->has_experiment;
  t->start_time = m->start_time;
  t->stop_time = m->stop_time;
  t->tolerance = m->tolerance;
  t->step_size = m->step_size;
  t->needs_completed_step = s->nsing > 0;
  char name[200], desc[300];
  for (int k = 0; k < s->nq; k++) {
    const mdl_coord* q = &m->coords[k];
    const mdl_dof* d = &m->dofs[q->dof];
    if (q->euler >= 0)
      snprintf(desc, sizeof desc,
               "generalized coordinate: Euler parameter e%d of body %s (the attitude is that of "
               "e/|e|)", q->euler, m->bodies[d->body].name);
    else
      snprintf(desc, sizeof desc, "generalized coordinate: %s of body %s",
               d->is_rotation ? "rotation" : "translation", m->bodies[d->body].name);
    int iv = emit_vartable_add_state(t, q->name, q->euler >= 0 ? NULL : d->is_rotation ? "rad" : "m",
                                     desc, m->coord_start ? m->coord_start[k] : 0.0);
    if (iv >= 0) emit_vartable_set_nominal(t, iv, m->coord_nominal ? m->coord_nominal[k] : 1.0);
  }
  for (int i = 0; i < s->n; i++) {
    const mdl_dof* d = &m->dofs[i];
    const mb_body_info* bi = &s->bodies[d->body];
    const char* what;
    if (d->is_rotation)
      what = bi->rot_cat == MB_ROT_NONRECURSIVE ? "body-axis component of the angular velocity"
                                                 : "rate of the joint rotation";
    else
      what = bi->trans_cat == MB_TR_NONRECURSIVE
                 ? "body-axis component of the composite mass-center velocity"
                 : "rate of the joint translation";
    snprintf(name, sizeof name, "u_%s", d->name);
    snprintf(desc, sizeof desc, "generalized speed: %s of body %s", what, m->bodies[d->body].name);
    int iv = emit_vartable_add_state(t, name, d->is_rotation ? "rad/s" : "m/s", desc,
                                     m->u_start ? m->u_start[i] : 0.0);
    if (iv >= 0) emit_vartable_set_nominal(t, iv, mdl_state_nominal(m, 1, i));
  }
  emit_vartable_add_derivatives(t);
  for (int k = 0; k < m->nparams; k++) {
    const mdl_param* p = &m->params[k];
    emit_vartable_add_parameter(t, p->name, p->unit && p->unit[0] ? p->unit : NULL,
                                p->description && p->description[0] ? p->description : NULL,
                                p->value);
  }
  for (int k = 0; k < m->ninputs; k++) {
    const mdl_input* in = &m->inputs[k];
    emit_vartable_add_input(t, in->name, in->unit && in->unit[0] ? in->unit : NULL,
                            in->description && in->description[0] ? in->description : NULL,
                            in->start);
  }
  for (int k = 0; k < m->noutputs; k++) {
    const mdl_output* o = &m->outputs[k];
    emit_vartable_add_output(t, o->name, o->unit && o->unit[0] ? o->unit : NULL,
                             o->description && o->description[0] ? o->description : NULL);
  }
  emit_vartable_add_runtime_settings(t);
}
