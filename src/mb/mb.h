/* mb: Sayers' formalism (paper Steps 1-3) from a validated model to equations of motion.
 *
 * Step 1 lumps fixed children into composite bodies (Eqs. 15-19) and sorts bodies into the
 * translation and rotation categories of Tables 5 and 6, which fix the choice of speeds.
 * Step 2 derives the kinematical equations S q' = v (Eqs. 20-29), solved explicitly for q'.
 * Step 3 runs Tables 7 and 9 down the tree, forms the mass matrix (Eqs. 43, 44) and the force
 * array (Eq. 46), and solves M u' = f by a symbolic LDL^T factorisation in a fill-avoiding order.
 *
 * Symbols: q_k = SYM_COORD k for coordinate k of the model (model.coords: one per dof, four
 * Euler parameters per joint with coordinates="euler") and u_i = SYM_SPEED i for dof i, p_k =
 * SYM_PARAM k, in_k = SYM_INPUT k, time = SYM_TIME 0. Intermediate variables (SYM_INTERM) and
 * parameter-only constants (SYM_CONST) appear inside the results; sym/tape turns them into code.
 */
#ifndef KF_MB_MB_H
#define KF_MB_MB_H

#include "model/model.h"
#include "sym/tape.h"
#include "sym/vec.h"

typedef enum { MB_TR_NONRECURSIVE, MB_TR_FIXED, MB_TR_RECURSIVE } mb_trans_cat;
typedef enum { MB_ROT_NONRECURSIVE, MB_ROT_ROTOR, MB_ROT_RECURSIVE, MB_ROT_NONE } mb_rot_cat;

/* how u' is obtained: Kane's mass matrix and a symbolic LDL^T solve, or the articulated-body
 * algorithm (recursive.c), Order(n). Both start from the same speeds, kinematics and loads.
 * Mixed: where bodies hang from N in several subtrees, each subtree's u' from the formulation
 * that makes the whole leaner (both give the same u', so any mix is exact). */
typedef enum { MB_FORM_KANE, MB_FORM_RECURSIVE, MB_FORM_MIXED, MB_NFORMS } mb_formulation;
extern const char* const mb_formulation_names[MB_NFORMS]; /* "kane", "recursive", "mixed" */
/* above this many speeds the Kane formulation is formed only when forced */
#define MB_KANE_MAX_DOF 40

typedef struct {
  const char* name;
  int parent;            /* -1 = N */
  mb_trans_cat trans_cat;
  mb_rot_cat rot_cat;
  int fixed_into;        /* index of the body a fixed body's mass is lumped into, else -1 */
  sym_expr* composite_mass;
  sym_expr* composite_cm[3]; /* in the body frame, from its origin */
} mb_body_info;

typedef struct {
  const mdl_model* model;
  sym_ctx* ctx;
  vec_sys* vs;
  int n;                 /* degrees of freedom: speeds */
  int nq;                /* coordinates (model.ncoords): n plus one per Euler-parameter joint */
  sym_expr** q;          /* nq coordinate symbols */
  sym_expr** u;          /* n speed symbols */
  sym_expr** qdot;       /* nq: kinematical equations solved for q' */
  sym_expr** qa;         /* n: the coordinate q_<dof> of each dof: its symbol, or for a joint
                          * with Euler parameters its angle, from the normalised parameters */
  int nsing;             /* 3-rotation joints with angles (singular at some attitude) */
  int* sing_body;        /* nsing: their bodies */
  sym_expr** sing;       /* nsing: margins to the singular attitude, |cos q2| (e.g. 1-2-3) or
                          * |sin q2| (e.g. 3-1-3): 0 at the singularity, 1 farthest from it */
  sym_expr** M;          /* n*n, row-major, symmetric */
  sym_expr** f;          /* n: force array */
  sym_expr** udot;       /* n: u' of the chosen formulation */
  mb_formulation formulation; /* the chosen one */
  int formed[MB_NFORMS];         /* which formulations were formed (indexed by mb_formulation) */
  sym_expr** udot_of[MB_NFORMS]; /* u' of each formulation formed */
  sym_opcount ops[MB_NFORMS]; /* operations of (q', u') of each formulation formed, as the tape counts */
  int* subtree_form;     /* mixed: per body, the formulation of its subtree under N */
  int* order;            /* elimination order used for the factorisation */
  sym_expr** L;          /* n*n unit lower factor in the permuted order, L[i*n + k] for k < i */
  sym_expr** invD;       /* n reciprocals of the pivots */
  int fill;              /* fill-in entries the order created (in Mc's pattern) */
  int ncomb;             /* speeds the solve combined (formulate.c, combine_speeds): */
  int* comb;             /* 3 per combination i, j, s: the solve's speed v_i is u_i, and
                          * u_j = v_j + s v_i; applied in turn */
  sym_expr** Mc;         /* n*n: the matrix factored, T^T M T for those speeds (M without) */
  sym_expr** fc;         /* n: T^T f */
  int nzeros;            /* structural zeros of M */
  sym_expr** outputs;    /* model.noutputs */
  int nbodies;
  mb_body_info* bodies;
  double generation_ms;
  base_arena arena;
} mb_system;

/* runs Steps 1-3; NULL with errors in diags when the model cannot be formulated. Both
 * formulations are formed and the one with fewer operations (adds + multiplies + divides +
 * functions) is chosen, unless the environment variable KANEFMU_FORMULATION is `kane` or
 * `recursive` (forces that one; `auto` or unset: the leaner). Past MB_KANE_MAX_DOF speeds only
 * the recursive one is formed unless Kane's is forced. */
mb_system* mb_formulate(const mdl_model* m, base_diags* diags);
void mb_free(mb_system* s);

/* a readable listing of the equations in the paper's notation where it fits */
void mb_listing(base_buf* b, const mb_system* s);

#endif
