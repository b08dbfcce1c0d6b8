/* emit/cgen: the generated model code (model.c implementing templates/kf_model.h).
 *
 * Straight-line code from sym/tape for the parameter constants, the state derivatives (the
 * kinematical equations and the solved dynamical equations), the outputs, the event indicators
 * (one per condition of a piecewise if) and the Jacobians (symbolic derivatives of the same
 * expressions). Names come from the variable table, which this also fills with the dependency
 * lists of ModelStructure (from the Jacobians' zero patterns and the parameters each unknown
 * reaches) and the number of event indicators. Output is deterministic.
 */
#ifndef KF_EMIT_CGEN_H
#define KF_EMIT_CGEN_H

#include "emit/vartable.h"
#include "mb/mb.h"
#include "sym/tape.h"

typedef struct {
  sym_opcount derivatives; /* kf_derivatives: kinematics, dynamics and the solve (Table 11) */
  sym_opcount outputs;
  sym_opcount constants;
  sym_opcount events;              /* kf_event_indicators */
  sym_opcount tangent_derivatives; /* one column of kf_jac_derivatives */
  sym_opcount tangent_outputs;     /* one column of kf_jac_outputs */
  int nc, nz;
  int nparts; /* model.c's parts, compiled side by side with -DKF_PART=1..nparts (1: one) */
} emit_cgen_stats;

/* only the derivative computation, for `kanefmu stats` without writing code */
sym_opcount emit_count_derivatives(const mb_system* s);

/* the parameter constants, derivatives, outputs, event indicators and Jacobians as C text
 * (without the identity header: see emit_model_c) */
base_code emit_model_body(base_buf* out, base_diags* diags, const mb_system* s, emit_vartable* t,
                          emit_cgen_stats* stats);

/* the complete model.c: a header comment naming the source model and the generator, kf_guid
 * (written into *guid, computed from the body) and the body */
base_code emit_model_c(base_buf* out, base_diags* diags, const mb_system* s, emit_vartable* t,
                       char guid[39], emit_cgen_stats* stats);

/* fills a variable table for s in the kf_model.h layout (states, derivatives, parameters,
 * inputs, outputs, runtime settings) */
void emit_vartable_for_model(emit_vartable* t, base_arena* arena, const mb_system* s,
                             const char* version);

#endif
