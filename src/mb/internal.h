/* mb internals: per-body working state of the formalism, shared by formulate.c and eval.c */
#ifndef KF_MB_INTERNAL_H
#define KF_MB_INTERNAL_H

#include "mb/mb.h"

typedef struct {
  const vec_frame* frame; /* the body's own frame */
  const vec_frame* f1;    /* 3 rotations: frame after the first rotation */
  const vec_frame* f2;    /* 3 rotations: frame after the second */
  const vec_frame* axis_frame; /* frame in which the joint axis d_rot is a unit vector */
  int axis;                    /* index of d_rot in axis_frame (= i1 - 1) */
  sym_expr* mass;         /* own mass */
  sym_expr* cm[3];        /* own mass center, body frame, from origin */
  sym_expr* inertia[9];   /* own inertia about own cm, body axes */
  sym_vec rjoint;         /* r^{A0 BJ}, parent frame */
  sym_vec dt[3];          /* unit translation directions, parent frame */
  sym_vec r_a0b0;         /* r^{A0 B0} = r^{A0 BJ} + sum q d (parent frame) */
  sym_vec r_ref;          /* r^{B0 ref}: to the composite mass center, or 0 when fixed */
  sym_expr* mprime;       /* m^{B'} of Eq. 41 */
  sym_dyad I;             /* inertia dyadic used in the rotational terms */
  sym_expr* Icomp[9];     /* composite inertia about the composite mass center, body axes */
  /* Table 7 */
  sym_vec w;              /* omega^B */
  sym_vec* wi;            /* omega_i^B, n of them */
  sym_vec arem;           /* alpha_rem^B */
  /* Table 9 */
  sym_vec wB;             /* omega^{B'} */
  sym_vec* vi;            /* v_i of the reference point, in B's basis */
  sym_vec* vsum;          /* the same before it is turned into B's basis: the parent's v_i plus
                          * the parts of w x r (a recursive translation), or NULL */
  int* native;            /* N_i^B */
  sym_vec arem_t;         /* a_rem of the reference point */
  sym_dyad R;             /* acceleration rotational dyadic */
  sym_vec F, T;           /* applied forces at the reference point, and moments about it */
  sym_vec Tk;             /* T without the moments of pairs (Kane's form takes those apart) */
} mb_work_body;

/* a moment between two bodies: T on `body`, -T on `reaction` */
typedef struct {
  int body, reaction;
  sym_vec T;
} mb_pair_moment;

typedef struct {
  mb_system* sys;
  const mdl_model* m;
  sym_ctx* ctx;
  vec_sys* vs;
  const vec_frame* N;
  mb_work_body* wb; /* nbodies */
  base_diags* diags;
  int at; /* the body being worked on (for the place of an error), -1 for none */
  sym_vec gravity;
  mb_pair_moment* pairs; /* nloads of room */
  int npairs;
} mb_work;

/* a value of a model expression: scalar or vector */
typedef struct {
  int is_vec;
  sym_expr* s;
  sym_vec v;
} mb_val;

/* lineforce locals: length and length_rate */
typedef struct {
  sym_expr* local[2];
} mb_locals;

/* evaluates a model AST; kinematic functions need Steps 1-3 done up to Table 9 */
mb_val mb_eval(mb_work* w, const mdl_ast* a, const mb_locals* loc);
sym_expr* mb_eval_scalar(mb_work* w, const mdl_ast* a, const mb_locals* loc);
sym_vec mb_eval_vector(mb_work* w, const mdl_ast* a, const mb_locals* loc);

/* kinematics of points and bodies */
const vec_frame* mb_frame_of(mb_work* w, int body);
sym_vec mb_pos_origin(mb_work* w, int body);         /* r^{N0 B0} */
sym_vec mb_point_local(mb_work* w, int point);       /* r^{B0 P} in B's frame */
sym_vec mb_pos_point(mb_work* w, int point);         /* r^{N0 P} */
sym_vec mb_vel_point(mb_work* w, int point);         /* v^P in N */
sym_vec mb_partial_point(mb_work* w, int body, sym_vec r_b0p, int i); /* v_i of a point of B */
sym_vec mb_angvel(mb_work* w, int body);

/* u' by the articulated-body algorithm (recursive.c), from the state of Steps 1-2 and the loads */
void mb_recursive(mb_work* w, sym_expr** udot);

/* the error for a dof whose pivot is exactly zero (formulate.c; recursive.c uses it too) */
void mb_singular_dof(mb_work* w, int dof);

#endif
