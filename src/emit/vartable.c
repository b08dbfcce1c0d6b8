#include "emit/vartable.h"

#include <ctype.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* how the runtime treats each block, and its own settings, come from the runtime */
#include "kf_model.h"
#include "kf_runtime_info.h"

/* ---- table ---- */
void emit_vartable_init(emit_vartable* t, base_arena* arena, const char* model_name,
                        const char* model_identifier, const char* version) {
  memset(t, 0, sizeof *t);
  t->arena = arena;
  t->model_name = base_arena_strdup(arena, model_name ? model_name : "model");
  t->model_identifier = model_identifier ? base_arena_strdup(arena, model_identifier)
                                         : emit_identifier(arena, t->model_name);
  base_buf b = {0};
  base_buf_printf(&b, "kanefmu %s", version ? version : "unknown");
  t->generation_tool = base_arena_strdup(arena, b.data);
  base_buf_free(&b);
}

static const char* dup_or_null(base_arena* a, const char* s) {
  return s && *s ? base_arena_strdup(a, s) : NULL;
}

int emit_vartable_add(emit_vartable* t, const emit_var* v) {
  if (t->nvars == t->cap) {
    int cap = t->cap ? 2 * t->cap : 32;
    emit_var* vars = base_arena_alloc(t->arena, (size_t)cap * sizeof *vars);
    if (!vars) {
      t->error = 1;
      return -1;
    }
    if (t->nvars) memcpy(vars, t->vars, (size_t)t->nvars * sizeof *vars);
    t->vars = vars;
    t->cap = cap;
  }
  emit_var* d = &t->vars[t->nvars];
  *d = *v;
  d->name = base_arena_strdup(t->arena, v->name ? v->name : "");
  d->unit = dup_or_null(t->arena, v->unit);
  d->description = dup_or_null(t->arena, v->description);
  d->deps = NULL;
  d->ndeps = 0;
  int i = t->nvars++;
  if (v->has_deps) emit_vartable_set_deps(t, i, v->ndeps, v->deps);
  return i;
}

/* the blocks must come in layout order: a helper called after a later block is an error */
static int layout_ok(emit_vartable* t, emit_kind k) {
  for (int i = 0; i < t->nvars; i++)
    if (t->vars[i].kind > k && t->vars[i].kind != EMIT_KIND_OTHER) {
      t->error = 1;
      return 0;
    }
  return 1;
}

static unsigned next_real_vr(const emit_vartable* t) {
  return (unsigned)(2 * t->nx + t->np + t->ni + t->ny);
}

/* causality and variability as the runtime spells them; an unknown spelling marks the table bad */
static void set_block(emit_vartable* t, emit_var* v, const char* causality,
                      const char* variability) {
  if (!emit_causality_parse(&v->causality, causality) ||
      !emit_variability_parse(&v->variability, variability))
    t->error = 1;
}

static emit_var real_var(const char* name, const char* unit, const char* description) {
  emit_var v;
  memset(&v, 0, sizeof v);
  v.name = name;
  v.type = EMIT_REAL;
  v.unit = unit;
  v.description = description;
  v.derivative_of = -1;
  return v;
}

int emit_vartable_add_state(emit_vartable* t, const char* name, const char* unit,
                            const char* description, double start) {
  if (!layout_ok(t, EMIT_KIND_STATE)) return -1;
  emit_var v = real_var(name, unit, description);
  v.vr = (unsigned)t->nx;
  v.kind = EMIT_KIND_STATE;
  set_block(t, &v, KF_STATE_CAUSALITY, KF_STATE_VARIABILITY);
  v.initial = EMIT_INIT_EXACT; /* KF_STATE_INITIAL */
  v.has_start = 1;
  v.start = start;
  int i = emit_vartable_add(t, &v);
  if (i >= 0) t->nx++;
  return i;
}

void emit_vartable_set_nominal(emit_vartable* t, int i, double nominal) {
  if (i < 0 || i >= t->nvars || t->vars[i].kind != EMIT_KIND_STATE) return;
  t->vars[i].has_nominal = 1;
  t->vars[i].nominal = nominal;
}

