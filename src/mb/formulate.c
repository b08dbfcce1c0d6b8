/* mb/formulate: Steps 1-3 of the formalism (paper Tables 1-10, Eqs. 14-46) */
#include <stdio.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "mb/internal.h"

#define CTX (w->ctx)
#define VS (w->vs)

static sym_expr* zero(mb_work* w) { return sym_zero(CTX); }

static int failed(mb_work* w) {
  return (w->diags && w->diags->nerrors) || sym_error(w->ctx) || vec_error(w->vs);
}

/* the first error of the symbolic engine, at the body the formulation was working on */
static void report(mb_work* w, const char* err) {
  const mdl_model* m = w->m;
  int mem = base_memory_exhausted();
  base_loc loc = {m->file, 0, 0};
  if (w->at >= 0 && w->at < m->nbodies) {
    loc = m->bodies[w->at].loc;
    base_error(w->diags, mem ? BASE_ERR_MEMORY : BASE_ERR_MATH, loc,
               "forming the equations of motion at body '%s': %s", m->bodies[w->at].name, err);
  } else {
    base_error(w->diags, mem ? BASE_ERR_MEMORY : BASE_ERR_MATH, loc,
               "forming the equations of motion: %s", err);
  }
}

/* an allocation of this file failed */
static int oom(mb_work* w) {
  report(w, base_oom_message());
  return 0;
}

/* ---- Step 0: frames and geometry from the joint description (Tables 1, 3, 4) ---- */

/* rows of a right-handed rotation by q about axis i */
static void rot_rows(mb_work* w, int i, sym_expr* q, sym_expr* R[9]) {
  sym_expr *c = sym_fun1(CTX, SYM_COS, q), *s = sym_fun1(CTX, SYM_SIN, q);
  int j = (i + 1) % 3, k = (i + 2) % 3;
  for (int m = 0; m < 9; m++) R[m] = zero(w);
  R[3 * i + i] = sym_one(CTX);
  R[3 * j + j] = c;
  R[3 * j + k] = s;
  R[3 * k + j] = sym_neg(CTX, s);
  R[3 * k + k] = c;
}

static sym_vec normalized(mb_work* w, sym_vec v, base_loc loc, const char* what) {
  sym_expr* n2 = vec_dot(VS, v, v);
  if (sym_is_zero(n2)) {
    base_error(w->diags, BASE_ERR_INPUT, loc, "%s is a zero vector", what);
    return v;
  }
  if (sym_is_one(n2)) return v;
  return vec_scale(VS, sym_const(CTX, sym_powi(CTX, n2, -0.5)), v);
}

static int is_identity(mb_work* w, sym_expr* const R[9]) {
  (void)w;
  for (int k = 0; k < 9; k++)
    if (!(k % 4 == 0 ? sym_is_one(R[k]) : sym_is_zero(R[k]))) return 0;
  return 1;
}

/* mass, mass center, inertia, joint point and translations of a body (frames all exist) */
static void setup_geometry(mb_work* w, int b) {
  const mdl_body* mb = &w->m->bodies[b];
  mb_work_body* wb = &w->wb[b];
  const vec_frame* A = mb_frame_of(w, mb->parent);
  wb->mass = mb->mass ? mb_eval_scalar(w, mb->mass, NULL) : zero(w);
  for (int k = 0; k < 3; k++) wb->cm[k] = mb->cm[k] ? mb_eval_scalar(w, mb->cm[k], NULL) : zero(w);
  /* inertia matrix [[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]] */
  static const int at[9] = {0, 3, 4, 3, 1, 5, 4, 5, 2};
  for (int k = 0; k < 9; k++)
    wb->inertia[k] = mb->inertia[at[k]] ? mb_eval_scalar(w, mb->inertia[at[k]], NULL) : zero(w);
  sym_expr* jp[3];
  for (int k = 0; k < 3; k++) jp[k] = mb->joint[k] ? mb_eval_scalar(w, mb->joint[k], NULL) : zero(w);
  wb->rjoint = vec_in(VS, A, jp);
  wb->r_a0b0 = wb->rjoint;
  for (int t = 0; t < mb->ntrans; t++) {
    sym_vec d = vec_express(VS, mb_eval_vector(w, mb->trans_dir[t], NULL), A);
    wb->dt[t] = normalized(w, d, mb->trans_dir[t]->loc, "translation direction");
    wb->r_a0b0 = vec_add(VS, wb->r_a0b0, vec_scale(VS, w->sys->qa[mb->trans_dof[t]], wb->dt[t]));
  }
}

/* rows of the rotation given by Euler parameters e0 (of any norm: the matrix is that of the
 * normalised e = e0/|e0|): row r holds the components of the body's axis r in the parent's
 * basis. Normalising first costs a square root and a divide; dividing the nine quadratic
 * entries by |e0|^2 instead cost nine divides (the tape does not share the reciprocal). */
static void euler_rows(mb_work* w, sym_expr* const e0[4], sym_expr* R[9]) {
  sym_expr* sq[4];
  for (int k = 0; k < 4; k++) sq[k] = sym_powi(CTX, e0[k], 2);
  sym_expr* r =
      sym_interm(CTX, sym_fun1(CTX, SYM_SQRT, sym_div(CTX, sym_one(CTX), sym_addn(CTX, 4, sq))));
  sym_expr* e[4];
  for (int k = 0; k < 4; k++) e[k] = sym_interm(CTX, sym_mul(CTX, e0[k], r));
  sym_expr* s2 = sym_num(CTX, 2.0);
  for (int k = 0; k < 4; k++) sq[k] = sym_powi(CTX, e[k], 2);
  for (int i = 0; i < 3; i++) {
    int j = (i + 1) % 3, k = (i + 2) % 3;
    /* Q = C(e), Q v_B = v_A: Q_ii = 1 - 2 (e_j^2 + e_k^2), Q_ij = 2 (e_i e_j - e0 e_k),
     * Q_ji = 2 (e_i e_j + e0 e_k); R is its transpose */
    R[4 * i] = sym_sub(CTX, sym_one(CTX), sym_mul(CTX, s2, sym_add(CTX, sq[j + 1], sq[k + 1])));
    sym_expr* ij = sym_mul(CTX, e[i + 1], e[j + 1]), *ok = sym_mul(CTX, e[0], e[k + 1]);
    R[3 * j + i] = sym_interm(CTX, sym_mul(CTX, s2, sym_sub(CTX, ij, ok)));
    R[3 * i + j] = sym_interm(CTX, sym_mul(CTX, s2, sym_add(CTX, ij, ok)));
  }
}

/* the angles of a joint's rotation sequence from the rows R of its rotation (as rot_rows
 * composes them), and the margin to the sequence's singular attitude: for axes i j k all
 * different (e.g. 1 2 3) q2 = atan2(s D_ki, |(D_kj, D_kk)|), margin |cos q2|; for i j i (e.g.
 * 3 1 3) q2 = atan2(|(D_ij, D_ik)|, D_ii), margin |sin q2|; s = +1 when j follows i cyclically.
 * atan2 of finite numbers is finite everywhere, the singularity included. */
static void euler_angles(mb_work* w, const int axes[3], sym_expr* const D[9], sym_expr* q[3]) {
  int i = axes[0] - 1, j = axes[1] - 1, k3 = axes[2] - 1, k = 3 - i - j;
  sym_expr* eps = sym_num(CTX, (j - i + 3) % 3 == 1 ? 1.0 : -1.0);
#define Dm(a, b) D[3 * (a) + (b)]
#define HYPOT(a, b) sym_fun1(CTX, SYM_SQRT, sym_add(CTX, sym_powi(CTX, a, 2), sym_powi(CTX, b, 2)))
  if (i != k3) {
    q[1] = sym_fun2(CTX, SYM_ATAN2, sym_mul(CTX, eps, Dm(k, i)), HYPOT(Dm(k, j), Dm(k, k)));
    q[0] = sym_fun2(CTX, SYM_ATAN2, sym_neg(CTX, sym_mul(CTX, eps, Dm(k, j))), Dm(k, k));
    q[2] = sym_fun2(CTX, SYM_ATAN2, sym_neg(CTX, sym_mul(CTX, eps, Dm(j, i))), Dm(i, i));
  } else {
    q[1] = sym_fun2(CTX, SYM_ATAN2, HYPOT(Dm(i, j), Dm(i, k)), Dm(i, i));
    q[0] = sym_fun2(CTX, SYM_ATAN2, Dm(i, j), sym_neg(CTX, sym_mul(CTX, eps, Dm(i, k))));
    q[2] = sym_fun2(CTX, SYM_ATAN2, Dm(j, i), sym_mul(CTX, eps, Dm(k, i)));
  }
#undef HYPOT
#undef Dm
}

/* the body's frame, from its joint's rotations and nominal orientation (Tables 1, 3, 4) */
static void setup_frame(mb_work* w, int b) {
  const mdl_body* mb = &w->m->bodies[b];
  mb_work_body* wb = &w->wb[b];
  const vec_frame* A = mb_frame_of(w, mb->parent);
  char name[200];
  /* nominal orientation (Table 3) */
  const vec_frame* base = A;
  if (mb->nrot > 0) {
    int i = mb->rot_axes[0] - 1, j = (i + 1) % 3, k = (i + 2) % 3;
    sym_vec drot = mb->d_rot ? vec_express(VS, mb_eval_vector(w, mb->d_rot, NULL), A)
                             : vec_unit(VS, A, i);
    sym_vec dref = mb->d_ref ? vec_express(VS, mb_eval_vector(w, mb->d_ref, NULL), A)
                             : vec_unit(VS, A, (i + 1) % 3);
    base_loc loc = mb->d_rot ? mb->d_rot->loc : mb->loc;
    drot = normalized(w, drot, loc, "rotation axis d_rot");
    sym_vec bk = normalized(w, vec_cross(VS, drot, dref), mb->d_ref ? mb->d_ref->loc : loc,
                            "d_rot x d_ref (d_ref parallel to d_rot?)");
    sym_vec bj = vec_cross(VS, bk, drot);
    sym_vec rows[3];
    rows[i] = drot;
    rows[j] = bj;
    rows[k] = bk;
    sym_expr* R[9];
    for (int r = 0; r < 3; r++)
      for (int c = 0; c < 3; c++) R[3 * r + c] = vec_comp(VS, rows[r], A, c);
    if (!is_identity(w, R)) {
      snprintf(name, sizeof name, "%s_nominal", mb->name);
      base = vec_frame_new(VS, name, A, R);
    }
  }
  sym_expr* R[9];
  if (mb->nrot == 0) {
    for (int k = 0; k < 9; k++) R[k] = k % 4 == 0 ? sym_one(CTX) : zero(w);
    wb->frame = vec_frame_new(VS, mb->name, A, R);
  } else if (mb->nrot == 1) {
    int i = mb->rot_axes[0] - 1;
    rot_rows(w, i, w->sys->qa[mb->rot_dof[0]], R);
    wb->frame = vec_frame_new(VS, mb->name, base, R);
    wb->axis_frame = base;
    wb->axis = i;
  } else if (mb->euler) {
    /* four Euler parameters: R of the normalised parameters, angles from R (D = R) */
    sym_expr* const* e = &w->sys->q[w->m->dof_coord[mb->rot_dof[0]]];
    euler_rows(w, e, R);
    wb->frame = vec_frame_new(VS, mb->name, base, R);
    sym_expr* a[3];
    euler_angles(w, mb->rot_axes, R, a);
    for (int k = 0; k < 3; k++) w->sys->qa[mb->rot_dof[k]] = a[k];
  } else {
    rot_rows(w, mb->rot_axes[0] - 1, w->sys->qa[mb->rot_dof[0]], R);
    snprintf(name, sizeof name, "%s_1", mb->name);
    wb->f1 = vec_frame_new(VS, name, base, R);
    rot_rows(w, mb->rot_axes[1] - 1, w->sys->qa[mb->rot_dof[1]], R);
    snprintf(name, sizeof name, "%s_2", mb->name);
    wb->f2 = vec_frame_new(VS, name, wb->f1, R);
    rot_rows(w, mb->rot_axes[2] - 1, w->sys->qa[mb->rot_dof[2]], R);
    wb->frame = vec_frame_new(VS, mb->name, wb->f2, R);
  }
}

