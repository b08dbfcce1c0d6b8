/* sym/tape: straight-line code for a set of outputs, with operation counts.
 *
 * A tape is the global common-subexpression form of a set of output expressions: every DAG node
 * reachable from an output is computed once, in a topological order; a node used more than once
 * (or an intermediate symbol, or an output) gets a temporary, a node used once is written inline
 * into its single user. Nodes no output needs are never visited (dead code removed by
 * construction). SYM_INTERM symbols stand for their definitions; every other symbol (including
 * SYM_CONST, whose values come from elsewhere) is a leaf.
 *
 * Operation counts follow the categories of the paper's Table 11:
 *   adds:  additions and subtractions (a negation that cannot be folded into a subtraction counts
 *          as a subtract; a comparison of an `if` counts as a subtract)
 *   muls:  multiplications (a numeric coefficient other than +-1 is a multiply; x^k for integer k
 *          counts the multiplications of binary powering)
 *   divs:  divisions (x^-1 as a/x; several denominator factors share one division)
 *   funs:  function calls (sin, cos, sqrt for x^0.5, pow for non-integer powers, fabs, ...)
 *   assigns: one per temporary and per output
 */
#ifndef KF_SYM_TAPE_H
#define KF_SYM_TAPE_H

#include "sym/expr.h"

typedef struct {
  long adds, muls, divs, funs, assigns;
} sym_opcount;

typedef struct sym_tape sym_tape;

/* how a leaf symbol is spelt in C, e.g. q[2] -> "x[2]"; the callback appends to b */
typedef void (*sym_name_fn)(void* ud, base_buf* b, const sym_expr* symbol);

/* builds the tape for outs[0..nout-1]; NULL on out-of-memory */
sym_tape* sym_tape_build(sym_ctx* ctx, int nout, sym_expr* const* outs);
/* the same with options (NULL: the defaults of sym_tape_build) */
typedef struct {
  int no_pair_cse; /* 1: no pairwise CSE (to measure what it gains) */
  int no_factor;   /* 1: no common factors taken out of sums (likewise) */
} sym_tape_opts;
sym_tape* sym_tape_build_opts(sym_ctx* ctx, int nout, sym_expr* const* outs,
                              const sym_tape_opts* opts);
void sym_tape_free(sym_tape* t);

/* operation counts of the whole tape */
sym_opcount sym_tape_count(const sym_tape* t);
/* number of temporaries */
int sym_tape_ntemps(const sym_tape* t);

/* prints the tape as C statements, one `const double zK = ...;` per temporary (K counting from
 * 0 in tape order) and one `<target_i> = ...;` per output, each line indented by `indent`
 * spaces. targets[i] is the C lvalue of output i (e.g. "dx[3]"). Output is deterministic. */
void sym_tape_print_c(base_buf* b, const sym_tape* t, const char* const* targets, sym_name_fn name,
                      void* ud, int indent);

/* the same, and after each temporary's statement note(nud, b, e) with the DAG node e it computes
 * (the first one lowered to it: an intermediate's definition, say), which may append a comment */
typedef void (*sym_note_fn)(void* nud, base_buf* b, const sym_expr* e);
void sym_tape_print_c_notes(base_buf* b, const sym_tape* t, const char* const* targets,
                            sym_name_fn name, void* ud, int indent, sym_note_fn note, void* nud);

/* ---- printing a tape as several functions (bounded pieces for the compiler) ----
 * Statements are numbered 0..sym_tape_nstmts-1 in tape order. A caller cuts them into ranges
 * [bounds[i], bounds[i+1]) and prints each range as the body of its own function; a temporary
 * defined in one range and used in a later one travels through a scratch array (`scratch[k]`),
 * the others stay locals. sym_tape_slots assigns scratch slots (reused once a value is dead) and
 * returns the array length needed; slot[temp] is -1 for a temporary that stays in its range. */
int sym_tape_nstmts(const sym_tape* t);
int sym_tape_slots(const sym_tape* t, int nranges, const int* bounds, int* slot);
void sym_tape_print_c_range(base_buf* b, const sym_tape* t, const char* const* targets,
                            sym_name_fn name, void* ud, int indent, int s0, int s1,
                            const int* slot, const char* scratch, sym_note_fn note,
                            void* nud);

/* evaluates the tape numerically (a check that the tape computes what the DAG says) */
void sym_tape_eval(const sym_tape* t, const sym_env* env, double* out);

/* op count of expressions as a tape would count them, without building C text */
sym_opcount sym_count(sym_ctx* ctx, int n, sym_expr* const* es);

#endif