void emit_vartable_add_derivatives(emit_vartable* t) {
  if (!layout_ok(t, EMIT_KIND_DERIVATIVE)) return;
  int n = t->nvars;
  for (int i = 0; i < n; i++) {
    if (t->vars[i].kind != EMIT_KIND_STATE) continue;
    base_buf name = {0}, desc = {0};
    base_buf_printf(&name, "der(%s)", t->vars[i].name);
    base_buf_printf(&desc, "time derivative of %s", t->vars[i].name);
    emit_var v = real_var(name.data, emit_unit_per_second(t->arena, t->vars[i].unit), desc.data);
    v.vr = t->vars[i].vr + (unsigned)t->nx;
    v.kind = EMIT_KIND_DERIVATIVE;
    set_block(t, &v, KF_DERIVATIVE_CAUSALITY, KF_DERIVATIVE_VARIABILITY);
    v.initial = EMIT_INIT_CALCULATED;
    v.derivative_of = i;
    emit_vartable_add(t, &v);
    base_buf_free(&name);
    base_buf_free(&desc);
  }
}

int emit_vartable_add_parameter(emit_vartable* t, const char* name, const char* unit,
                                const char* description, double start) {
  if (!layout_ok(t, EMIT_KIND_PARAMETER)) return -1;
  emit_var v = real_var(name, unit, description);
  v.vr = next_real_vr(t);
  v.kind = EMIT_KIND_PARAMETER;
  set_block(t, &v, KF_PARAMETER_CAUSALITY, KF_PARAMETER_VARIABILITY);
  v.initial = EMIT_INIT_EXACT;
  v.has_start = 1;
  v.start = start;
  int i = emit_vartable_add(t, &v);
  if (i >= 0) t->np++;
  return i;
}

int emit_vartable_add_input(emit_vartable* t, const char* name, const char* unit,
                            const char* description, double start) {
  if (!layout_ok(t, EMIT_KIND_INPUT)) return -1;
  emit_var v = real_var(name, unit, description);
  v.vr = next_real_vr(t);
  v.kind = EMIT_KIND_INPUT;
  set_block(t, &v, KF_INPUT_CAUSALITY, KF_INPUT_VARIABILITY);
  v.initial = EMIT_INIT_NONE;
  v.has_start = 1;
  v.start = start;
  int i = emit_vartable_add(t, &v);
  if (i >= 0) t->ni++;
  return i;
}

int emit_vartable_add_output(emit_vartable* t, const char* name, const char* unit,
                             const char* description) {
  if (!layout_ok(t, EMIT_KIND_OUTPUT)) return -1;
  emit_var v = real_var(name, unit, description);
  v.vr = next_real_vr(t);
  v.kind = EMIT_KIND_OUTPUT;
  set_block(t, &v, KF_OUTPUT_CAUSALITY, KF_OUTPUT_VARIABILITY);
  v.initial = EMIT_INIT_CALCULATED;
  int i = emit_vartable_add(t, &v);
  if (i >= 0) t->ny++;
  return i;
}

void emit_vartable_add_runtime_settings(emit_vartable* t) {
  if (!layout_ok(t, EMIT_KIND_SETTING)) return;
  /* KF_VR_MAX_STEP is kf_nreal: the first Real value reference after the model's */
  emit_var v = real_var(KF_MAX_STEP_NAME, KF_MAX_STEP_UNIT, KF_MAX_STEP_DESCRIPTION);
  v.vr = next_real_vr(t);
  v.kind = EMIT_KIND_SETTING;
  set_block(t, &v, KF_MAX_STEP_CAUSALITY, KF_MAX_STEP_VARIABILITY);
  v.initial = EMIT_INIT_EXACT;
  v.has_start = 1;
  v.start = KF_MAX_STEP_START;
  v.has_min = 1; /* a negative maximum step means nothing to CVODE */
  v.min = 0.0;
  emit_vartable_add(t, &v);

  v = real_var(KF_SOLVER_NAME, NULL, KF_SOLVER_DESCRIPTION);
  v.type = EMIT_INTEGER;
  v.vr = KF_IVR_SOLVER;
  v.kind = EMIT_KIND_SETTING;
  set_block(t, &v, KF_SOLVER_CAUSALITY, KF_SOLVER_VARIABILITY);
  v.initial = EMIT_INIT_EXACT;
  v.has_start = 1;
  v.start = KF_SOLVER_START;
  v.has_min = v.has_max = 1;
  v.min = atof(KF_SOLVER_MIN_STR);
  v.max = atof(KF_SOLVER_MAX_STR);
  if (emit_vartable_add(t, &v) >= 0) t->n_integer = KF_IVR_SOLVER + 1;
}