/* ---- Step 1: composite bodies and categories (Eqs. 15-19, Tables 5, 6) ---- */

/* parallel-axis contribution m (|d|^2 1 - d d^T) */
static void parallel_axis(mb_work* w, sym_expr* I[9], sym_expr* m, sym_expr* const d[3]) {
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      sym_expr* t;
      if (i == j) {
        int a = (i + 1) % 3, b = (i + 2) % 3;
        t = sym_add(CTX, sym_powi(CTX, d[a], 2), sym_powi(CTX, d[b], 2));
      } else {
        t = sym_neg(CTX, sym_mul(CTX, d[i], d[j]));
      }
      I[3 * i + j] = sym_add(CTX, I[3 * i + j], sym_mul(CTX, m, t));
    }
}

static void composite(mb_work* w, int b) {
  const mdl_model* m = w->m;
  mb_work_body* wb = &w->wb[b];
  mb_body_info* bi = &w->sys->bodies[b];
  const vec_frame* B = wb->frame;
  /* lumped point masses: the body itself and its fixed children's composites */
  int np = 0;
  sym_expr** pm = malloc((size_t)(m->nbodies + 1) * sizeof *pm);
  sym_expr*(*px)[3] = malloc((size_t)(m->nbodies + 1) * sizeof *px);
  if (!pm || !px) {
    free(pm);
    free(px);
    oom(w);
    return;
  }
  pm[np] = wb->mass;
  memcpy(px[np], wb->cm, sizeof px[np]);
  np++;
  for (int c = b + 1; c < m->nbodies; c++) {
    if (m->bodies[c].parent != b || w->sys->bodies[c].trans_cat != MB_TR_FIXED) continue;
    w->sys->bodies[c].fixed_into = b;
    sym_vec pos = vec_add(VS, w->wb[c].r_a0b0,
                          vec_in(VS, w->wb[c].frame, w->sys->bodies[c].composite_cm));
    pm[np] = w->sys->bodies[c].composite_mass;
    for (int k = 0; k < 3; k++) px[np][k] = vec_comp(VS, pos, B, k);
    np++;
  }
  sym_expr* mc = sym_addn(CTX, np, pm);
  bi->composite_mass = mc;
  for (int k = 0; k < 3; k++) {
    if (sym_is_zero(mc)) {
      bi->composite_cm[k] = wb->cm[k];
      continue;
    }
    sym_expr** t = malloc((size_t)np * sizeof *t);
    if (!t) {
      oom(w);
      bi->composite_cm[k] = zero(w);
      continue;
    }
    for (int p = 0; p < np; p++) t[p] = sym_mul(CTX, pm[p], px[p][k]);
    bi->composite_cm[k] = sym_const(CTX, sym_div(CTX, sym_addn(CTX, np, t), mc));
    free(t);
  }
  /* composite inertia about the composite mass center (Eq. 17) */
  sym_expr* I[9];
  memcpy(I, wb->inertia, sizeof I);
  for (int p = 0; p < np; p++) {
    if (sym_is_zero(pm[p])) continue;
    sym_expr* d[3];
    for (int k = 0; k < 3; k++) d[k] = sym_sub(CTX, px[p][k], bi->composite_cm[k]);
    parallel_axis(w, I, pm[p], d);
  }
  for (int k = 0; k < 9; k++) I[k] = sym_const(CTX, I[k]);
  memcpy(wb->Icomp, I, sizeof I);
  free(pm);
  free(px);

  const mdl_body* mb = &m->bodies[b];
  /* rotation category (Table 6) */
  if (mb->nrot == 3) {
    bi->rot_cat = MB_ROT_NONRECURSIVE;
  } else if (mb->nrot == 0) {
    bi->rot_cat = MB_ROT_NONE;
  } else {
    int i = wb->axis, j = (i + 1) % 3, k = (i + 2) % 3;
    int rotor = sym_is_zero(I[3 * i + j]) && sym_is_zero(I[3 * i + k]) &&
                sym_is_zero(I[3 * j + k]) && I[3 * j + j] == I[3 * k + k];
    bi->rot_cat = rotor ? MB_ROT_ROTOR : MB_ROT_RECURSIVE;
  }
  /* inertia dyadic: in the parent's basis for a rotor (Eq. 19), else in B's (Eq. 18) */
  if (bi->rot_cat == MB_ROT_ROTOR) {
    int i = wb->axis, j = (i + 1) % 3;
    const vec_frame* A = mb_frame_of(w, mb->parent);
    sym_vec d = vec_express(VS, vec_unit(VS, wb->axis_frame, i), A);
    sym_dyad It = dyad_scale(VS, I[3 * j + j], dyad_basis(VS, A));
    wb->I = dyad_add(VS, It, dyad_scale(VS, sym_const(CTX, sym_sub(CTX, I[3 * i + i], I[3 * j + j])),
                                        dyad_outer(VS, d, d)));
  } else {
    wb->I = dyad_in(VS, B, I);
  }
  /* translation category (Table 5): 3 DOF is nonrecursive; the 2-DOF special case of the paper
   * is treated as recursive, which is correct but not as lean */
  int on_axis;
  if (mb->nrot == 0) {
    on_axis = 1;
  } else if (mb->nrot == 1) {
    int i = wb->axis;
    on_axis = sym_is_zero(bi->composite_cm[(i + 1) % 3]) && sym_is_zero(bi->composite_cm[(i + 2) % 3]);
  } else {
    on_axis = sym_is_zero(bi->composite_cm[0]) && sym_is_zero(bi->composite_cm[1]) &&
              sym_is_zero(bi->composite_cm[2]);
  }
  if (mb->ntrans == 3)
    bi->trans_cat = MB_TR_NONRECURSIVE;
  else if (mb->ntrans == 0 && on_axis)
    bi->trans_cat = MB_TR_FIXED;
  else
    bi->trans_cat = MB_TR_RECURSIVE;
  if (bi->trans_cat == MB_TR_FIXED) {
    wb->r_ref = vec_zero();
    wb->mprime = zero(w);
  } else {
    wb->r_ref = vec_in(VS, B, bi->composite_cm);
    wb->mprime = sym_const(CTX, mc);
  }
}

/* ---- Table 7: angular velocities, partial angular velocities, remainders ---- */
static void table7(mb_work* w, int b) {
  const mdl_body* mb = &w->m->bodies[b];
  mb_work_body* wb = &w->wb[b];
  int n = w->sys->n;
  const vec_frame* A = mb_frame_of(w, mb->parent);
  const vec_frame* B = wb->frame;
  mb_work_body* wa = mb->parent >= 0 ? &w->wb[mb->parent] : NULL;
  sym_vec wA = wa ? wa->w : vec_zero();
  sym_vec aA = wa ? wa->arem : vec_zero();
  wb->wi = base_arena_alloc(&w->sys->arena, (size_t)(n ? n : 1) * sizeof *wb->wi);
  if (!wb->wi) {
    oom(w);
    return;
  }
  mb_rot_cat cat = w->sys->bodies[b].rot_cat;
  if (cat == MB_ROT_NONE) {
    wb->w = wA;
    for (int i = 0; i < n; i++) wb->wi[i] = wa ? wa->wi[i] : vec_zero();
    wb->arem = aA;
    return;
  }
  if (cat == MB_ROT_NONRECURSIVE) {
    wb->w = vec_zero();
    for (int i = 0; i < n; i++) wb->wi[i] = vec_zero();
    for (int k = 0; k < 3; k++) {
      int r = mb->rot_dof[k];
      wb->w = vec_add(VS, wb->w, vec_scale(VS, w->sys->u[r], vec_unit(VS, B, k)));
      wb->wi[r] = vec_unit(VS, B, k);
    }
    wb->arem = vec_zero();
    return;
  }
  int r = mb->rot_dof[0];
  sym_expr* ur = w->sys->u[r];
  /* the joint axis, in the parent's basis for a rotor and in B's otherwise */
  const vec_frame* E = cat == MB_ROT_ROTOR ? A : B;
  sym_vec d = vec_express(VS, vec_unit(VS, wb->axis_frame, wb->axis), E);
  sym_vec Aw = vec_scale(VS, ur, d);
  sym_vec wAp = vec_interm(VS, vec_express(VS, wA, A));
  if (cat == MB_ROT_RECURSIVE) wAp = vec_interm(VS, vec_express(VS, wAp, B));
  wb->w = vec_interm(VS, vec_add(VS, wAp, Aw));
  for (int i = 0; i < n; i++) {
    sym_vec x = wa ? vec_interm(VS, vec_express(VS, wa->wi[i], A)) : vec_zero();
    if (cat == MB_ROT_RECURSIVE) x = vec_interm(VS, vec_express(VS, x, B));
    wb->wi[i] = i == r ? vec_add(VS, x, d) : x;
  }
  sym_vec ar = vec_express(VS, aA, E);
  wb->arem = vec_interm(VS, vec_add(VS, ar, vec_cross(VS, wAp, Aw)));
}

