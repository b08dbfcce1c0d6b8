/* emit/vartable: the one variable table that drives value references, the generated header and
 * modelDescription.xml, so the three cannot disagree.
 *
 * The table lists every exposed variable in the order of templates/kf_model.h:
 *
 *   states x | derivatives dx | parameters p | inputs in | outputs y | runtime settings
 *
 * Real value references are the positions in that Real block; the runtime's settings follow
 * (KF_VR_MAX_STEP, a Real, and KF_IVR_SOLVER, an Integer with its own value-reference space).
 * The emitter fills dependency lists from the expression DAG; this module stores them and the
 * writers turn them into 1-based ModelVariables indices.
 */
#ifndef KF_EMIT_VARTABLE_H
#define KF_EMIT_VARTABLE_H

#include "base/base.h"

typedef enum {
  EMIT_REAL,
  EMIT_INTEGER
} emit_type;

typedef enum {
  EMIT_CAUS_PARAMETER,
  EMIT_CAUS_CALCULATED_PARAMETER,
  EMIT_CAUS_INPUT,
  EMIT_CAUS_OUTPUT,
  EMIT_CAUS_LOCAL,
  EMIT_CAUS_INDEPENDENT
} emit_causality;

typedef enum {
  EMIT_VARI_CONSTANT,
  EMIT_VARI_FIXED,
  EMIT_VARI_TUNABLE,
  EMIT_VARI_DISCRETE,
  EMIT_VARI_CONTINUOUS
} emit_variability;

/* EMIT_INIT_NONE writes no `initial` attribute (inputs, the independent variable) */
typedef enum {
  EMIT_INIT_NONE,
  EMIT_INIT_EXACT,
  EMIT_INIT_APPROX,
  EMIT_INIT_CALCULATED
} emit_initial;

/* which block of the kf_model.h layout a variable belongs to */
typedef enum {
  EMIT_KIND_STATE,
  EMIT_KIND_DERIVATIVE,
  EMIT_KIND_PARAMETER,
  EMIT_KIND_INPUT,
  EMIT_KIND_OUTPUT,
  EMIT_KIND_SETTING,
  EMIT_KIND_OTHER
} emit_kind;

typedef struct {
  const char* name; /* structured naming: q_theta, der(q_theta) */
  unsigned vr;      /* value reference, within its base type */
  emit_type type;
  emit_kind kind;
  emit_causality causality;
  emit_variability variability;
  emit_initial initial;
  int has_start;
  double start; /* Real start, or the Integer start (integral) */
  int has_min, has_max;
  double min, max;
  int has_nominal;
  double nominal; /* Real, > 0: states (their absolute tolerance is rtol times it) */
  const char* unit;        /* NULL: none (Real only) */
  const char* description; /* NULL: none */
  int derivative_of;       /* derivatives: table index of the state; -1 otherwise */
  /* outputs, derivatives, initial unknowns: table indices of the states, inputs and parameters
   * the variable depends on. has_deps 0 means "unknown" (the writers then omit the attribute,
   * which the standard reads as "depends on all knowns"); has_deps 1 with ndeps 0 means none. */
  int has_deps;
  int ndeps;
  int* deps;
} emit_var;

/* the exponents of the SI base units of the FMI 2.0 BaseUnit element, with factor and offset */
typedef struct {
  int kg, m, s, A, K, mol, cd, rad;
  double factor, offset;
} emit_base_unit;

typedef struct {
  const char* name;
  int has_base; /* 0: the unit string did not parse; written without BaseUnit */
  emit_base_unit base;
} emit_unit;

typedef struct {
  base_arena* arena; /* owns every string and array of the table; the caller frees it */
  const char* model_name;
  const char* model_identifier; /* a C identifier: the .so name and the FMI modelIdentifier */
  const char* description;      /* NULL: none */
  const char* generation_tool;  /* "kanefmu <version>" */
  int n_event_indicators;
  int needs_completed_step; /* ME: the runtime checks the states at fmi2CompletedIntegratorStep */
  int has_experiment;
  double start_time, stop_time, tolerance, step_size; /* step_size <= 0: not written */

  emit_var* vars;
  int nvars, cap;
  int nx, np, ni, ny; /* block sizes of the kf_model.h layout, as added */
  int n_integer;      /* Integer value references handed out */
  int error;          /* set by a helper on out-of-memory or a call out of layout order */

  emit_unit* units; /* filled by emit_vartable_collect_units */
  int nunits;
} emit_vartable;