static int cmp_int(const void* a, const void* b) {
  int x = *(const int*)a, y = *(const int*)b;
  return (x > y) - (x < y);
}

void emit_vartable_set_deps(emit_vartable* t, int i, int ndeps, const int* deps) {
  if (i < 0 || i >= t->nvars) {
    t->error = 1;
    return;
  }
  emit_var* v = &t->vars[i];
  v->has_deps = 1;
  v->ndeps = 0;
  v->deps = NULL;
  if (ndeps <= 0) return;
  int* d = base_arena_alloc(t->arena, (size_t)ndeps * sizeof *d);
  if (!d) {
    t->error = 1;
    return;
  }
  memcpy(d, deps, (size_t)ndeps * sizeof *d);
  qsort(d, (size_t)ndeps, sizeof *d, cmp_int);
  int n = 0;
  for (int k = 0; k < ndeps; k++)
    if (n == 0 || d[n - 1] != d[k]) d[n++] = d[k];
  v->deps = d;
  v->ndeps = n;
}

int emit_vartable_find(const emit_vartable* t, const char* name) {
  for (int i = 0; i < t->nvars; i++)
    if (strcmp(t->vars[i].name, name) == 0) return i;
  return -1;
}

/* ---- rules of FMI 2.0 (section 2.2.7, table of causality x variability x initial) ---- */
static int legal_combination(emit_causality c, emit_variability v, emit_initial i) {
  int exact = i == EMIT_INIT_EXACT, approx = i == EMIT_INIT_APPROX;
  int calc = i == EMIT_INIT_CALCULATED, none = i == EMIT_INIT_NONE;
  int param_like = v == EMIT_VARI_FIXED || v == EMIT_VARI_TUNABLE;
  int timevar = v == EMIT_VARI_DISCRETE || v == EMIT_VARI_CONTINUOUS;
  switch (c) {
    case EMIT_CAUS_PARAMETER: return param_like && exact;
    case EMIT_CAUS_CALCULATED_PARAMETER: return param_like && (calc || approx);
    case EMIT_CAUS_INPUT: return timevar && none;
    case EMIT_CAUS_OUTPUT:
      return (v == EMIT_VARI_CONSTANT && exact) || (timevar && (calc || exact || approx));
    case EMIT_CAUS_LOCAL:
      return (v == EMIT_VARI_CONSTANT && exact) || (param_like && (calc || approx)) ||
             (timevar && (calc || exact || approx));
    case EMIT_CAUS_INDEPENDENT: return v == EMIT_VARI_CONTINUOUS && none;
  }
  return 0;
}

static int is_state(const emit_vartable* t, int j) {
  for (int i = 0; i < t->nvars; i++)
    if (t->vars[i].derivative_of == j) return 1;
  return 0;
}

/* the unknowns of Initialization Mode, as the InitialUnknowns list defines them */
static int is_initial_unknown(const emit_vartable* t, int i) {
  const emit_var* v = &t->vars[i];
  if (v->causality == EMIT_CAUS_CALCULATED_PARAMETER) return 1;
  int open = v->initial == EMIT_INIT_APPROX || v->initial == EMIT_INIT_CALCULATED;
  if (!open) return 0;
  return v->causality == EMIT_CAUS_OUTPUT || v->derivative_of >= 0 || is_state(t, i);
}