/* ---- Table 9: partial velocities, native bodies, remainders, rotation dyadic ---- */
static void table9(mb_work* w, int b) {
  const mdl_body* mb = &w->m->bodies[b];
  mb_work_body* wb = &w->wb[b];
  int n = w->sys->n;
  const vec_frame* A = mb_frame_of(w, mb->parent);
  const vec_frame* B = wb->frame;
  mb_work_body* wa = mb->parent >= 0 ? &w->wb[mb->parent] : NULL;
  mb_trans_cat cat = w->sys->bodies[b].trans_cat;
  wb->vi = base_arena_alloc(&w->sys->arena, (size_t)(n ? n : 1) * sizeof *wb->vi);
  wb->native = base_arena_alloc(&w->sys->arena, (size_t)(n ? n : 1) * sizeof *wb->native);
  if (!wb->vi || !wb->native || !wb->wi) {
    oom(w);
    return;
  }
  wb->wB = vec_interm(VS, vec_express(VS, wb->w, B));
  sym_vec aB = vec_interm(VS, vec_express(VS, wb->arem, B));
  /* R^B = «(alpha_rem . B) x B + w' x (w' x B)» */
  sym_dyad basis = dyad_basis(VS, B);
  wb->R = dyad_interm(VS, dyad_add(VS, vec_cross_dyad(VS, aB, basis),
                                   vec_cross_dyad(VS, wb->wB, vec_cross_dyad(VS, wb->wB, basis))));
  if (cat == MB_TR_NONRECURSIVE) {
    sym_vec v = vec_zero();
    for (int i = 0; i < n; i++) {
      wb->vi[i] = vec_zero();
      wb->native[i] = b;
    }
    for (int k = 0; k < 3; k++) {
      int t = mb->trans_dof[k];
      wb->vi[t] = vec_unit(VS, B, k);
      v = vec_add(VS, v, vec_scale(VS, w->sys->u[t], wb->vi[t]));
    }
    sym_vec g = vec_express(VS, w->gravity, B);
    wb->arem_t = vec_interm(VS, vec_sub(VS, vec_cross(VS, wb->wB, vec_interm(VS, v)), g));
    return;
  }
  /* recursive (or fixed, with B0 for B*): r^{A* B0} */
  if (wa) wb->vsum = base_arena_alloc(&w->sys->arena, (size_t)(n ? n : 1) * sizeof *wb->vsum);
  sym_vec rAB = vec_interm(VS, vec_sub(VS, wb->r_a0b0, wa ? wa->r_ref : vec_zero()));
  for (int i = 0; i < n; i++) {
    sym_vec vab = vec_zero();
    int own = -1;
    for (int t = 0; t < mb->ntrans; t++)
      if (mb->trans_dof[t] == i) own = t;
    if (own >= 0) {
      vab = wb->dt[own];
    } else {
      if (wa) vab = vec_cross(VS, vec_interm(VS, vec_express(VS, wa->wi[i], A)), rAB);
      if (wb->r_ref.n)
        vab = vec_add(VS, vab, vec_cross(VS, vec_interm(VS, vec_express(VS, wb->wi[i], B)),
                                         wb->r_ref));
    }
    sym_vec vA = wa ? wa->vi[i] : vec_zero();
    sym_vec sum = vec_add(VS, vA, vab);
    wb->vi[i] = vec_interm(VS, vec_express(VS, sum, B));
    if (wb->vsum) wb->vsum[i] = sum;
    wb->native[i] = vec_is_zero(vab) ? (wa ? wa->native[i] : -1) : b;
  }
  /* a_rem = «(a_rem^A + R^A . r^{A*B0} + 2 w^A x sum u d) . B + R^B . r^{B0 B*}» */
  sym_vec acc = wa ? wa->arem_t : vec_neg(VS, w->gravity);
  if (wa) acc = vec_add(VS, acc, dyad_dot_vec(VS, wa->R, rAB));
  if (wa && mb->ntrans > 0) {
    sym_vec rel = vec_zero();
    for (int t = 0; t < mb->ntrans; t++)
      rel = vec_add(VS, rel, vec_scale(VS, w->sys->u[mb->trans_dof[t]], wb->dt[t]));
    acc = vec_add(VS, acc, vec_scale(VS, sym_num(CTX, 2), vec_cross(VS, wa->wB, rel)));
  }
  acc = vec_express(VS, acc, B);
  if (wb->r_ref.n) acc = vec_add(VS, acc, dyad_dot_vec(VS, wb->R, wb->r_ref));
  wb->arem_t = vec_interm(VS, acc);
}

/* ---- Step 2: kinematical equations (Eqs. 20-29) ---- */

/* solves G x = r for a small dense system of constants (G symmetric positive definite) */
static void solve_small(mb_work* w, int n, sym_expr** G, sym_expr** r, sym_expr** x) {
  sym_expr* a[3][4];
  for (int i = 0; i < n; i++) {
    for (int j = 0; j < n; j++) a[i][j] = G[3 * i + j];
    a[i][n] = r[i];
  }
  for (int k = 0; k < n; k++) {
    sym_expr* inv = sym_const(CTX, sym_div(CTX, sym_one(CTX), a[k][k]));
    for (int i = k + 1; i < n; i++) {
      sym_expr* f = sym_const(CTX, sym_mul(CTX, a[i][k], inv));
      for (int j = k; j <= n; j++) a[i][j] = sym_sub(CTX, a[i][j], sym_mul(CTX, f, a[k][j]));
    }
  }
  for (int i = n - 1; i >= 0; i--) {
    sym_expr* s = a[i][n];
    for (int j = i + 1; j < n; j++) s = sym_sub(CTX, s, sym_mul(CTX, a[i][j], x[j]));
    x[i] = sym_interm(CTX, sym_div(CTX, s, a[i][i]));
  }
}

static void kinematics(mb_work* w, int b) {
  const mdl_body* mb = &w->m->bodies[b];
  mb_work_body* wb = &w->wb[b];
  mb_system* sys = w->sys;
  const vec_frame* B = wb->frame;
  mb_work_body* wa = mb->parent >= 0 ? &w->wb[mb->parent] : NULL;
  sym_vec wA = wa ? wa->w : vec_zero();
  /* translations */
  if (sys->bodies[b].trans_cat != MB_TR_NONRECURSIVE) {
    for (int t = 0; t < mb->ntrans; t++)
      sys->qdot[w->m->dof_coord[mb->trans_dof[t]]] = sys->u[mb->trans_dof[t]];
  } else {
    /* ^A v^{B0} = sum u b - w^B x r^{B0 B*} - v^{A0} - w^A x r^{A0 B0} (Eq. 22 with a moving A) */
    sym_vec rel = vec_zero();
    for (int k = 0; k < 3; k++)
      rel = vec_add(VS, rel, vec_scale(VS, sys->u[mb->trans_dof[k]], vec_unit(VS, B, k)));
    rel = vec_sub(VS, rel, vec_cross(VS, wb->w, wb->r_ref));
    if (wa) {
      sym_vec vA0 = vec_zero();
      for (int i = 0; i < sys->n; i++)
        vA0 = vec_add(VS, vA0, vec_scale(VS, sys->u[i], mb_partial_point(w, mb->parent, vec_zero(), i)));
      rel = vec_sub(VS, rel, vA0);
      rel = vec_sub(VS, rel, vec_cross(VS, wA, wb->r_a0b0));
    }
    rel = vec_interm(VS, rel);
    sym_expr *G[9], *rhs[3], *x[3];
    int ortho = 1;
    for (int i = 0; i < 3; i++) {
      rhs[i] = vec_dot(VS, rel, wb->dt[i]);
      for (int j = 0; j < 3; j++) {
        G[3 * i + j] = vec_dot(VS, wb->dt[j], wb->dt[i]);
        if (!(i == j ? sym_is_one(G[3 * i + j]) : sym_is_zero(G[3 * i + j]))) ortho = 0;
      }
    }
    if (ortho)
      for (int i = 0; i < 3; i++) x[i] = rhs[i];
    else
      solve_small(w, 3, G, rhs, x);
    for (int i = 0; i < 3; i++) sys->qdot[w->m->dof_coord[mb->trans_dof[i]]] = x[i];
  }
  /* rotations */
  int const* qc = w->m->dof_coord;
  if (mb->nrot == 1) {
    sys->qdot[qc[mb->rot_dof[0]]] = sys->u[mb->rot_dof[0]];
  } else if (mb->nrot == 3 && mb->euler) {
    /* e' = 1/2 E(e) w, w = ^A w^B in B's basis: e0' = -1/2 e.w, e_v' = 1/2 (e0 w + e_v x w);
     * e.e' = 0, so the flow keeps |e|, and the attitude is that of e/|e| whatever |e| is */
    sym_vec wrel = vec_zero();
    for (int k = 0; k < 3; k++)
      wrel = vec_add(VS, wrel, vec_scale(VS, sys->u[mb->rot_dof[k]], vec_unit(VS, B, k)));
    if (wa) wrel = vec_interm(VS, vec_sub(VS, wrel, vec_express(VS, wA, B)));
    sym_expr* om[3];
    for (int k = 0; k < 3; k++) om[k] = sym_interm(CTX, vec_comp(VS, wrel, B, k));
    sym_expr* const* e = &sys->q[qc[mb->rot_dof[0]]];
    sym_expr* half = sym_num(CTX, 0.5);
    sym_expr* t[3];
    for (int k = 0; k < 3; k++) t[k] = sym_mul(CTX, e[k + 1], om[k]);
    sys->qdot[qc[mb->rot_dof[0]]] = sym_neg(CTX, sym_mul(CTX, half, sym_addn(CTX, 3, t)));
    for (int i = 0; i < 3; i++) {
      int j = (i + 1) % 3, k = (i + 2) % 3;
      sym_expr* c = sym_sub(CTX, sym_mul(CTX, e[j + 1], om[k]), sym_mul(CTX, e[k + 1], om[j]));
      sys->qdot[qc[mb->rot_dof[0]] + 1 + i] =
          sym_mul(CTX, half, sym_add(CTX, sym_mul(CTX, e[0], om[i]), c));
    }
  } else if (mb->nrot == 3) {
    /* ^A w^B = q1' d1 + q2' d2 + q3' d3 = sum u b - w^A, with d2 orthogonal to d1 and d3 */
    int i1 = mb->rot_axes[0] - 1, i2 = mb->rot_axes[1] - 1, i3 = mb->rot_axes[2] - 1;
    sym_vec wrel = vec_zero();
    for (int k = 0; k < 3; k++)
      wrel = vec_add(VS, wrel, vec_scale(VS, sys->u[mb->rot_dof[k]], vec_unit(VS, B, k)));
    if (wa) wrel = vec_interm(VS, vec_sub(VS, wrel, vec_express(VS, wA, B)));
    sym_vec d1 = vec_unit(VS, wb->f1, i1), d2 = vec_unit(VS, wb->f2, i2), d3 = vec_unit(VS, wb->f2, i3);
    sym_vec n23 = vec_cross(VS, d2, d3);
    sym_expr* q2 = vec_dot(VS, wrel, d2);
    sym_expr* q1 = sym_interm(CTX, sym_div(CTX, vec_dot(VS, wrel, n23), vec_dot(VS, d1, n23)));
    sym_expr* q3 = sym_sub(CTX, vec_dot(VS, wrel, d3), sym_mul(CTX, q1, vec_dot(VS, d1, d3)));
    sys->qdot[qc[mb->rot_dof[0]]] = q1;
    sys->qdot[qc[mb->rot_dof[1]]] = q2;
    sys->qdot[qc[mb->rot_dof[2]]] = q3;
  }
}