/* model_identifier NULL: derived from model_name by emit_identifier. version: e.g. "0.1.0". */
void emit_vartable_init(emit_vartable* t, base_arena* arena, const char* model_name,
                        const char* model_identifier, const char* version);

/* ---- building the table in layout order (each returns the table index, -1 on error) ----
 * causality and variability of each block are the ones templates/kf_runtime_info.h says the
 * runtime implements (e.g. parameters are tunable) */
int emit_vartable_add_state(emit_vartable* t, const char* name, const char* unit,
                            const char* description, double start);
/* the nominal of state i (table index): written to modelDescription.xml, and the runtime's
 * kf_x_nominal gives CVODE's absolute tolerances from the same value */
void emit_vartable_set_nominal(emit_vartable* t, int i, double nominal);
/* one der(x) per state added so far, unit derived from the state's (emit_unit_per_second) */
void emit_vartable_add_derivatives(emit_vartable* t);
int emit_vartable_add_parameter(emit_vartable* t, const char* name, const char* unit,
                                const char* description, double start);
int emit_vartable_add_input(emit_vartable* t, const char* name, const char* unit,
                            const char* description, double start);
int emit_vartable_add_output(emit_vartable* t, const char* name, const char* unit,
                             const char* description);
/* the runtime's settings (kf_model.h, templates/kf_runtime_info.h): max step, solver */
void emit_vartable_add_runtime_settings(emit_vartable* t);

/* a variable of any kind, appended as given (no layout checks): the independent variable,
 * or tests. The caller sets vr. */
int emit_vartable_add(emit_vartable* t, const emit_var* v);

/* sets the dependency list of variable i (copied; sorted and deduplicated) */
void emit_vartable_set_deps(emit_vartable* t, int i, int ndeps, const int* deps /* ndeps */);

/* index of the variable named `name`, -1 if none */
int emit_vartable_find(const emit_vartable* t, const char* name);

/* checks the table against the FMI 2.0 rules the writers rely on: unique names, legal
 * causality/variability/initial combinations, start present exactly where allowed, Integer
 * variables not continuous, derivatives pointing at continuous states, dependencies naming
 * knowns only, unique value references per type. Returns BASE_OK or the first error. */
base_code emit_vartable_check(base_diags* diags, const emit_vartable* t);

/* fills t->units with every distinct unit string used, in order of first use */
void emit_vartable_collect_units(emit_vartable* t);

/* ---- units ---- */
/* parses a unit string built from kg m s A K mol cd rad, the derived SI units (N J W Pa Hz V
 * C Ohm ...), g, deg, with SI prefixes: factors joined by '.', one '/' with a single factor or a
 * parenthesised expression after it, integer exponents written after the symbol (m2, s-1),
 * "1" for a dimensionless numerator. Returns 1 and fills *out when it parses, 0 otherwise. */
int emit_unit_parse(emit_base_unit* out, const char* unit);
/* unit of the time derivative of a quantity in `unit` ("m" -> "m/s", "m/s" -> "m/s2");
 * NULL when unit is NULL or has a form this cannot extend */
const char* emit_unit_per_second(base_arena* a, const char* unit);

/* ---- names ---- */
/* a C identifier from any string: invalid characters become '_', a leading digit gets '_' */
const char* emit_identifier(base_arena* a, const char* name);

/* attribute spellings for the writers */
const char* emit_causality_name(emit_causality c);
const char* emit_variability_name(emit_variability v);
const char* emit_initial_name(emit_initial i); /* NULL for EMIT_INIT_NONE */
/* the reverse, for the spellings templates/kf_runtime_info.h uses; 0 when unknown */
int emit_causality_parse(emit_causality* out, const char* s);
int emit_variability_parse(emit_variability* out, const char* s);

/* ---- generated header ---- */
/* a C header with the model's sizes and one value-reference macro per variable
 * (KF_VR_<identifier>), for code that drives the FMU or the generated model directly */
void emit_vartable_write_header(base_buf* out, const emit_vartable* t);

#endif
