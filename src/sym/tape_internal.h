/* sym/tape internals shared by tape_ir.c (lowering, aliases), tape_cse.c (pairwise CSE),
 * tape_factor.c (common factors),
 * tape.c (ctrees, scheduling, building, counting, evaluation) and tape_print.c (C text);
 * not for other files. The stages are described at the top of tape.c. */
#ifndef KF_SYM_TAPE_INTERNAL_H
#define KF_SYM_TAPE_INTERNAL_H

#include "sym/tape.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

enum {
  TAPE_MAX_DEPTH = 32,
  PAIR_MAX_ITEMS = 64
};

/* grows arr (of cap elements) to hold need elements; clears ok on failure */
#define VGROW(ok, arr, cap, need)                              \
  do {                                                         \
    if ((need) > (cap) || !(arr)) { /* never NULL: arr + 0 is defined */ \
      uint32_t nc_ = (cap) ? (cap) : 16;                       \
      while (nc_ < (need)) nc_ *= 2;                           \
      void* np_ = realloc((arr), (size_t)nc_ * sizeof *(arr)); \
      if (np_) {                                               \
        (arr) = np_;                                           \
        (cap) = nc_;                                           \
      } else {                                                 \
        (ok) = 0;                                              \
      }                                                        \
    }                                                          \
  } while (0)


/* multiply, then fold the high half down: table indices take the low bits */
static inline uint64_t mix(uint64_t h, uint64_t v) {
  h = (h ^ v) * 0x9e3779b97f4a7c15ull;
  return h ^ (h >> 31);
}
static inline uint64_t dbits(double d) {
  uint64_t u;
  memcpy(&u, &d, sizeof u);
  return u;
}

/* ================================================================================================
 * tape IR
 * ============================================================================================== */

enum {
  IK_LEAF,
  IK_NUM,
  IK_ADD,
  IK_MUL,
  IK_POWK,
  IK_POW,
  IK_FUN,
  IK_IF
};
enum {
  IF_INTERM = 1,
  IF_PAIRABLE = 2
};

/* ADD: num + sum cf[i]*arg[i]; MUL: num * prod arg[i]^cf[i] with cf[i] = +-1;
 * POWK: arg[0]^num (num a number); POW: arg[0]^arg[1]; FUN: aux(arg...); IF: arg[0] aux 0 ? ...
 * LEAF: sym; NUM: num */
typedef struct {
  uint8_t kind, aux, flags;
  uint32_t n, off;
  double num;
  const sym_expr* sym;
  const sym_expr* src; /* the first DAG node lowered to it, for sym_tape_print_c_notes */
} irnode;

typedef struct {
  int ok;
  irnode* nd;
  uint32_t nn, nd_cap;
  int32_t* arg;
  double* cf;
  uint32_t na, arg_cap, cf_cap;
  uint32_t* ht; /* hash-cons table: node index + 1, 0 empty */
  uint32_t ht_cap, ht_n;
  int32_t* of_id; /* DAG node id -> IR node, -1 not lowered yet */
  uint32_t nid;
  int32_t *ta, *fa; /* lowering scratch: a sum's terms, a product's factors */
  double *tc, *fx;
  uint32_t ta_cap, tc_cap, fa_cap, fx_cap;
} ir;
/* ================================================================================================
 * ctree: the C operators of each statement, shared by printer, counter and evaluator
 * ============================================================================================== */

enum {
  CT_LIT,
  CT_SYM,
  CT_TEMP,
  CT_NEG,
  CT_ADD,
  CT_MUL,
  CT_CALL,
  CT_COND
};
enum {
  FN_POW = SYM_NFNS
}; /* CALL aux: a sym_fn, or pow */
enum {
  COND_FLIP = 2
}; /* COND aux: relation, | COND_FLIP when the condition is negated */

typedef struct {
  uint8_t type, aux;
  uint32_t n, kid; /* chains, calls, cond: kids[kid..kid+n-1]; TEMP: kid is the temp number */
  double lit;
  const sym_expr* sym;
} ctnode;

typedef struct {
  int32_t out; /* output index, -1 for a temporary */
  uint32_t root;
  const sym_expr* src; /* a temporary: the DAG node it computes, if one does */
} stmt;

struct sym_tape {
  sym_ctx* ctx;
  int nout, ntemps;
  stmt* st;
  uint32_t nst;
  ctnode* ct;
  uint32_t nct, ct_cap;
  uint32_t* kid;
  char* kop; /* chains: '+' '-' '*' '/' before each operand but the first */
  uint32_t nk, kid_cap, kop_cap;
  sym_opcount count;
};
/* ---- shared between the pieces ---- */

/* tape_ir.c */
/* appends a node without interning (used by the pairwise pass) */
int32_t tape_ir_append(ir* g, int kind, int aux, double num, const sym_expr* sym, uint32_t n,
                       const int32_t* args, const double* cf);
/* post-order DFS over the outputs (iterative: DAGs can be deep) */
void tape_lower_all(ir* g, int nout, sym_expr* const* outs, int32_t* out_ir);
/* post-order DFS from the outputs: order, per-output end positions, use counts */
void tape_ir_dfs(ir* g, int nout, const int32_t* out_ir, uint32_t* order, uint32_t* norder,
                 uint32_t* out_pos, uint32_t* uses);
/* u when x is +-u, with the sign in *sign; -1 otherwise */
int32_t tape_alias_of(const ir* g, int32_t x, double* sign);
/* every consumer takes +u for an alias of u; sums flip the term's coefficient, products their
 * own coefficient, fabs, cos and squares drop the sign of -u. Every node keeps its value (the
 * aliases themselves are left as they are, so chains resolve the same way) */
void tape_alias_bypass(ir* g, int nout, int32_t* out_ir);

/* tape_cse.c */
void tape_pair_cse(ir* g, int nout, const int32_t* out_ir);

/* tape_factor.c */
void tape_factor_sums(ir* g, int nout, const int32_t* out_ir);

#endif