/* ---- applied forces and moments, summed per body at its reference point ---- */
static sym_vec ref_pos(mb_work* w, int body) {
  return vec_add(VS, mb_pos_origin(w, body), w->wb[body].r_ref);
}

/* force F applied at point P on body b */
static void add_force(mb_work* w, int b, int point, sym_vec F) {
  if (b < 0) return;
  mb_work_body* wb = &w->wb[b];
  sym_vec r;
  if (w->m->points[point].body == b)
    r = vec_sub(VS, mb_point_local(w, point), wb->r_ref);
  else
    r = vec_sub(VS, mb_pos_point(w, point), ref_pos(w, b));
  sym_vec rF = vec_cross(VS, r, F);
  wb->F = vec_add(VS, wb->F, F);
  wb->T = vec_add(VS, wb->T, rF);
  wb->Tk = vec_add(VS, wb->Tk, rF);
}

/* a moment on body b; `pair`: one of a pair between two bodies, whose generalized forces Kane's
 * form writes as T.(w_r^B - w_r^A), zero for every speed that does not turn B relative to A */
static void add_moment(mb_work* w, int b, sym_vec T, int pair) {
  if (b < 0) return;
  w->wb[b].T = vec_add(VS, w->wb[b].T, T);
  if (!pair) w->wb[b].Tk = vec_add(VS, w->wb[b].Tk, T);
}

static void loads(mb_work* w) {
  const mdl_model* m = w->m;
  for (int k = 0; k < m->nloads; k++) {
    const mdl_load* L = &m->loads[k];
    if (L->kind == MDL_FORCE) {
      sym_vec F = vec_interm(VS, mb_eval_vector(w, L->expr, NULL));
      add_force(w, L->body, L->point, F);
      if (L->reaction >= 0) add_force(w, L->reaction, L->point, vec_neg(VS, F));
    } else if (L->kind == MDL_MOMENT) {
      sym_vec T = vec_interm(VS, mb_eval_vector(w, L->expr, NULL));
      int pair = L->body >= 0 && L->reaction >= 0;
      add_moment(w, L->body, T, pair);
      if (L->reaction >= 0) add_moment(w, L->reaction, vec_neg(VS, T), pair);
      if (pair) w->pairs[w->npairs++] = (mb_pair_moment){L->body, L->reaction, T};
    } else {
      /* line force: tension T along the line from point1 to point2 */
      sym_vec r = vec_interm(VS, vec_sub(VS, mb_pos_point(w, L->point2), mb_pos_point(w, L->point)));
      sym_expr* len = sym_interm(CTX, sym_fun1(CTX, SYM_SQRT, vec_dot(VS, r, r)));
      sym_expr* inv = sym_interm(CTX, sym_div(CTX, sym_one(CTX), len));
      sym_vec dv = vec_sub(VS, mb_vel_point(w, L->point2), mb_vel_point(w, L->point));
      mb_locals loc = {{len, sym_interm(CTX, sym_mul(CTX, vec_dot(VS, dv, r), inv))}};
      sym_expr* T = sym_interm(CTX, mb_eval_scalar(w, L->expr, &loc));
      sym_vec F = vec_interm(VS, vec_scale(VS, sym_mul(CTX, T, inv), r));
      add_force(w, m->points[L->point].body, L->point, F);
      add_force(w, m->points[L->point2].body, L->point2, vec_neg(VS, F));
    }
  }
}

/* whether body a is an ancestor of b (or N, a = -1) through joints whose angular speeds are
 * relative to the parent (one-dof rotations and no rotation): 1; through some other joint: 0;
 * a not an ancestor of b: -1 */
static int joint_path(mb_work* w, int a, int b) {
  int relative = 1;
  for (int c = b; c >= 0; c = w->m->bodies[c].parent) {
    if (c == a) return relative;
    mb_rot_cat cat = w->sys->bodies[c].rot_cat;
    if (cat == MB_ROT_NONRECURSIVE || (cat != MB_ROT_NONE && w->m->bodies[c].nrot != 1))
      relative = 0;
  }
  return a < 0 ? relative : -1;
}

static long total_ops(sym_opcount c) { return c.adds + c.muls + c.divs + c.funs; }

/* The rotational terms of body b's mass-matrix entries, w_j . I . w_i (Eq. 43), cost what the
 * basis they are written in makes them cost. A body turned by one hinge relative to its parent
 * has its partial angular velocities in its own frame, each re-expressed through the hinge; in
 * the parent's frame they are often shorter (the parent's unit vectors themselves, or a single
 * elementary rotation of them), at the price of turning the inertia dyadic once. Both are
 * counted, this body's entries alone; as that count cannot see what the entries share with the
 * rest (the force array uses the partials in B's frame), the parent's frame is taken only when
 * it saves at least 5% (on the humanoid tree a bare "fewer" lost 29 operations overall, on the
 * spacecraft either rule gives the same). Returns 1 with *I and wiA (n) in the parent's frame. */
static int inertia_in_parent(mb_work* w, int b, sym_dyad* I, sym_vec* wiA) {
  const mdl_body* mb = &w->m->bodies[b];
  mb_work_body* wb = &w->wb[b];
  int n = w->sys->n;
  if (mb->parent < 0 || mb->nrot != 1 || w->sys->bodies[b].rot_cat != MB_ROT_RECURSIVE) return 0;
  mb_work_body* wa = &w->wb[mb->parent];
  const vec_frame* A = wa->frame;
  sym_dyad IA = dyad_interm(VS, dyad_express(VS, wb->I, A));
  for (int i = 0; i < n; i++) {
    sym_vec x = wa->wi[i].n ? vec_interm(VS, vec_express(VS, wa->wi[i], A)) : vec_zero();
    if (i == mb->rot_dof[0])
      x = vec_add(VS, x, vec_express(VS, vec_unit(VS, wb->axis_frame, wb->axis), A));
    wiA[i] = x;
  }
  /* the entries of this body alone, both ways */
  size_t m = (size_t)n * (n + 1) / 2;
  sym_expr** e = malloc(2 * (m ? m : 1) * sizeof *e);
  if (!e) return 0;
  size_t k = 0;
  for (int v = 0; v < 2; v++) {
    sym_dyad D = v ? IA : wb->I;
    const sym_vec* ws = v ? wiA : wb->wi;
    for (int i = 0; i < n; i++) {
      sym_vec Iw = ws[i].n ? vec_interm(VS, dyad_dot_vec(VS, D, ws[i])) : vec_zero();
      for (int j = i; j < n; j++) e[k++] = Iw.n && ws[j].n ? vec_dot(VS, ws[j], Iw) : zero(w);
    }
  }
  sym_hoist_consts(CTX, (int)(2 * m), e, e);
  long own = total_ops(sym_count(CTX, (int)m, e)), par = total_ops(sym_count(CTX, (int)m, e + m));
  free(e);
  if (par * 100 >= own * 95) return 0;
  *I = IA;
  return 1;
}

/* The translational terms of body b's mass-matrix entries, v_j . m v_i (Eq. 43), and so its
 * term a_rem . m v_i of the force array (Eq. 46), in the parent's basis where that is leaner.
 * Table 9 forms each v_i in the parent's basis before turning it into B's: there it is the
 * parent's partial velocity plus w_i x r, often one or two components, where B's has three.
 * Where the vectors have fewer components in all, counted for this body's entries alone, as
 * inertia_in_parent does, and taken when that saves at least 5%; the force array's term then
 * takes a_rem turned into the parent's basis once. The spacecraft's camera, 150 -> 113
 * operations in its entries alone, and with its boom 480 / 710 -> 449 / 651 in all (small
 * variables 394 / 532 -> 379 / 501). A chain's links have as many components either way and
 * are not counted (counting them cost the 30-link chain 60% more generation time). */
static int velocities_in_parent(mb_work* w, int b, sym_vec* viA) {
  mb_work_body* wb = &w->wb[b];
  int n = w->sys->n;
  if (!wb->vsum) return 0;
  const vec_frame* A = mb_frame_of(w, w->m->bodies[b].parent);
  int comps = 0; /* components in the parent's basis less those in B's */
  for (int i = 0; i < n; i++) {
    viA[i] = wb->vsum[i].n ? vec_interm(VS, vec_express(VS, wb->vsum[i], A)) : vec_zero();
    comps += viA[i].n - wb->vi[i].n;
  }
  if (comps >= 0) return 0; /* no shorter: not worth counting (a chain's links, every one) */
  size_t m = (size_t)n * (n + 1) / 2;
  sym_expr** e = malloc(2 * (m ? m : 1) * sizeof *e);
  if (!e) return 0;
  size_t k = 0;
  for (int v = 0; v < 2; v++) {
    const sym_vec* vs = v ? viA : wb->vi;
    for (int i = 0; i < n; i++) {
      sym_vec mv = vs[i].n ? vec_interm(VS, vec_scale(VS, wb->mprime, vs[i])) : vec_zero();
      for (int j = i; j < n; j++) e[k++] = mv.n && vs[j].n ? vec_dot(VS, vs[j], mv) : zero(w);
    }
  }
  sym_hoist_consts(CTX, (int)(2 * m), e, e);
  long own = total_ops(sym_count(CTX, (int)m, e)), par = total_ops(sym_count(CTX, (int)m, e + m));
  free(e);
  return par * 100 < own * 95;
}