base_code emit_vartable_check(base_diags* diags, const emit_vartable* t) {
  base_loc nowhere = {0};
  if (t->error)
    return base_error(diags, BASE_ERR_INPUT, nowhere,
                      "variable table of '%s': out of memory or blocks added out of order",
                      t->model_name);
  for (int i = 0; i < t->nvars; i++) {
    const emit_var* v = &t->vars[i];
    if (!v->name[0])
      return base_error(diags, BASE_ERR_NAME, nowhere, "variable %d has no name", i + 1);
    for (int j = 0; j < i; j++) {
      if (strcmp(t->vars[j].name, v->name) == 0)
        return base_error(diags, BASE_ERR_NAME, nowhere, "variable name '%s' is used twice",
                          v->name);
      if (t->vars[j].type == v->type && t->vars[j].vr == v->vr)
        return base_error(diags, BASE_ERR_INPUT, nowhere,
                          "variables '%s' and '%s' have the same value reference %u",
                          t->vars[j].name, v->name, v->vr);
    }
    if (!legal_combination(v->causality, v->variability, v->initial))
      return base_error(diags, BASE_ERR_INPUT, nowhere,
                        "variable '%s': causality \"%s\", variability \"%s\" and initial \"%s\" "
                        "are not a combination FMI 2.0 allows",
                        v->name, emit_causality_name(v->causality),
                        emit_variability_name(v->variability),
                        v->initial == EMIT_INIT_NONE ? "(none)" : emit_initial_name(v->initial));
    int need_start = v->initial == EMIT_INIT_EXACT || v->initial == EMIT_INIT_APPROX ||
                     v->causality == EMIT_CAUS_INPUT;
    int forbid_start = v->initial == EMIT_INIT_CALCULATED || v->causality == EMIT_CAUS_INDEPENDENT;
    if (need_start && !v->has_start)
      return base_error(diags, BASE_ERR_INPUT, nowhere, "variable '%s' needs a start value",
                        v->name);
    if (forbid_start && v->has_start)
      return base_error(diags, BASE_ERR_INPUT, nowhere, "variable '%s' must not have a start value",
                        v->name);
    if (v->has_nominal && !(v->nominal > 0.0 && isfinite(v->nominal)))
      return base_error(diags, BASE_ERR_INPUT, nowhere,
                        "variable '%s': nominal is not a positive finite number", v->name);
    if (v->has_start && !isfinite(v->start))
      return base_error(diags, BASE_ERR_INPUT, nowhere, "variable '%s': start value is not finite",
                        v->name);
    if ((v->has_min && v->has_max && v->min > v->max) ||
        (v->has_start && ((v->has_min && v->start < v->min) || (v->has_max && v->start > v->max))))
      return base_error(diags, BASE_ERR_INPUT, nowhere,
                        "variable '%s': start, min and max are inconsistent", v->name);
    if (v->type == EMIT_INTEGER) {
      if (v->variability == EMIT_VARI_CONTINUOUS)
        return base_error(diags, BASE_ERR_TYPE, nowhere,
                          "Integer variable '%s' cannot be continuous", v->name);
      if (v->has_start && v->start != floor(v->start))
        return base_error(diags, BASE_ERR_TYPE, nowhere,
                          "Integer variable '%s' has a non-integral start", v->name);
    }
    if (v->derivative_of >= 0) {
      const emit_var* s = v->derivative_of < t->nvars ? &t->vars[v->derivative_of] : NULL;
      if (!s || s->type != EMIT_REAL || s->variability != EMIT_VARI_CONTINUOUS ||
          v->derivative_of == i || v->type != EMIT_REAL)
        return base_error(diags, BASE_ERR_INPUT, nowhere,
                          "derivative '%s' does not name a continuous Real state", v->name);
    }
    int init_unknown = is_initial_unknown(t, i);
    for (int k = 0; k < v->ndeps; k++) {
      int j = v->deps[k];
      if (j < 0 || j >= t->nvars || j == i)
        return base_error(diags, BASE_ERR_INPUT, nowhere,
                          "variable '%s' depends on variable index %d, which is not a known",
                          v->name, j);
      const emit_var* d = &t->vars[j];
      int known = is_state(t, j) || d->causality == EMIT_CAUS_INPUT ||
                  d->causality == EMIT_CAUS_PARAMETER || d->causality == EMIT_CAUS_INDEPENDENT;
      if (!known)
        return base_error(diags, BASE_ERR_INPUT, nowhere,
                          "variable '%s' depends on '%s', which is not a state, input, "
                          "parameter or the independent variable",
                          v->name, d->name);
      if (init_unknown && is_state(t, j) && d->initial != EMIT_INIT_EXACT)
        return base_error(diags, BASE_ERR_INPUT, nowhere,
                          "initial unknown '%s' depends on state '%s', whose initial value is "
                          "not exact",
                          v->name, d->name);
    }
  }
  return BASE_OK;
}

