/* emit/cgen: model.c from the formalism's equations, through sym/tape */
#define _POSIX_C_SOURCE 200809L
#include "emit/cgen.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "emit/modeldesc.h"

/* how leaves are spelt in the generated functions */
typedef struct {
  int n;            /* dofs: u_i is x[n + i] */
  const int* cmap;  /* constant index -> position in c[] */
} names;

static void leaf_name(void* ud, base_buf* b, const sym_expr* s) {
  const names* nm = ud;
  switch (s->fn) {
    case SYM_COORD: base_buf_printf(b, "x[%d]", s->index); break;
    case SYM_SPEED: base_buf_printf(b, "x[%d]", nm->n + s->index); break;
    case SYM_PARAM: base_buf_printf(b, "p[%d]", s->index); break;
    case SYM_INPUT: base_buf_printf(b, "in[%d]", s->index); break;
    case SYM_TIME: base_buf_puts(b, "t"); break;
    case SYM_CONST: base_buf_printf(b, "c[%d]", nm->cmap ? nm->cmap[s->index] : s->index); break;
    case SYM_SEED: base_buf_printf(b, "s[%d]", s->index); break;
    default: base_buf_printf(b, "/* unexpected symbol %s */ 0.0", s->name); break;
  }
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

static void print_tape(base_buf* out, sym_ctx* ctx, int n, sym_expr* const* es,
                       const char* target_fmt, int offset, names* nm, sym_opcount* count) {
  char** targets = malloc((size_t)(n ? n : 1) * sizeof *targets);
  for (int i = 0; i < n; i++) {
    char buf[64];
    snprintf(buf, sizeof buf, target_fmt, i + offset);
    targets[i] = strdup(buf);
  }
  sym_tape* t = sym_tape_build(ctx, n, es);
  if (t) {
    sym_tape_print_c(out, t, (const char* const*)targets, leaf_name, nm, 2);
    if (count) *count = sym_tape_count(t);
    sym_tape_free(t);
  }
  for (int i = 0; i < n; i++) free(targets[i]);
  free(targets);
}

/* the 2n derivative expressions (q', u') */
static sym_expr** derivative_exprs(const mb_system* s) {
  sym_expr** d = malloc((size_t)(2 * s->n + 1) * sizeof *d);
  for (int i = 0; i < s->n; i++) {
    d[i] = s->qdot[i];
    d[s->n + i] = s->udot[i];
  }
  return d;
}

sym_opcount emit_count_derivatives(const mb_system* s) {
  sym_expr** d = derivative_exprs(s);
  sym_opcount c = sym_count(s->ctx, 2 * s->n, d);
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

static void c_string(base_buf* out, const char* s) {
  base_buf_putc(out, '"');
  for (; *s; s++) {
    if (*s == '"' || *s == '\\') base_buf_putc(out, '\\');
    base_buf_putc(out, *s);
  }
  base_buf_putc(out, '"');
}

static void unused(base_buf* out, const char* names_list) {
  base_buf_printf(out, "  %s\n", names_list);
}

/* seeds of the directional derivatives: s[j] for state j, s[nx + k] for input k */
typedef struct {
  int n, nx;
} seeds;

static sym_expr* seed_of(void* ud, sym_ctx* ctx, sym_expr* sym) {
  const seeds* sd = ud;
  switch (sym->fn) {
    case SYM_COORD: return sym_symbol(ctx, SYM_SEED, sym->index, NULL);
    case SYM_SPEED: return sym_symbol(ctx, SYM_SEED, sd->n + sym->index, NULL);
    case SYM_INPUT: return sym_symbol(ctx, SYM_SEED, sd->nx + sym->index, NULL);
    default: return NULL;
  }
}

/* Jacobians by forward-mode differentiation of the equations: a tangent function computes the
 * directional derivative along a seed (exact, and about three times the cost of the function),
 * and the dense Jacobian is one tangent evaluation per column. Unlike a symbolic entry per
 * Jacobian element, the code stays proportional to the model's own. */
static void tangent_and_jacobian(base_buf* out, sym_ctx* ctx, const char* fname, int ne,
                                 sym_expr* const* es, const char* jx, const char* ju,
                                 const seeds* sd, int ni, names* nm) {
  sym_expr** d = malloc((size_t)(ne + 1) * sizeof *d);
  sym_jvp(ctx, ne, es, seed_of, (void*)sd, d);
  const char* args = "double t, const double* x, const double* p, const double* c, const double* in";
  base_buf_printf(out, "KF_RARELY_RUN static void %s(%s, const double* s, double* ds) {\n", fname,
                  args);
  base_buf_puts(out, "  (void)t;\n  (void)x;\n  (void)p;\n  (void)c;\n  (void)in;\n  (void)s;\n  (void)ds;\n");
  print_tape(out, ctx, ne, d, "ds[%d]", 0, nm, NULL);
  base_buf_puts(out, "}\n\n");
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

base_code emit_model_body(base_buf* out, base_diags* diags, const mb_system* s, emit_vartable* t,
                          emit_cgen_stats* stats) {
  sym_ctx* ctx = s->ctx;
  const mdl_model* m = s->model;
  int n = s->n, nx = 2 * n, np = m->nparams, ni = m->ninputs, ny = m->noutputs;
  emit_cgen_stats st;
  memset(&st, 0, sizeof st);
  sym_expr** dx = derivative_exprs(s);
  /* tangents first: they may introduce constants and conditions too */
  seeds sd = {n, nx};
  sym_expr** tdx = malloc((size_t)(nx + 1) * sizeof *tdx);
  sym_expr** ty = malloc((size_t)(ny + 1) * sizeof *ty);
  sym_jvp(ctx, nx, dx, seed_of, &sd, tdx);
  sym_jvp(ctx, ny, s->outputs, seed_of, &sd, ty);
  if (sym_error(ctx)) {
    base_error(diags, BASE_ERR_MATH, (base_loc){m->file, 0, 0}, "%s", sym_error(ctx));
    return BASE_ERR_MATH;
  }

  /* constants and event indicators reachable from everything emitted */
  uint32_t cap = sym_node_count(ctx) + 1;
  walk w = {calloc(cap, 1), malloc(cap * sizeof(sym_expr*)), 0, malloc(cap * sizeof(sym_expr*)), 0};
  for (int i = 0; i < nx; i++) walk_rec(&w, dx[i]);
  for (int i = 0; i < ny; i++) walk_rec(&w, s->outputs[i]);
  for (int i = 0; i < nx; i++) walk_rec(&w, tdx[i]);
  for (int i = 0; i < ny; i++) walk_rec(&w, ty[i]);
  int nconst_sym = sym_symbols_of_kind(ctx, SYM_CONST, NULL, 0);
  int* cmap = calloc((size_t)nconst_sym + 1, sizeof *cmap);
  /* constants in order of their index, which is an order in which each depends on earlier ones */
  sym_expr** cdefs = malloc((size_t)(w.nconsts + 1) * sizeof *cdefs);
  {
    char* used = calloc((size_t)nconst_sym + 1, 1);
    for (int k = 0; k < w.nconsts; k++) used[w.consts[k]->index] = 1;
    sym_expr** all = malloc((size_t)(nconst_sym + 1) * sizeof *all);
    sym_symbols_of_kind(ctx, SYM_CONST, all, nconst_sym);
    int nc = 0;
    for (int k = 0; k < nconst_sym; k++) {
      if (!used[all[k]->index]) continue;
      cmap[all[k]->index] = nc;
      cdefs[nc++] = sym_expand_interm(ctx, all[k]->def);
    }
    st.nc = nc;
    free(used);
    free(all);
  }
  st.nz = w.nconds;
  t->n_event_indicators = st.nz;
  names nm = {n, cmap};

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
                "#endif\n\n");
  base_buf_printf(out,
                  "const int kf_nx = %d;\nconst int kf_np = %d;\nconst int kf_ni = %d;\n"
                  "const int kf_ny = %d;\nconst int kf_nc = %d;\nconst int kf_nz = %d;\n\n",
                  nx, np, ni, ny, st.nc, st.nz);
  base_buf_puts(out, "const char kf_model_name[] = ");
  c_string(out, m->name);
  base_buf_puts(out, ";\n");
  double* v = calloc((size_t)(nx + np + ni + 1), sizeof *v);
  for (int i = 0; i < n; i++) {
    v[i] = m->q_start ? m->q_start[i] : 0.0;
    v[n + i] = m->u_start ? m->u_start[i] : 0.0;
  }
  print_doubles(out, "kf_x_start", nx, v);
  for (int i = 0; i < n; i++) {
    v[i] = mdl_state_nominal(m, 0, i);
    v[n + i] = mdl_state_nominal(m, 1, i);
  }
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
  unused(out, "(void)p;\n  (void)c;");
  print_tape(out, ctx, st.nc, cdefs, "c[%d]", 0, &nm, &st.constants);
  base_buf_printf(out, "  for (int k = 0; k < %d; k++)\n    if (!isfinite(c[k])) return 1;\n",
                  st.nc);
  base_buf_puts(out, "  return 0;\n}\n\n");

  const char* args = "double t, const double* x, const double* p, const double* c, const double* in";
  const char* voids = "(void)t;\n  (void)x;\n  (void)p;\n  (void)c;\n  (void)in;";
  base_buf_printf(out, "/* kinematical equations (q') and the solved dynamical equations (u') */\n");
  base_buf_printf(out, "void kf_derivatives(%s, double* dx) {\n", args);
  unused(out, voids);
  print_tape(out, ctx, nx, dx, "dx[%d]", 0, &nm, &st.derivatives);
  base_buf_puts(out, "}\n\n");

  base_buf_printf(out, "void kf_outputs(%s, double* y) {\n", args);
  unused(out, voids);
  print_tape(out, ctx, ny, s->outputs, "y[%d]", 0, &nm, &st.outputs);
  base_buf_puts(out, "}\n\n");

  base_buf_puts(out, "/* one indicator per condition of a piecewise if: it changes sign at the switch */\n");
  base_buf_printf(out, "void kf_event_indicators(%s, double* z) {\n", args);
  unused(out, voids);
  base_buf_puts(out, "  (void)z;\n");
  print_tape(out, ctx, st.nz, w.conds, "z[%d]", 0, &nm, NULL);
  base_buf_puts(out, "}\n\n");

  tangent_and_jacobian(out, ctx, "tangent_derivatives", nx, dx, "dfdx", "dfdin", &sd, ni, &nm);
  tangent_and_jacobian(out, ctx, "tangent_outputs", ny, s->outputs, "dydx", "dydin", &sd, ni, &nm);

  /* ModelStructure: the states, inputs and parameters each unknown reaches in the DAG */
  int nhit = nx > np ? nx : np;
  if (ni > nhit) nhit = ni;
  char* hit = calloc((size_t)nhit + 1, 1);
  int* deps = malloc((size_t)(nx + ni + np + 1) * sizeof *deps);
  static const int kinds[4] = {SYM_COORD, SYM_SPEED, SYM_INPUT, SYM_PARAM};
  for (int which = 0; which < 2; which++) {
    int ne = which == 0 ? nx : ny;
    sym_expr** es = which == 0 ? dx : s->outputs;
    for (int i = 0; i < ne; i++) {
      int nd = 0;
      for (int k = 0; k < 4; k++) {
        memset(hit, 0, (size_t)nhit + 1);
        memset(w.seen, 0, cap);
        reach_rec(es[i], w.seen, kinds[k], hit);
        int cnt = kinds[k] == SYM_INPUT ? ni : kinds[k] == SYM_PARAM ? np : n;
        int base = kinds[k] == SYM_COORD ? 0 : kinds[k] == SYM_SPEED ? n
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
  free(tdx);
  free(ty);
  free(dx);
  if (stats) *stats = st;
  return BASE_OK;
}

base_code emit_model_c(base_buf* out, base_diags* diags, const mb_system* s, emit_vartable* t,
                       char guid[39], emit_cgen_stats* stats) {
  base_buf body = {0};
  base_code rc = emit_model_body(&body, diags, s, t, stats);
  if (rc != BASE_OK) {
    base_buf_free(&body);
    return rc;
  }
  emit_guid(guid, body.data, body.len);
  base_buf_printf(out,
                  "/* model.c -- equations of motion of the model '%s' (%s),\n"
                  " * generated by %s with Sayers' vector/dyadic formalism on Kane's method.\n"
                  " * Implements templates/kf_model.h. Do not edit: regenerate from the model. */\n",
                  s->model->name, s->model->file ? s->model->file : "?", t->generation_tool);
  base_buf_puts(out, "const char kf_guid[] = \"");
  base_buf_puts(out, guid);
  base_buf_puts(out, "\";\n");
  base_buf_puts(out, body.data);
  base_buf_free(&body);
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
  char name[200], desc[300];
  for (int i = 0; i < s->n; i++) {
    const mdl_dof* d = &m->dofs[i];
    snprintf(name, sizeof name, "q_%s", d->name);
    snprintf(desc, sizeof desc, "generalized coordinate: %s of body %s", d->is_rotation ? "rotation" : "translation",
             m->bodies[d->body].name);
    int iv = emit_vartable_add_state(t, name, d->is_rotation ? "rad" : "m", desc,
                                     m->q_start ? m->q_start[i] : 0.0);
    if (iv >= 0) emit_vartable_set_nominal(t, iv, mdl_state_nominal(m, 0, i));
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