/* ---- Step 3: mass matrix (Eqs. 43, 44) and force array (Eq. 46) ---- */
static void dynamics(mb_work* w) {
  mb_system* sys = w->sys;
  int n = sys->n;
  const size_t nn = (size_t)n * (size_t)n + 1;
  sym_expr*** Mt = base_calloc_counted(nn, sizeof *Mt); /* term lists per entry */
  int* Mn = base_calloc_counted(nn, sizeof *Mn);
  int nb = w->m->nbodies;
  sym_expr*** fterms = calloc((size_t)n + 1, sizeof *fterms);
  int* fn = calloc((size_t)n + 1, sizeof *fn);
  sym_vec* Iw = malloc((size_t)(n + 1) * sizeof *Iw);
  sym_vec* mv = malloc((size_t)(n + 1) * sizeof *mv);
  sym_vec* wiA = malloc((size_t)(n + 1) * sizeof *wiA);
  sym_vec* viA = malloc((size_t)(n + 1) * sizeof *viA);
  int ok = Mt && Mn && fterms && fn && Iw && mv && wiA && viA;
  /* the term lists grow as n^2 nb: counted against the memory limit */
  const size_t mcap = (size_t)(2 * nb + 1), fcap = (size_t)(4 * nb + w->npairs + 1);
  for (int i = 0; ok && i < n * n; i++) ok = (Mt[i] = base_calloc_counted(mcap, sizeof **Mt)) != NULL;
  for (int i = 0; ok && i < n; i++) ok = (fterms[i] = base_calloc_counted(fcap, sizeof **fterms)) != NULL;
  if (!ok) {
    char msg[200];
    snprintf(msg, sizeof msg, "the mass matrix of %d dofs: %s", n, base_oom_message());
    report(w, msg);
    nb = 0;
  }
  for (int b = 0; b < nb; b++) {
    mb_work_body* wb = &w->wb[b];
    int has_m = !sym_is_zero(wb->mprime);
    int has_I = wb->I.n > 0;
    sym_vec Fs = vec_interm(VS, wb->F);
    sym_vec Ts = vec_interm(VS, wb->Tk);
    sym_vec Tin = vec_zero();
    if (has_I)
      Tin = vec_interm(VS, vec_add(VS, vec_dot_dyad(VS, wb->arem, wb->I),
                                   vec_cross(VS, wb->w, dyad_dot_vec(VS, wb->I, wb->w))));
    sym_vec Tnet = vec_sub(VS, Ts, Tin);
    /* the basis of the rotational terms: B's own, or its parent's when that is leaner */
    sym_dyad I = wb->I;
    const sym_vec* wi = wb->wi;
    if (has_I && inertia_in_parent(w, b, &I, wiA)) wi = wiA;
    /* the basis of the translational terms (Eq. 43) and of a_rem with them (Eq. 46) */
    const sym_vec* vt = wb->vi;
    sym_vec arem = wb->arem_t;
    if (has_m && velocities_in_parent(w, b, viA)) {
      vt = viA;
      arem = vec_interm(VS, vec_express(VS, wb->arem_t, mb_frame_of(w, w->m->bodies[b].parent)));
    }
    for (int i = 0; i < n; i++) {
      Iw[i] = has_I && wi[i].n ? vec_interm(VS, dyad_dot_vec(VS, I, wi[i])) : vec_zero();
      mv[i] = has_m && vt[i].n ? vec_interm(VS, vec_scale(VS, wb->mprime, vt[i])) : vec_zero();
    }
    for (int i = 0; i < n; i++) {
      const sym_vec* vhat = NULL;
      int nat = wb->native[i];
      if (nat >= 0) vhat = &w->wb[nat].vi[i];
      sym_expr* t;
      if (wb->wi[i].n && Tnet.n) {
        t = vec_dot(VS, Tnet, wb->wi[i]);
        if (!sym_is_zero(t)) fterms[i][fn[i]++] = t;
      }
      if (vhat && vhat->n && Fs.n) {
        t = vec_dot(VS, Fs, *vhat);
        if (!sym_is_zero(t)) fterms[i][fn[i]++] = t;
      }
      if (mv[i].n) {
        t = sym_neg(CTX, vec_dot(VS, arem, mv[i]));
        if (!sym_is_zero(t)) fterms[i][fn[i]++] = t;
      }
      for (int j = i; j < n; j++) {
        sym_expr* e = zero(w);
        if (Iw[i].n && wi[j].n) e = vec_dot(VS, wi[j], Iw[i]);
        if (mv[i].n && vt[j].n) {
          int natj = wb->native[j];
          sym_expr* tr;
          if (nat != b && natj != b && nat >= 0 && natj >= 0)
            tr = sym_mul(CTX, wb->mprime, vec_dot(VS, w->wb[natj].vi[j], *vhat)); /* Eq. 44 */
          else
            tr = vec_dot(VS, vt[j], mv[i]); /* Eq. 43 */
          e = sym_add(CTX, e, tr);
        }
        if (!sym_is_zero(e)) Mt[i * n + j][Mn[i * n + j]++] = e;
      }
    }
  }
  /* moments between two bodies: T.(w_i^B - w_i^A), where the two partials cancel unless speed
   * i turns B relative to A */
  for (int k = 0; ok && k < w->npairs; k++) {
    const mb_pair_moment* pm = &w->pairs[k];
    int b = pm->body, a = pm->reaction;
    sym_vec T = pm->T;
    if (joint_path(w, a, b) < 0 && joint_path(w, b, a) >= 0) { /* A below B: -T on A */
      b = pm->reaction;
      a = pm->body;
      T = vec_neg(VS, T);
    }
    int path = joint_path(w, a, b);
    for (int i = 0; i < n; i++) {
      /* w_i^B - w_i^A: the axes of the one-dof joints between them that speed i turns, or
       * (through a joint whose speeds are not relative ones) the difference itself */
      sym_vec d = vec_zero();
      if (path > 0) {
        for (int c = b; c != a; c = w->m->bodies[c].parent) {
          const mdl_body* mc = &w->m->bodies[c];
          if (mc->nrot == 1 && mc->rot_dof[0] == i)
            d = vec_add(VS, d, vec_unit(VS, w->wb[c].axis_frame, w->wb[c].axis));
        }
      } else {
        d = vec_sub(VS, w->wb[b].wi[i], w->wb[a].wi[i]);
      }
      sym_expr* t = d.n ? vec_dot(VS, T, d) : NULL;
      if (t && !sym_is_zero(t)) fterms[i][fn[i]++] = t;
    }
  }
  for (int i = 0; ok && i < n; i++) {
    sys->f[i] = sym_addn(CTX, fn[i], fterms[i]);
    for (int j = i; j < n; j++) {
      sym_expr* e = sym_addn(CTX, Mn[i * n + j], Mt[i * n + j]);
      sys->M[i * n + j] = sys->M[j * n + i] = e;
    }
  }
  for (int i = 0; Mt && i < n * n; i++) base_free_counted(Mt[i], mcap, sizeof **Mt);
  for (int i = 0; fterms && i < n; i++) base_free_counted(fterms[i], fcap, sizeof **fterms);
  base_free_counted(Mt, nn, sizeof *Mt);
  base_free_counted(Mn, nn, sizeof *Mn);
  free(fterms);
  free(fn);
  free(Iw);
  free(mv);
  free(wiA);
  free(viA);
}

/* ---- symbolic solve of M u' = f: LDL^T in the order with the fewest operations ---- */

/* eliminating p from the graph of a symmetric zero pattern connects its remaining neighbours;
 * returns the fill-ins that makes */
static int eliminate(int n, char* adj, char* done, int p) {
  int fill = 0;
  done[p] = 1;
  for (int i = 0; i < n; i++) {
    if (done[i] || !adj[p * n + i]) continue;
    for (int j = i + 1; j < n; j++) {
      if (done[j] || !adj[p * n + j] || adj[i * n + j]) continue;
      adj[i * n + j] = adj[j * n + i] = 1;
      fill++;
    }
  }
  return fill;
}

/* a minimum-degree order of M's zero pattern (order != NULL), or the fill of a given one
 * (order_in); returns the fill, -1 without memory */
static int elimination(int n, const sym_expr* const* M, const int* order_in, int* order) {
  char* adj = calloc((size_t)n * n, 1);
  char* done = calloc((size_t)n, 1);
  if (!adj || !done) {
    free(adj);
    free(done);
    return -1;
  }
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) adj[i * n + j] = i != j && !sym_is_zero(M[i * n + j]);
  int fill = 0;
  for (int k = 0; k < n; k++) {
    int best = order_in ? order_in[k] : -1, bestdeg = n + 1;
    for (int i = 0; !order_in && i < n; i++) {
      if (done[i]) continue;
      int deg = 0;
      for (int j = 0; j < n; j++) deg += !done[j] && adj[i * n + j];
      if (deg < bestdeg) {
        bestdeg = deg;
        best = i;
      }
    }
    if (order) order[k] = best;
    fill += eliminate(n, adj, done, best);
  }
  free(adj);
  free(done);
  return fill;
}

/* a pivot of the mass matrix is exactly zero: the dof moves nothing that has mass or inertia */
void mb_singular_dof(mb_work* w, int dof) {
  const mdl_dof* d = &w->m->dofs[dof];
  const mdl_body* b = &w->m->bodies[d->body];
  if (d->is_rotation)
    base_error(w->diags, BASE_ERR_MATH, d->loc,
               "the mass matrix is singular: rotation '%s' of body '%s' turns no mass or inertia; "
               "give '%s' or a body it carries an inertia about the axis or a mass off it, or "
               "remove the dof",
               d->name, b->name, b->name);
  else
    base_error(w->diags, BASE_ERR_MATH, d->loc,
               "the mass matrix is singular: translation '%s' of body '%s' moves no mass; give "
               "'%s' or a body it carries a mass, or remove the dof",
               d->name, b->name, b->name);
}

/* The system the solve factors: Kane's M and f, or, with speeds combined, T^T M T and T^T f.
 * Combination c = (i, j, s) takes v_i = u_i and u_j = v_j + s v_i (s = +-1): row and column i
 * of M gain s times row and column j, and f_i gains s f_j. A rotor's speed relative to a body
 * whose own speed turns it about the same axis is the classic case: the two rows of M differ
 * only by the body's terms, and with the rotor's absolute speed the body's row loses the
 * rotor's and everything it carries. */
typedef struct {
  sym_expr** M; /* n*n */
  sym_expr** f; /* n */
  int ncomb;
  int* comb; /* 3 per combination: i, j, s */
} solve_sys;

/* S's M = L D L^T in order o, then u' = T L^-T D^-1 L^-1 f into udot (by dof); L (n*n, by position
 * in the order) and invD (n) are filled in. Returns 1, 0 on a zero pivot (the dof in *bad) or
 * without memory (*bad = -1). */