void emit_vartable_collect_units(emit_vartable* t) {
  int n = 0;
  for (int i = 0; i < t->nvars; i++)
    if (t->vars[i].unit) n++;
  t->units = n ? base_arena_alloc(t->arena, (size_t)n * sizeof *t->units) : NULL;
  t->nunits = 0;
  if (n && !t->units) {
    t->error = 1;
    return;
  }
  for (int i = 0; i < t->nvars; i++) {
    const char* u = t->vars[i].unit;
    if (!u) continue;
    int seen = 0;
    for (int k = 0; k < t->nunits && !seen; k++) seen = strcmp(t->units[k].name, u) == 0;
    if (seen) continue;
    emit_unit* e = &t->units[t->nunits++];
    e->name = u;
    e->has_base = emit_unit_parse(&e->base, u);
  }
}

/* ---- unit strings ---- */
typedef struct {
  const char* sym;
  signed char e[8]; /* kg m s A K mol cd rad */
  double factor;
  int prefixable;
} unit_sym;

static const unit_sym unit_syms[] = {
    {"kg", {1, 0, 0, 0, 0, 0, 0, 0}, 1.0, 0},
    {"g", {1, 0, 0, 0, 0, 0, 0, 0}, 1e-3, 1},
    {"m", {0, 1, 0, 0, 0, 0, 0, 0}, 1.0, 1},
    {"s", {0, 0, 1, 0, 0, 0, 0, 0}, 1.0, 1},
    {"A", {0, 0, 0, 1, 0, 0, 0, 0}, 1.0, 1},
    {"K", {0, 0, 0, 0, 1, 0, 0, 0}, 1.0, 1},
    {"mol", {0, 0, 0, 0, 0, 1, 0, 0}, 1.0, 1},
    {"cd", {0, 0, 0, 0, 0, 0, 1, 0}, 1.0, 1},
    {"rad", {0, 0, 0, 0, 0, 0, 0, 1}, 1.0, 1},
    {"deg", {0, 0, 0, 0, 0, 0, 0, 1}, 0.017453292519943295, 0},
    {"rev", {0, 0, 0, 0, 0, 0, 0, 1}, 6.283185307179586, 0},
    {"min", {0, 0, 1, 0, 0, 0, 0, 0}, 60.0, 0},
    {"h", {0, 0, 1, 0, 0, 0, 0, 0}, 3600.0, 0},
    {"N", {1, 1, -2, 0, 0, 0, 0, 0}, 1.0, 1},
    {"J", {1, 2, -2, 0, 0, 0, 0, 0}, 1.0, 1},
    {"W", {1, 2, -3, 0, 0, 0, 0, 0}, 1.0, 1},
    {"Pa", {1, -1, -2, 0, 0, 0, 0, 0}, 1.0, 1},
    {"Hz", {0, 0, -1, 0, 0, 0, 0, 0}, 1.0, 1},
    {"C", {0, 0, 1, 1, 0, 0, 0, 0}, 1.0, 1},
    {"V", {1, 2, -3, -1, 0, 0, 0, 0}, 1.0, 1},
    {"Ohm", {1, 2, -3, -2, 0, 0, 0, 0}, 1.0, 1},
    {"F", {-1, -2, 4, 2, 0, 0, 0, 0}, 1.0, 1},
    {"T", {1, 0, -2, -1, 0, 0, 0, 0}, 1.0, 1},
    {"Wb", {1, 2, -2, -1, 0, 0, 0, 0}, 1.0, 1},
    {"H", {1, 2, -2, -2, 0, 0, 0, 0}, 1.0, 1},
};

static const struct {
  char c;
  double f;
} unit_prefixes[] = {{'G', 1e9},  {'M', 1e6},  {'k', 1e3},  {'h', 1e2},  {'d', 1e-1},
                     {'c', 1e-2}, {'m', 1e-3}, {'u', 1e-6}, {'n', 1e-9}, {'p', 1e-12}};

typedef struct {
  int e[8];
  double f;
} unit_val;