static int factor(mb_work* w, const solve_sys* S, const int* o, sym_expr** L, sym_expr** invD,
                  sym_expr** udot, int* bad) {
  mb_system* sys = w->sys;
  int n = sys->n;
  sym_expr *const *M = S->M, *const *f = S->f;
  /* W_ij = L_ij D_j, computed with one shared reciprocal per pivot */
  sym_expr** W = calloc((size_t)n * n, sizeof *W);
  sym_expr** t = malloc((size_t)(n + 1) * sizeof *t);
  sym_expr** y = calloc((size_t)n, sizeof *y);
  int ok = W && t && y;
  *bad = -1;
  for (int i = 0; ok && i < n * n; i++) L[i] = zero(w);
  for (int j = 0; ok && j < n; j++) {
    for (int i = j; i < n; i++) {
      int m = 0;
      t[m++] = M[o[i] * n + o[j]];
      for (int k = 0; k < j; k++)
        if (!sym_is_zero(L[i * n + k]) && !sym_is_zero(W[j * n + k]))
          t[m++] = sym_neg(CTX, sym_mul(CTX, L[i * n + k], W[j * n + k]));
      sym_expr* s = sym_interm(CTX, sym_addn(CTX, m, t));
      if (i == j) {
        if (sym_is_zero(s)) {
          *bad = o[j];
          ok = 0;
          break;
        }
        invD[j] = sym_interm(CTX, sym_div(CTX, sym_one(CTX), s));
        L[j * n + j] = sym_one(CTX);
        W[j * n + j] = s;
      } else {
        W[i * n + j] = s;
        L[i * n + j] = sym_is_zero(s) ? zero(w) : sym_interm(CTX, sym_mul(CTX, s, invD[j]));
      }
    }
  }
  /* forward, diagonal, backward */
  for (int i = 0; ok && i < n; i++) {
    int m = 0;
    t[m++] = f[o[i]];
    for (int k = 0; k < i; k++)
      if (!sym_is_zero(L[i * n + k])) t[m++] = sym_neg(CTX, sym_mul(CTX, L[i * n + k], y[k]));
    y[i] = sym_interm(CTX, sym_addn(CTX, m, t));
  }
  for (int i = n - 1; ok && i >= 0; i--) {
    int m = 0;
    t[m++] = sym_mul(CTX, y[i], invD[i]);
    for (int k = i + 1; k < n; k++)
      if (!sym_is_zero(L[k * n + i])) t[m++] = sym_neg(CTX, sym_mul(CTX, L[k * n + i], udot[o[k]]));
    udot[o[i]] = sym_interm(CTX, sym_addn(CTX, m, t));
  }
  /* u' = T v' for the combined speeds v, the last combination first */
  for (int c = S->ncomb - 1; ok && c >= 0; c--) {
    const int* k = S->comb + 3 * c;
    udot[k[1]] = sym_interm(CTX, k[2] > 0 ? sym_add(CTX, udot[k[1]], udot[k[0]])
                                          : sym_sub(CTX, udot[k[1]], udot[k[0]]));
  }
  free(W);
  free(t);
  free(y);
  return ok && !sym_error(CTX);
}

/* operations of q' and u' as the generated code computes them (parameter-only parts become
 * constants), in d (nq + n entries of room) */
static sym_opcount count_qu(mb_work* w, const sym_expr* const* udot, sym_expr** d) {
  mb_system* sys = w->sys;
  memcpy(d, sys->qdot, (size_t)sys->nq * sizeof *d);
  memcpy(d + sys->nq, udot, (size_t)sys->n * sizeof *d);
  sym_hoist_consts(CTX, sys->nq + sys->n, d, d);
  return sym_count(CTX, sys->nq + sys->n, d);
}

/* The operations the solve adds to M and f, estimated for the order search without building a
 * tape: each node reachable from u' that is not an entry of M or f (those cost the same in any
 * order) nor a parameter-only constant (computed once, in kf_constants) costs its operands less
 * one, with the constant factors or terms of a product or sum taken as one; a negative power is
 * a divide. The count the generator reports (sym_count) then checks the order found. */
static long cost_dfs(const sym_expr* e, char* mark, uint32_t cap) {
  if (e->id >= cap || mark[e->id]) return 0;
  mark[e->id] = 1;
  if (e->flags & SYM_F_CONST) return 0;
  if (e->kind == SYM_SYMBOL) return e->fn == SYM_INTERM && e->def ? cost_dfs(e->def, mark, cap) : 0;
  if (e->kind == SYM_NUM) return 0;
  long c = 0;
  int terms = 0, consts = 0;
  for (uint32_t k = 0; k < e->n; k++) {
    c += cost_dfs(e->args[k], mark, cap);
    if (e->args[k]->flags & SYM_F_CONST)
      consts = 1;
    else
      terms++;
  }
  if (e->kind == SYM_ADD) return c + terms + (consts || e->num != 0.0) - 1;
  if (e->kind == SYM_MUL) return c + terms + (consts || fabs(e->num) != 1.0) - 1;
  return c + 1; /* a function, a power (a square is a multiply, a reciprocal a divide), a branch */
}

static long solve_cost(mb_work* w, const solve_sys* S, sym_expr* const* udot) {
  mb_system* sys = w->sys;
  int n = sys->n;
  uint32_t cap = sym_node_count(CTX);
  char* mark = calloc(cap ? cap : 1, 1);
  if (!mark) return -1;
  for (int i = 0; i < n * n + n; i++) {
    const sym_expr* e = i < n * n ? S->M[i] : S->f[i - n * n];
    if (e->id < cap) mark[e->id] = 1;
  }
  long c = 0;
  for (int i = 0; i < n; i++) c += cost_dfs(udot[i], mark, cap);
  free(mark);
  return c;
}

/* The order is a judgment on operations, not only on fill: a pivot that is a constant costs no
 * divide and makes its column of L constants times entries, and small variables drop products
 * of small entries. Starting from the minimum-degree order, each pass estimates every exchange
 * of two places in the order (solve_cost), counts the ORDER_SEARCH_EXACT most promising as the
 * generator reports them (sym_count, which sees the sharing the estimate cannot), and makes
 * the best if it lowers the count of q' and u'; at most ORDER_SEARCH_PASSES passes. (The
 * estimate ranks the exchanges loosely: on the small-variable spacecraft the best exchange of
 * a pass can be its 25th by the estimate. Counting all of them, and passes to the end, takes
 * that model from 394 / 532 to 388 / 521 at 195820b, in five times the time, past the
 * generation target.)
 * Done for
 * sparse mass matrices (at least n structural zeros: on a dense one the orders differ by a few
 * operations) of at most ORDER_SEARCH_MAX_DOF speeds. */
#define ORDER_SEARCH_MAX_DOF 12
/* trial = o with places a and b exchanged */
static void exchanged(int* trial, const int* o, int n, int a, int b) {
  memcpy(trial, o, (size_t)n * sizeof *trial);
  trial[a] = o[b];
  trial[b] = o[a];
}
#define ORDER_SEARCH_PASSES 8
#define ORDER_SEARCH_EXACT 4

/* whether row i of M2 has fewer nonzeros off the diagonal than that of M, or as many and
 * fewer that are not constants */
static int simpler_row(mb_work* w, const sym_expr* const* M2, const sym_expr* const* M, int i) {
  int n = w->sys->n, nz = 0, nc = 0;
  for (int k = 0; k < n; k++) {
    if (k == i) continue;
    nz += !sym_is_zero(M2[i * n + k]) - !sym_is_zero(M[i * n + k]);
    nc += !(M2[i * n + k]->flags & SYM_F_CONST) - !(M[i * n + k]->flags & SYM_F_CONST);
  }
  return nz < 0 || (nz == 0 && nc < 0);
}

/* S's M and f with the combination (i, j, s) applied, into M2 and f2 */
static void combined(mb_work* w, const solve_sys* S, int i, int j, int s, sym_expr** M2,
                     sym_expr** f2) {
  int n = w->sys->n;
  sym_expr *const *M = S->M, *const *f = S->f;
  memcpy(M2, M, (size_t)n * n * sizeof *M2);
  memcpy(f2, f, (size_t)n * sizeof *f2);
  sym_expr* sn = sym_num(CTX, (double)s);
  for (int k = 0; k < n; k++)
    if (k != i) M2[i * n + k] = M2[k * n + i] = sym_add(CTX, M[i * n + k], sym_mul(CTX, sn, M[j * n + k]));
  /* s M_ij twice, not 2 s M_ij: a sum times +-1 is distributed, so its terms cancel */
  sym_expr* sij = sym_mul(CTX, sn, M[i * n + j]);
  sym_expr* t[4] = {M[i * n + i], sij, sij, M[j * n + j]};
  M2[i * n + i] = sym_addn(CTX, 4, t);
  f2[i] = sym_add(CTX, f[i], sym_mul(CTX, sn, f[j]));
}

/* operations of q' and u' with S factored in the minimum-degree order of its pattern; -1 when a
 * pivot is zero or memory ran out */
static long combined_cost(mb_work* w, const solve_sys* S, int* o, sym_expr** L, sym_expr** invD,
                          sym_expr** udot, sym_expr** d) {
  int bad;
  if (elimination(w->sys->n, (const sym_expr* const*)S->M, NULL, o) < 0 ||
      !factor(w, S, o, L, invD, udot, &bad))
    return -1;
  return total_ops(count_qu(w, (const sym_expr* const*)udot, d));
}

/* The choice of speeds the solve makes: combinations (i, j, +-1) of two speeds, each tried
 * where it leaves row i of M simpler (simpler_row), and made, the best of each round first, while
 * it lowers the count of q' and u' (in the minimum-degree order; the order search follows).
 * At most n combinations (S->comb has room for n + 1); for models the order search is made
 * for. */
static int combine_speeds(mb_work* w, solve_sys* S, int* o, sym_expr** L, sym_expr** invD,
                          sym_expr** udot, sym_expr** d) {
  int n = w->sys->n;
  size_t nn = (size_t)n * n;
  sym_expr** M2 = malloc(2 * (nn + n) * sizeof *M2);
  if (!M2) return 0;
  sym_expr **f2 = M2 + nn, **Mb = f2 + n, **fb = Mb + nn;
  long best = combined_cost(w, S, o, L, invD, udot, d);
  int ok = best >= 0;
  while (ok && S->ncomb < n) {
    int bi = -1, bj = -1, bs = 0;
    for (int i = 0; ok && i < n; i++)
      for (int j = 0; ok && j < n; j++)
        for (int s = -1; i != j && s <= 1; s += 2) {
          if (sym_is_zero(S->M[i * n + j])) continue;
          combined(w, S, i, j, s, M2, f2);
          if (!simpler_row(w, (const sym_expr* const*)M2, (const sym_expr* const*)S->M, i))
            continue;
          int* k = S->comb + 3 * S->ncomb; /* the trial's combination, after S's */
          k[0] = i, k[1] = j, k[2] = s;
          solve_sys T = {M2, f2, S->ncomb + 1, S->comb};
          long c = combined_cost(w, &T, o, L, invD, udot, d);
          if (c >= 0 && c < best) {
            best = c;
            bi = i, bj = j, bs = s;
            memcpy(Mb, M2, (nn + n) * sizeof *M2);
          }
          if (sym_error(CTX)) ok = 0;
        }
    if (bi < 0) break;
    memcpy(S->M, Mb, nn * sizeof *Mb);
    memcpy(S->f, fb, (size_t)n * sizeof *fb);
    int* k = S->comb + 3 * S->ncomb++;
    k[0] = bi, k[1] = bj, k[2] = bs;
    ok = combined_cost(w, S, o, L, invD, udot, d) == best;
  }
  free(M2);
  return ok;
}

static void solve(mb_work* w) {
  mb_system* sys = w->sys;
  int n = sys->n;
  if (!n) return;
  size_t nn = (size_t)n * n;
  int* o = sys->order = base_arena_alloc(&sys->arena, (size_t)n * sizeof *sys->order);
  sys->L = base_arena_alloc(&sys->arena, nn * sizeof *sys->L);
  sys->invD = base_arena_alloc(&sys->arena, (size_t)n * sizeof *sys->invD);
  int* trial = malloc((size_t)n * sizeof *trial);
  sym_expr** L = malloc(nn * sizeof *L);
  sym_expr** invD = malloc((size_t)n * sizeof *invD);
  sym_expr** udot = malloc((size_t)n * sizeof *udot);
  sym_expr** d = malloc((size_t)(sys->nq + n) * sizeof *d);
  solve_sys S = {base_arena_alloc(&sys->arena, nn * sizeof *S.M),
                 base_arena_alloc(&sys->arena, (size_t)n * sizeof *S.f), 0,
                 base_arena_alloc(&sys->arena, 3 * ((size_t)n + 1) * sizeof *S.comb)};
  int bad = -1;
  int ok = o && sys->L && sys->invD && trial && L && invD && udot && d && S.M && S.f && S.comb;
  if (ok) {
    memcpy(S.M, sys->M, nn * sizeof *S.M);
    memcpy(S.f, sys->f, (size_t)n * sizeof *S.f);
  }
  ok = ok && elimination(n, (const sym_expr* const*)S.M, NULL, o) >= 0 &&
       factor(w, &S, o, sys->L, sys->invD, sys->udot, &bad);
  sys->nzeros = 0;
  for (size_t i = 0; i < nn; i++) sys->nzeros += sym_is_zero(sys->M[i]);
  int search = n <= ORDER_SEARCH_MAX_DOF && sys->nzeros >= n; /* the speeds, then the order */
  if (ok && search)
    ok = combine_speeds(w, &S, o, L, invD, udot, d) &&
         factor(w, &S, o, sys->L, sys->invD, sys->udot, &bad);
  if (ok && search) {
    int npairs = n * (n - 1) / 2, tbad;
    long* est = malloc((size_t)npairs * sizeof *est);
    int* pa = malloc((size_t)npairs * 2 * sizeof *pa); /* the places each exchange swaps */
    long best = total_ops(count_qu(w, (const sym_expr* const*)sys->udot, d));
    for (int a = 0, k = 0; pa && a < n; a++)
      for (int b = a + 1; b < n; b++, k++) {
        pa[2 * k] = a;
        pa[2 * k + 1] = b;
      }
    for (int pass = 0; ok && est && pa && pass < ORDER_SEARCH_PASSES; pass++) {
      /* every exchange estimated, then the ORDER_SEARCH_EXACT most promising counted */
      for (int k = 0; k < npairs; k++) {
        exchanged(trial, o, n, pa[2 * k], pa[2 * k + 1]);
        est[k] = factor(w, &S, trial, L, invD, udot, &tbad) ? solve_cost(w, &S, udot) : -1;
        if (est[k] < 0 && tbad < 0) ok = 0; /* out of memory; a zero pivot rules it out */
      }
      int chosen = -1;
      long round_best = best;
      for (int e = 0; ok && e < ORDER_SEARCH_EXACT; e++) {
        int pick = -1;
        for (int k = 0; k < npairs; k++)
          if (est[k] >= 0 && (pick < 0 || est[k] < est[pick])) pick = k;
        if (pick < 0) break;
        est[pick] = -1;
        exchanged(trial, o, n, pa[2 * pick], pa[2 * pick + 1]);
        if (!factor(w, &S, trial, L, invD, udot, &tbad)) continue;
        long c = total_ops(count_qu(w, (const sym_expr* const*)udot, d));
        if (c < round_best) {
          round_best = c;
          chosen = pick;
        }
      }
      if (chosen < 0) break;
      exchanged(trial, o, n, pa[2 * chosen], pa[2 * chosen + 1]);
      memcpy(o, trial, (size_t)n * sizeof *o);
      best = round_best;
    }
    free(est);
    free(pa);
    if (ok) ok = factor(w, &S, o, sys->L, sys->invD, sys->udot, &bad);
  }
  if (ok) {
    sys->fill = elimination(n, (const sym_expr* const*)S.M, o, NULL);
    sys->ncomb = S.ncomb;
    sys->comb = S.comb;
    sys->Mc = S.M;
    sys->fc = S.f;
    ok = sys->fill >= 0;
  }
  free(trial);
  free(L);
  free(invD);
  free(udot);
  free(d);
  if (!ok && bad >= 0)
    mb_singular_dof(w, bad);
  else if (!ok)
    oom(w);
}

/* ---- the formulation: both formed, the leaner (or the one asked for) chosen ---- */
const char* const mb_formulation_names[MB_NFORMS] = {"kane", "recursive", "mixed"};

/* the subtrees under N (at most MIX_MAX_SUBTREES): every assignment of the two formulations to
 * them is counted, and the leanest, when leaner than `best` (a pure one), becomes the mixed
 * formulation; returns whether it did */
#define MIX_MAX_SUBTREES 6
static int mix(mb_work* w, int best) {
  mb_system* sys = w->sys;
  const mdl_model* m = w->m;
  int n = sys->n, nb = m->nbodies, nroots = 0;
  int* root = malloc((size_t)(nb ? nb : 1) * sizeof *root); /* per body: its subtree's index */
  sym_expr** d = malloc((size_t)(2 * n + 1) * sizeof *d);
  if (!root || !d) {
    free(root);
    free(d);
    oom(w);
    return 0;
  }
  for (int b = 0; b < nb; b++) /* parents come before their children */
    root[b] = m->bodies[b].parent < 0 ? nroots++ : root[m->bodies[b].parent];
  long best_total = total_ops(sys->ops[best]);
  unsigned best_set = 0;
  sym_opcount best_ops = {0};
  if (nroots >= 2 && nroots <= MIX_MAX_SUBTREES) {
    /* bit r of `set`: subtree r by Kane's; 0 and all ones are the pure formulations */
    for (unsigned set = 1; set + 1 < (1u << nroots) && !failed(w); set++) {
      memcpy(d, sys->qdot, (size_t)n * sizeof *d);
      for (int i = 0; i < n; i++) {
        int f = (set >> root[m->dofs[i].body]) & 1 ? MB_FORM_KANE : MB_FORM_RECURSIVE;
        d[n + i] = sys->udot_of[f][i];
      }
      sym_hoist_consts(CTX, 2 * n, d, d);
      sym_opcount c = sym_count(CTX, 2 * n, d);
      if (total_ops(c) < best_total) {
        best_total = total_ops(c);
        best_set = set;
        best_ops = c;
      }
    }
  }
  int mixed = best_set != 0 && !failed(w);
  if (mixed) {
    sys->udot_of[MB_FORM_MIXED] = base_arena_alloc(&sys->arena, (size_t)n * sizeof *sys->udot);
    sys->subtree_form = base_arena_alloc(&sys->arena, (size_t)nb * sizeof *sys->subtree_form);
    if (!sys->udot_of[MB_FORM_MIXED] || !sys->subtree_form) {
      oom(w);
      mixed = 0;
    }
  }
  if (mixed) {
    for (int b = 0; b < nb; b++)
      sys->subtree_form[b] = (best_set >> root[b]) & 1 ? MB_FORM_KANE : MB_FORM_RECURSIVE;
    for (int i = 0; i < n; i++)
      sys->udot_of[MB_FORM_MIXED][i] = sys->udot_of[sys->subtree_form[m->dofs[i].body]][i];
    sys->ops[MB_FORM_MIXED] = best_ops;
    sys->formed[MB_FORM_MIXED] = 1;
  }
  free(root);
  free(d);
  return mixed;
}

static void choose(mb_work* w) {
  mb_system* sys = w->sys;
  int n = sys->n;
  const char* want = getenv("KANEFMU_FORMULATION");
  int forced = -1;
  if (want && *want && strcmp(want, "auto") != 0) {
    for (int f = 0; f < 2; f++)
      if (!strcmp(want, mb_formulation_names[f])) forced = f;
    if (forced < 0) {
      base_error(w->diags, BASE_ERR_INPUT, (base_loc){w->m->file, 0, 0},
                 "KANEFMU_FORMULATION is '%s': expected kane, recursive or auto", want);
      return;
    }
  }
  size_t nn = (size_t)(n ? n : 1);
  int nq = sys->nq;
  sym_expr** d = malloc(((size_t)nq + nn) * sizeof *d);
  if (!d) {
    oom(w);
    return;
  }
  for (int f = 0; f < 2 && !failed(w); f++) {
    /* Kane's mass matrix and its factorisation cost O(n^3) to form and grow as n^2.4 in
     * operations: past MB_KANE_MAX_DOF speeds (where it is already many times the recursive
     * count) it is only formed when asked for */
    if (f == MB_FORM_KANE && n > MB_KANE_MAX_DOF && forced != MB_FORM_KANE) continue;
    if (f == MB_FORM_RECURSIVE && forced == MB_FORM_KANE && n > MB_KANE_MAX_DOF) continue;
    sys->udot_of[f] = base_arena_alloc(&sys->arena, nn * sizeof *sys->udot_of[f]);
    if (!sys->udot_of[f]) {
      oom(w);
      break;
    }
    if (f == MB_FORM_KANE) {
      dynamics(w);
      solve(w);
      memcpy(sys->udot_of[f], sys->udot, (size_t)n * sizeof *sys->udot);
    } else {
      mb_recursive(w, sys->udot_of[f]);
    }
    if (failed(w)) break;
    sys->formed[f] = 1;
    sys->ops[f] = count_qu(w, (const sym_expr* const*)sys->udot_of[f], d);
  }
  free(d);
  if (failed(w)) return;
  int best = !sys->formed[MB_FORM_KANE] ||
                     (sys->formed[MB_FORM_RECURSIVE] &&
                      total_ops(sys->ops[MB_FORM_RECURSIVE]) < total_ops(sys->ops[MB_FORM_KANE]))
                 ? MB_FORM_RECURSIVE
                 : MB_FORM_KANE;
  if (forced < 0 && sys->formed[MB_FORM_KANE] && sys->formed[MB_FORM_RECURSIVE] && mix(w, best))
    best = MB_FORM_MIXED;
  sys->formulation = forced >= 0 ? (mb_formulation)forced : (mb_formulation)best;
  memcpy(sys->udot, sys->udot_of[sys->formulation], (size_t)n * sizeof *sys->udot);
}