static const unit_sym* find_sym(const char* s, size_t n) {
  for (size_t i = 0; i < sizeof unit_syms / sizeof unit_syms[0]; i++)
    if (strlen(unit_syms[i].sym) == n && memcmp(unit_syms[i].sym, s, n) == 0) return &unit_syms[i];
  return NULL;
}

static void unit_mul(unit_val* a, const unit_val* b, int sign) {
  for (int k = 0; k < 8; k++) a->e[k] += sign * b->e[k];
  a->f = sign > 0 ? a->f * b->f : a->f / b->f;
}

static int parse_unit_expr(unit_val* out, const char** p);

/* operand [exponent] */
static int parse_unit_factor(unit_val* out, const char** p) {
  const char* s = *p;
  size_t n = 0;
  while (isalpha((unsigned char)s[n])) n++;
  if (n == 0) return 0;
  const unit_sym* u = find_sym(s, n);
  double pf = 1.0;
  if (!u && n > 1) {
    for (size_t i = 0; i < sizeof unit_prefixes / sizeof unit_prefixes[0] && !u; i++) {
      if (s[0] != unit_prefixes[i].c) continue;
      const unit_sym* w = find_sym(s + 1, n - 1);
      if (w && w->prefixable) {
        u = w;
        pf = unit_prefixes[i].f;
      }
    }
  }
  if (!u) return 0;
  s += n;
  int ex = 1;
  if (*s == '+' || *s == '-' || isdigit((unsigned char)*s)) {
    int sign = 1;
    if (*s == '+' || *s == '-') sign = *s++ == '-' ? -1 : 1;
    if (!isdigit((unsigned char)*s)) return 0;
    ex = 0;
    while (isdigit((unsigned char)*s)) {
      ex = 10 * ex + (*s++ - '0');
      if (ex > 99) return 0;
    }
    ex *= sign;
  }
  for (int k = 0; k < 8; k++) out->e[k] = u->e[k] * ex;
  out->f = pow(u->factor * pf, ex);
  *p = s;
  return 1;
}

/* numerator ['/' (factor | '(' expr ')')] */
static int parse_unit_expr(unit_val* out, const char** p) {
  memset(out, 0, sizeof *out);
  out->f = 1.0;
  const char* s = *p;
  if (*s == '1' && !isdigit((unsigned char)s[1])) {
    s++;
  } else {
    for (;;) {
      unit_val f;
      if (!parse_unit_factor(&f, &s)) return 0;
      unit_mul(out, &f, 1);
      if (*s != '.') break;
      s++;
    }
  }
  if (*s == '/') {
    s++;
    unit_val d;
    if (*s == '(') {
      s++;
      if (!parse_unit_expr(&d, &s) || *s != ')') return 0;
      s++;
    } else if (!parse_unit_factor(&d, &s)) {
      return 0;
    }
    unit_mul(out, &d, -1);
  }
  *p = s;
  return 1;
}

int emit_unit_parse(emit_base_unit* out, const char* unit) {
  if (!unit || !*unit) return 0;
  unit_val v;
  const char* p = unit;
  if (!parse_unit_expr(&v, &p) || *p) return 0;
  out->kg = v.e[0];
  out->m = v.e[1];
  out->s = v.e[2];
  out->A = v.e[3];
  out->K = v.e[4];
  out->mol = v.e[5];
  out->cd = v.e[6];
  out->rad = v.e[7];
  out->factor = v.f;
  out->offset = 0.0;
  return 1;
}

const char* emit_unit_per_second(base_arena* a, const char* unit) {
  if (!unit || !*unit || strchr(unit, '(') || strchr(unit, ')')) return NULL;
  base_buf b = {0};
  const char* slash = strchr(unit, '/');
  if (!slash) {
    base_buf_printf(&b, "%s/s", unit);
  } else {
    const char* den = slash + 1;
    size_t nd = strlen(den);
    size_t k = 0;
    while (k < nd && isdigit((unsigned char)den[nd - 1 - k])) k++;
    if (nd - k == 1 && den[0] == 's') {
      /* .../s or .../sN: raise the power of s */
      int ex = k ? atoi(den + 1) : 1;
      base_buf_printf(&b, "%.*ss%d", (int)(den - unit), unit, ex + 1);
    } else {
      base_buf_printf(&b, "%.*s(%s.s)", (int)(den - unit), unit, den);
    }
  }
  const char* r = base_arena_strdup(a, b.data);
  base_buf_free(&b);
  return r;
}

/* ---- names ---- */
const char* emit_identifier(base_arena* a, const char* name) {
  size_t n = name ? strlen(name) : 0;
  char* s = base_arena_alloc(a, n + 2);
  if (!s) return NULL;
  size_t k = 0;
  if (n == 0 || isdigit((unsigned char)name[0])) s[k++] = '_';
  for (size_t i = 0; i < n; i++) {
    unsigned char c = (unsigned char)name[i];
    s[k++] = (char)(isalnum(c) || c == '_' ? c : '_');
  }
  s[k] = 0;
  return s;
}

const char* emit_causality_name(emit_causality c) {
  static const char* const names[] = {"parameter", "calculatedParameter", "input", "output",
                                      "local",     "independent"};
  return (unsigned)c < 6 ? names[c] : "local";
}

const char* emit_variability_name(emit_variability v) {
  static const char* const names[] = {"constant", "fixed", "tunable", "discrete", "continuous"};
  return (unsigned)v < 5 ? names[v] : "continuous";
}

int emit_causality_parse(emit_causality* out, const char* s) {
  for (int c = EMIT_CAUS_PARAMETER; c <= EMIT_CAUS_INDEPENDENT; c++)
    if (strcmp(s, emit_causality_name((emit_causality)c)) == 0) {
      *out = (emit_causality)c;
      return 1;
    }
  return 0;
}

int emit_variability_parse(emit_variability* out, const char* s) {
  for (int v = EMIT_VARI_CONSTANT; v <= EMIT_VARI_CONTINUOUS; v++)
    if (strcmp(s, emit_variability_name((emit_variability)v)) == 0) {
      *out = (emit_variability)v;
      return 1;
    }
  return 0;
}

const char* emit_initial_name(emit_initial i) {
  switch (i) {
    case EMIT_INIT_EXACT: return "exact";
    case EMIT_INIT_APPROX: return "approx";
    case EMIT_INIT_CALCULATED: return "calculated";
    case EMIT_INIT_NONE: break;
  }
  return NULL;
}

/* ---- generated header ---- */
static void put_macro_name(base_buf* out, const char* name) {
  /* der(x) reads better as der_x than der_x_ */
  size_t n = strlen(name);
  if (n > 5 && strncmp(name, "der(", 4) == 0 && name[n - 1] == ')') {
    base_buf_puts(out, "der_");
    name += 4;
    n -= 5;
  }
  for (size_t i = 0; i < n; i++) {
    unsigned char c = (unsigned char)name[i];
    base_buf_putc(out, (char)(isalnum(c) || c == '_' ? c : '_'));
  }
}

void emit_vartable_write_header(base_buf* out, const emit_vartable* t) {
  base_buf_printf(out,
                  "/* %s: value references of model %s.\n * Generated by %s; do not edit. */\n",
                  t->model_identifier, t->model_name, t->generation_tool);
  base_buf_printf(out, "#ifndef KF_VARS_%s_H\n#define KF_VARS_%s_H\n\n", t->model_identifier,
                  t->model_identifier);
  base_buf_printf(out, "#define KF_MODEL_NX %d\n#define KF_MODEL_NP %d\n", t->nx, t->np);
  base_buf_printf(out, "#define KF_MODEL_NI %d\n#define KF_MODEL_NY %d\n", t->ni, t->ny);
  base_buf_printf(out, "#define KF_MODEL_NZ %d\n\n", t->n_event_indicators);
  for (int i = 0; i < t->nvars; i++) {
    const emit_var* v = &t->vars[i];
    base_buf_puts(out, v->type == EMIT_REAL ? "#define KF_VAR_" : "#define KF_IVAR_");
    put_macro_name(out, v->name);
    /* a quoted name may hold the end of a comment */
    base_buf_printf(out, " %uu /* %s */\n", v->vr, strstr(v->name, "*/") ? "" : v->name);
  }
  base_buf_puts(out, "\n#endif\n");
}