static void ensure_frame(mb_work* w, int b, char* state);

/* the frames of the bodies whose unit vectors an expression of body b uses, however many */
static void ensure_frames_used(mb_work* w, const mdl_ast* a, int b, char* state) {
  if (!a) return;
  if (a->kind == MDL_NAME && a->ref == MDL_REF_UNIT && a->index >= 0 && a->index != b)
    ensure_frame(w, a->index, state);
  for (int k = 0; k < a->n; k++) ensure_frames_used(w, a->a[k], b, state);
}

/* frames in dependency order: a joint's rot and ref may be written in the unit vectors of any
 * body whose axes stay parallel to the parent's, wherever it is defined in the file */
static void ensure_frame(mb_work* w, int b, char* state) {
  if (state[b] == 2) return;
  const mdl_body* mb = &w->m->bodies[b];
  if (state[b] == 1) {
    base_error(w->diags, BASE_ERR_INPUT, mb->loc,
               "the orientation of body '%s' depends on itself through rot/ref directions",
               mb->name);
    return;
  }
  state[b] = 1;
  if (mb->parent >= 0) ensure_frame(w, mb->parent, state);
  ensure_frames_used(w, mb->d_rot, b, state);
  ensure_frames_used(w, mb->d_ref, b, state);
  if (!w->diags || !w->diags->nerrors) {
    setup_frame(w, b);
    if (!w->wb[b].frame)
      base_error(w->diags, vec_error(w->vs) && base_memory_exhausted() ? BASE_ERR_MEMORY : BASE_ERR_LIMIT,
                 mb->loc, "cannot make the frame of body '%s': %s", mb->name,
                 vec_error(w->vs) ? vec_error(w->vs) : "no frame");
  }
  state[b] = 2;
}

/* the margin of each 3-rotation joint with angles to its singular attitude, where q2 = +-90 deg
 * (axes i j k, e.g. 1 2 3) or q2 = 0, 180 deg (axes i j i, e.g. 3 1 3) and q1' q3' grow without
 * bound: |cos q2| or |sin q2| */
static void singular_margins(mb_work* w) {
  mb_system* sys = w->sys;
  sys->nsing = 0;
  for (int b = 0; b < w->m->nbodies; b++) {
    const mdl_body* mb = &w->m->bodies[b];
    if (mb->nrot != 3 || mb->euler) continue;
    sym_expr* q2 = sys->qa[mb->rot_dof[1]];
    int proper = mb->rot_axes[0] == mb->rot_axes[2];
    sys->sing_body[sys->nsing] = b;
    sys->sing[sys->nsing++] = sym_fun1(CTX, SYM_ABS, sym_fun1(CTX, proper ? SYM_SIN : SYM_COS, q2));
  }
}

/* ---- driver ---- */
static mb_system* formulate(const mdl_model* m, base_diags* diags) {
  double t0 = base_now_ms();
  mb_system* sys = calloc(1, sizeof *sys);
  if (!sys) return NULL;
  base_arena_init(&sys->arena);
  sys->model = m;
  sys->ctx = sym_ctx_new();
  sys->vs = vec_sys_new(sys->ctx);
  int n = sys->n = m->ndofs, nq = sys->nq = m->ncoords;
  size_t nn = (size_t)(n ? n : 1), nnq = (size_t)(nq ? nq : 1);
  sys->q = base_arena_alloc(&sys->arena, nnq * sizeof *sys->q);
  sys->qa = base_arena_alloc(&sys->arena, nn * sizeof *sys->qa);
  sys->u = base_arena_alloc(&sys->arena, nn * sizeof *sys->u);
  sys->qdot = base_arena_alloc(&sys->arena, nnq * sizeof *sys->qdot);
  sys->sing_body = base_arena_alloc(&sys->arena, (size_t)(m->nbodies + 1) * sizeof *sys->sing_body);
  sys->sing = base_arena_alloc(&sys->arena, (size_t)(m->nbodies + 1) * sizeof *sys->sing);
  sys->udot = base_arena_alloc(&sys->arena, nn * sizeof *sys->udot);
  sys->f = base_arena_alloc(&sys->arena, nn * sizeof *sys->f);
  sys->M = base_arena_alloc(&sys->arena, nn * nn * sizeof *sys->M);
  sys->nbodies = m->nbodies;
  sys->bodies = base_arena_alloc(&sys->arena, (size_t)(m->nbodies + 1) * sizeof *sys->bodies);
  sys->outputs = base_arena_alloc(&sys->arena, (size_t)(m->noutputs + 1) * sizeof *sys->outputs);
  sym_ctx* ctx = sys->ctx;
  char name[160];
  /* parameters, inputs and time first, so their ids (and the output order) are stable */
  for (int k = 0; k < m->nparams; k++) sym_symbol(ctx, SYM_PARAM, k, m->params[k].name);
  for (int k = 0; k < m->ninputs; k++) sym_symbol(ctx, SYM_INPUT, k, m->inputs[k].name);
  sym_symbol(ctx, SYM_TIME, 0, "t");
  for (int k = 0; k < nq && sys->q; k++) sys->q[k] = sym_symbol(ctx, SYM_COORD, k, m->coords[k].name);
  for (int i = 0; i < n && sys->q && sys->qa; i++) {
    /* Euler dofs' angles come with their frames */
    int euler = m->dofs[i].is_rotation && m->bodies[m->dofs[i].body].euler;
    sys->qa[i] = euler ? NULL : sys->q[m->dof_coord[i]];
    snprintf(name, sizeof name, "u_%s", m->dofs[i].name);
    sys->u[i] = sym_symbol(ctx, SYM_SPEED, i, name);
  }
  for (int k = 0; k < m->nsmall && sys->qa; k++)
    sym_declare_small(ctx, m->small_is_speed[k] ? sys->u[m->small[k]] : sys->qa[m->small[k]]);

  mb_work work = {0};
  mb_work* w = &work;
  w->at = -1;
  w->sys = sys;
  w->m = m;
  w->ctx = ctx;
  w->vs = sys->vs;
  w->diags = diags;
  w->N = vec_root(sys->vs, "N");
  w->wb = calloc((size_t)(m->nbodies + 1), sizeof *w->wb);
  w->pairs = calloc((size_t)m->nloads + 1, sizeof *w->pairs);
  char* state = calloc((size_t)m->nbodies + 1, 1);
  if (!w->wb || !w->pairs || !state || !sys->q || !sys->qa || !sys->sing || !sys->sing_body || !sys->u || !sys->qdot || !sys->udot || !sys->f || !sys->M ||
      !sys->bodies || !sys->outputs || sym_error(ctx) || vec_error(sys->vs)) {
    base_error(diags, BASE_ERR_MEMORY, (base_loc){m->file, 0, 0},
               "forming the equations of motion: %s", base_oom_message());
    free(w->wb);
    free(w->pairs);
    free(state);
    mb_free(sys);
    return NULL;
  }
  w->gravity = m->gravity ? vec_express(VS, mb_eval_vector(w, m->gravity, NULL), w->N) : vec_zero();
  for (int b = 0; b < m->nbodies; b++) {
    sys->bodies[b].name = m->bodies[b].name;
    sys->bodies[b].parent = m->bodies[b].parent;
    sys->bodies[b].fixed_into = -1;
  }
  for (int b = 0; b < m->nbodies; b++) ensure_frame(w, b, state);
  free(state);
  singular_margins(w);
  for (int b = 0; b < m->nbodies && !failed(w); b++) setup_geometry(w, w->at = b);
  /* later steps assume every frame and vector is in place */
  if ((diags && diags->nerrors) || vec_error(sys->vs) || sym_error(ctx)) {
    if (!(diags && diags->nerrors)) report(w, vec_error(sys->vs) ? vec_error(sys->vs) : sym_error(ctx));
    free(w->wb);
    free(w->pairs);
    mb_free(sys);
    return NULL;
  }
  /* each step stops at the first failure; w->at is the body it was working on */
  for (int b = m->nbodies - 1; b >= 0 && !failed(w); b--) composite(w, w->at = b);
  for (int b = 0; b < m->nbodies && !failed(w); b++) {
    w->at = b;
    table7(w, b);
    table9(w, b);
    kinematics(w, b);
  }
  w->at = -1;
  if (!failed(w)) loads(w);
  if (!failed(w)) choose(w);
  for (int k = 0; k < m->noutputs && !failed(w); k++)
    sys->outputs[k] = mb_eval_scalar(w, m->outputs[k].expr, NULL);
  free(w->wb);
  free(w->pairs);
  if (!(diags && diags->nerrors)) {
    const char* err = sym_error(ctx);
    if (!err) err = vec_error(sys->vs);
    if (err) report(w, err);
  }
  if (diags && diags->nerrors) {
    mb_free(sys);
    return NULL;
  }
  sys->generation_ms = base_now_ms() - t0;
  return sys;
}

mb_system* mb_formulate(const mdl_model* m, base_diags* diags) {
  /* every failure is an error in a diagnostics list; without the caller's, in a local one */
  base_diags local = {0};
  mb_system* sys = formulate(m, diags ? diags : &local);
  base_diags_free(&local);
  return sys;
}

void mb_free(mb_system* s) {
  if (!s) return;
  vec_sys_free(s->vs);
  sym_ctx_free(s->ctx);
  base_arena_free(&s->arena);
  free(s);
}
