/* mb/recursive: Order(n) equations of motion by the articulated-body algorithm.
 *
 * The same generalized speeds, kinematical equations, composite bodies and applied loads as the
 * Kane formulation of formulate.c (Steps 1 and 2 are shared); only the solution for u' differs:
 * instead of forming the mass matrix and factorising it, three passes over the tree
 * (Featherstone's articulated-body algorithm) give u' in a number of operations proportional to
 * the number of bodies.
 *
 * Notation. Every body B carries 6-vectors of components in its own frame: a motion
 * [omega; v^{B0}] (angular velocity, velocity of the origin B0) or [alpha; a^{B0}] (angular
 * acceleration, acceleration of B0, less gravity: the base is given the acceleration -g), and a
 * force [T about B0; F]. The motion of B follows from its parent A's by
 *     V_B = Gb Rot Ga V_A + S u_B,      A_B = Gb Rot (Ga A_A + cA) + cB + S u'_B,
 * where Ga acts in A's components (the shift to B0 for a joint whose origin is carried by A),
 * Rot changes components from A to B through the rotations of the frame tree (one axis at a
 * time, so the direction cosines stay cos/sin of one coordinate), Gb acts in B's components (it
 * drops A's angular motion where B's rotation speeds are its body-axis angular velocity, and
 * maps it to B0 where B's translation speeds are its mass center's velocity), S has one column per
 * speed of the joint, and cA, cB are the velocity-product (remainder) accelerations. A force on B
 * acts on A as Ga^T Rot^T Gb^T f (virtual power), an inertia as Ga^T Rot^T Gb^T I Gb Rot Ga.
 *
 * Inertia of B about B0 in B: m = m^{B'}, first moment h = m r^{B0 B*}, I0 = composite inertia
 * about B* plus m (|r|^2 1 - r r). Bias force p = [w x I0 w - T0; w x (w x h) - F] with the
 * applied loads (F, T about the reference point) of formulate.c.
 *
 * Every stored component is an intermediate variable (or a derived constant when it depends on
 * parameters only), so sums are not flattened into their users and the tape shares them.
 */
#include <stdlib.h>
#include <string.h>

#include "mb/internal.h"

#define CTX (w->ctx)
#define VS (w->vs)

typedef struct {
  const vec_frame* A;  /* parent frame (N for a root) */
  const vec_frame* B;  /* own frame */
  int parent;
  int k;               /* speeds of the joint */
  int dof[6];          /* their dof indices: rotations, then translations */
  sym_expr* S[6][6];   /* S[col][row], B components */
  int ga;              /* Ga is the shift by r (A's components) */
  sym_expr* r[3];      /* r^{A0 B0}, A components */
  sym_expr* Gb[36];    /* NULL entries: Gb is the identity */
  int gb_identity;
  sym_expr* V[6];      /* motion, B components */
  sym_expr* cA[6];     /* remainder added in A's components after Ga */
  sym_expr* cB[6];     /* remainder added in B's components */
  sym_expr* c[6];      /* total remainder, B components: Gb Rot cA + cB */
  sym_expr* IA[36];    /* articulated inertia, symmetric */
  sym_expr* pA[6];     /* articulated bias force */
  sym_expr* U[6][6];   /* U[col] = IA S_col */
  sym_expr* Dinv[36];  /* (S^T U)^-1, k x k */
  sym_expr* ures[6];   /* -S^T pA */
  sym_expr* Acc[6];    /* acceleration, B components */
} rbody;

static sym_expr* Z(mb_work* w) { return sym_zero(CTX); }
static sym_expr* I(mb_work* w, sym_expr* e) { return sym_interm(CTX, e); }

/* sum_k a[k] b[k] over the nonzero products */
static sym_expr* dotn(mb_work* w, int n, sym_expr* const* a, int as, sym_expr* const* b, int bs) {
  sym_expr* t[36];
  int m = 0;
  for (int k = 0; k < n; k++) {
    sym_expr *x = a[k * as], *y = b[k * bs];
    if (sym_is_zero(x) || sym_is_zero(y)) continue;
    t[m++] = sym_mul(CTX, x, y);
  }
  return sym_addn(CTX, m, t);
}

static void cross3(mb_work* w, sym_expr* const a[3], sym_expr* const b[3], sym_expr* out[3]) {
  sym_expr* o[3];
  for (int i = 0; i < 3; i++) {
    int j = (i + 1) % 3, k = (i + 2) % 3;
    o[i] = sym_sub(CTX, sym_mul(CTX, a[j], b[k]), sym_mul(CTX, a[k], b[j]));
  }
  memcpy(out, o, sizeof o);
}

/* the frames from f up to (not including) its ancestor A, f first */
static int frame_path(const vec_frame* f, const vec_frame* A, const vec_frame** path) {
  int n = 0;
  for (; f && f != A; f = f->parent) path[n++] = f;
  return n;
}

/* components of a 3-vector from the parent of frame f to f: x_f = R x_p */
static void down3(mb_work* w, const vec_frame* f, sym_expr* x[3]) {
  sym_expr* y[3];
  for (int i = 0; i < 3; i++) y[i] = I(w, dotn(w, 3, &f->R[3 * i], 1, x, 1));
  memcpy(x, y, sizeof y);
}

/* from f to its parent: x_p = R^T x_f */
static void up3(mb_work* w, const vec_frame* f, sym_expr* x[3]) {
  sym_expr* y[3];
  for (int j = 0; j < 3; j++) y[j] = I(w, dotn(w, 3, &f->R[j], 3, x, 1));
  memcpy(x, y, sizeof y);
}

/* a 3x3 block M (row-major, stride 6 inside a 6x6) from f to its parent: R^T M R; sym: symmetric */
static void up33(mb_work* w, const vec_frame* f, sym_expr** M, int sym) {
  sym_expr* T[9];
  sym_expr* col[3];
  /* T = R^T M: T[j][k] = sum_i R[i][j] M[i][k] */
  for (int j = 0; j < 3; j++)
    for (int k = 0; k < 3; k++) {
      for (int i = 0; i < 3; i++) col[i] = M[6 * i + k];
      T[3 * j + k] = I(w, dotn(w, 3, &f->R[j], 3, col, 1));
    }
  /* out[j][l] = sum_k T[j][k] R[k][l] */
  for (int j = 0; j < 3; j++)
    for (int l = sym ? j : 0; l < 3; l++) {
      M[6 * j + l] = I(w, dotn(w, 3, &T[3 * j], 1, &f->R[l], 3));
      if (sym) M[6 * l + j] = M[6 * j + l];
    }
}

/* y = G x, G a full 6x6 (NULL: identity) */
static void gmul(mb_work* w, sym_expr* const* G, sym_expr* x[6]) {
  if (!G) return;
  sym_expr* y[6];
  for (int i = 0; i < 6; i++) y[i] = I(w, dotn(w, 6, &G[6 * i], 1, x, 1));
  memcpy(x, y, sizeof y);
}

/* y = G^T f */
static void gtmul(mb_work* w, sym_expr* const* G, sym_expr* f[6]) {
  if (!G) return;
  sym_expr* y[6];
  for (int j = 0; j < 6; j++) y[j] = I(w, dotn(w, 6, &G[j], 6, f, 1));
  memcpy(f, y, sizeof y);
}

/* J = G^T J G for a symmetric J */
static void gcongr(mb_work* w, sym_expr* const* G, sym_expr** J) {
  if (!G) return;
  sym_expr* T[36];
  for (int i = 0; i < 6; i++)
    for (int j = 0; j < 6; j++) T[6 * i + j] = I(w, dotn(w, 6, &J[6 * i], 1, &G[j], 6));
  for (int i = 0; i < 6; i++)
    for (int j = i; j < 6; j++) J[6 * i + j] = J[6 * j + i] = I(w, dotn(w, 6, &G[i], 6, &T[j], 6));
}

/* the shift Ga by r: [a; l] -> [a; l - r x a] */
static void shift_matrix(mb_work* w, sym_expr* const r[3], sym_expr* G[36]) {
  for (int k = 0; k < 36; k++) G[k] = Z(w);
  for (int k = 0; k < 6; k++) G[7 * k] = sym_one(CTX);
  /* -[r x]: rows 3..5, columns 0..2 */
  G[6 * 3 + 1] = r[2];
  G[6 * 3 + 2] = sym_neg(CTX, r[1]);
  G[6 * 4 + 0] = sym_neg(CTX, r[2]);
  G[6 * 4 + 2] = r[0];
  G[6 * 5 + 0] = r[1];
  G[6 * 5 + 1] = sym_neg(CTX, r[0]);
}

/* motion of the parent (A components) to B components: Gb Rot (Ga x + cA) */
static void motion_down(mb_work* w, rbody* rb, sym_expr* const xa[6], sym_expr* const* cA,
                        sym_expr* out[6]) {
  sym_expr* x[6];
  memcpy(x, xa, sizeof x);
  if (rb->ga) {
    sym_expr* rxa[3];
    cross3(w, rb->r, x, rxa);
    for (int k = 0; k < 3; k++) x[3 + k] = sym_sub(CTX, x[3 + k], rxa[k]);
  }
  if (cA)
    for (int k = 0; k < 6; k++) x[k] = sym_add(CTX, x[k], cA[k]);
  for (int k = 0; k < 6; k++) x[k] = I(w, x[k]);
  const vec_frame* path[8];
  int np = frame_path(rb->B, rb->A, path);
  for (int s = np - 1; s >= 0; s--) {
    down3(w, path[s], x);
    down3(w, path[s], x + 3);
  }
  gmul(w, rb->gb_identity ? NULL : rb->Gb, x);
  memcpy(out, x, sizeof x);
}

/* a force on B (B components) as it acts on A (A components) */
static void force_up(mb_work* w, rbody* rb, sym_expr* f[6]) {
  gtmul(w, rb->gb_identity ? NULL : rb->Gb, f);
  const vec_frame* path[8];
  int np = frame_path(rb->B, rb->A, path);
  for (int s = 0; s < np; s++) {
    up3(w, path[s], f);
    up3(w, path[s], f + 3);
  }
  if (rb->ga) {
    /* Ga^T [T; F] = [T + r x F; F] */
    sym_expr* rxf[3];
    cross3(w, rb->r, f + 3, rxf);
    for (int k = 0; k < 3; k++) f[k] = I(w, sym_add(CTX, f[k], rxf[k]));
  }
}

/* an inertia on B as it acts on A */
static void inertia_up(mb_work* w, rbody* rb, sym_expr** J) {
  gcongr(w, rb->gb_identity ? NULL : rb->Gb, J);
  const vec_frame* path[8];
  int np = frame_path(rb->B, rb->A, path);
  for (int s = 0; s < np; s++) {
    up33(w, path[s], J, 1);
    up33(w, path[s], J + 3, 0);
    up33(w, path[s], J + 21, 1);
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 3; j++) J[6 * (3 + j) + i] = J[6 * i + 3 + j];
  }
  if (rb->ga) {
    sym_expr* G[36];
    shift_matrix(w, rb->r, G);
    gcongr(w, G, J);
  }
}

/* inverse of a small symmetric matrix (k x k, stride 6) by Gauss-Jordan */
static void invert_small(mb_work* w, int k, sym_expr** D, sym_expr** out) {
  sym_expr* a[6][12];
  for (int i = 0; i < k; i++)
    for (int j = 0; j < 2 * k; j++)
      a[i][j] = j < k ? D[6 * i + j] : (j - k == i ? sym_one(CTX) : Z(w));
  for (int p = 0; p < k; p++) {
    sym_expr* inv = I(w, sym_div(CTX, sym_one(CTX), a[p][p]));
    for (int j = 0; j < 2 * k; j++) a[p][j] = I(w, sym_mul(CTX, a[p][j], inv));
    for (int i = 0; i < k; i++) {
      if (i == p || sym_is_zero(a[i][p])) continue;
      sym_expr* f = a[i][p];
      for (int j = 0; j < 2 * k; j++)
        a[i][j] = I(w, sym_sub(CTX, a[i][j], sym_mul(CTX, f, a[p][j])));
    }
  }
  for (int i = 0; i < k; i++)
    for (int j = 0; j < k; j++) out[6 * i + j] = a[i][k + j];
}

static void comps(mb_work* w, sym_vec v, const vec_frame* f, sym_expr* out[3]) {
  for (int k = 0; k < 3; k++) out[k] = I(w, vec_comp(VS, v, f, k));
}

/* joint structure, motion, remainders, inertia and bias force of body b */
static void setup_body(mb_work* w, rbody* R, int b) {
  const mdl_body* mb = &w->m->bodies[b];
  mb_work_body* wb = &w->wb[b];
  const mb_body_info* bi = &w->sys->bodies[b];
  rbody* rb = &R[b];
  rbody* ra = mb->parent >= 0 ? &R[mb->parent] : NULL;
  rb->parent = mb->parent;
  rb->A = mb_frame_of(w, mb->parent);
  rb->B = wb->frame;
  int trans3 = bi->trans_cat == MB_TR_NONRECURSIVE;
  int rot3 = bi->rot_cat == MB_ROT_NONRECURSIVE;
  sym_expr* rref[3];
  comps(w, wb->r_ref, rb->B, rref);
  /* joint columns */
  rb->k = 0;
  for (int k = 0; k < mb->nrot; k++) {
    sym_expr** s = rb->S[rb->k];
    for (int i = 0; i < 6; i++) s[i] = Z(w);
    s[mb->nrot == 1 ? wb->axis : k] = sym_one(CTX);
    if (trans3) cross3(w, rref, s, s + 3);
    rb->dof[rb->k++] = mb->rot_dof[k];
  }
  for (int t = 0; t < mb->ntrans; t++) {
    sym_expr** s = rb->S[rb->k];
    for (int i = 0; i < 6; i++) s[i] = Z(w);
    if (trans3)
      s[3 + t] = sym_one(CTX);
    else
      comps(w, wb->dt[t], rb->B, s + 3);
    rb->dof[rb->k++] = mb->trans_dof[t];
  }
  /* Ga, Gb */
  rb->ga = !trans3;
  if (rb->ga) {
    sym_vec r = wb->r_a0b0;
    comps(w, r, rb->A, rb->r);
  }
  rb->gb_identity = !trans3 && !rot3;
  if (!rb->gb_identity) {
    sym_expr** G = rb->Gb;
    for (int k = 0; k < 36; k++) G[k] = Z(w);
    if (!rot3)
      for (int k = 0; k < 3; k++) G[7 * k] = sym_one(CTX);
    if (!trans3) {
      for (int k = 3; k < 6; k++) G[7 * k] = sym_one(CTX);
    } else if (!rot3) {
      /* a^{B0} = r^{B0 B*} x alpha: rows 3..5, columns 0..2 hold [rref x] */
      G[6 * 3 + 1] = sym_neg(CTX, rref[2]);
      G[6 * 3 + 2] = rref[1];
      G[6 * 4 + 0] = rref[2];
      G[6 * 4 + 2] = sym_neg(CTX, rref[0]);
      G[6 * 5 + 0] = sym_neg(CTX, rref[1]);
      G[6 * 5 + 1] = rref[0];
    }
  }
  /* motion */
  sym_expr* V[6];
  if (ra) {
    motion_down(w, rb, ra->V, NULL, V);
  } else {
    for (int k = 0; k < 6; k++) V[k] = Z(w);
  }
  for (int c = 0; c < rb->k; c++)
    for (int i = 0; i < 6; i++)
      if (!sym_is_zero(rb->S[c][i]))
        V[i] = sym_add(CTX, V[i], sym_mul(CTX, rb->S[c][i], w->sys->u[rb->dof[c]]));
  for (int i = 0; i < 6; i++) rb->V[i] = I(w, V[i]);
  sym_expr** om = rb->V;
  /* remainders */
  for (int i = 0; i < 6; i++) rb->cA[i] = rb->cB[i] = Z(w);
  sym_expr* calpha[3] = {Z(w), Z(w), Z(w)};
  if (mb->nrot == 1) {
    /* d/dt (u d) = u' d + u w^B x d */
    sym_expr* ud[3] = {Z(w), Z(w), Z(w)};
    ud[wb->axis] = w->sys->u[mb->rot_dof[0]];
    cross3(w, om, ud, calpha);
    for (int k = 0; k < 3; k++) rb->cB[k] = calpha[k] = I(w, calpha[k]);
  }
  if (!trans3) {
    if (ra) {
      /* w^A x (w^A x r + 2 sum u d), A components */
      sym_expr *t[3], *vr[3];
      cross3(w, ra->V, rb->r, t);
      for (int k = 0; k < 3; k++) vr[k] = t[k];
      for (int s = 0; s < mb->ntrans; s++) {
        sym_expr* d[3];
        comps(w, wb->dt[s], rb->A, d);
        for (int k = 0; k < 3; k++)
          vr[k] = sym_add(CTX, vr[k], sym_mul(CTX, sym_num(CTX, 2),
                                              sym_mul(CTX, w->sys->u[mb->trans_dof[s]], d[k])));
      }
      for (int k = 0; k < 3; k++) vr[k] = I(w, vr[k]);
      cross3(w, ra->V, vr, t);
      for (int k = 0; k < 3; k++) rb->cA[3 + k] = I(w, t[k]);
    }
  } else {
    /* w^B x v^{B0} + r^{B0 B*} x c_alpha - g */
    sym_expr *t[3], *t2[3], *g[3];
    cross3(w, om, om + 3, t);
    cross3(w, rref, calpha, t2);
    comps(w, w->gravity, rb->B, g);
    for (int k = 0; k < 3; k++) rb->cB[3 + k] = I(w, sym_sub(CTX, sym_add(CTX, t[k], t2[k]), g[k]));
  }
  /* total remainder in B components */
  {
    sym_expr* x[6];
    int any = 0;
    for (int k = 0; k < 6; k++) any |= !sym_is_zero(rb->cA[k]);
    if (any && ra) {
      const vec_frame* path[8];
      int np = frame_path(rb->B, rb->A, path);
      memcpy(x, rb->cA, sizeof x);
      for (int s = np - 1; s >= 0; s--) {
        down3(w, path[s], x);
        down3(w, path[s], x + 3);
      }
      gmul(w, rb->gb_identity ? NULL : rb->Gb, x);
    } else {
      for (int k = 0; k < 6; k++) x[k] = Z(w);
    }
    for (int k = 0; k < 6; k++) rb->c[k] = I(w, sym_add(CTX, x[k], rb->cB[k]));
  }
  /* spatial inertia about B0 */
  sym_expr* m = wb->mprime;
  sym_expr *h[3], *I0[9];
  for (int k = 0; k < 3; k++) h[k] = sym_const(CTX, sym_mul(CTX, m, rref[k]));
  sym_expr* r2 = sym_addn(CTX, 3, (sym_expr* [3]){sym_powi(CTX, rref[0], 2),
                                                  sym_powi(CTX, rref[1], 2),
                                                  sym_powi(CTX, rref[2], 2)});
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      sym_expr* e = wb->Icomp[3 * i + j];
      sym_expr* pa = sym_mul(CTX, m, sym_sub(CTX, i == j ? r2 : Z(w), sym_mul(CTX, rref[i], rref[j])));
      I0[3 * i + j] = sym_interm(CTX, sym_add(CTX, e, pa));
    }
  sym_expr** IA = rb->IA;
  for (int i = 0; i < 36; i++) IA[i] = Z(w);
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) IA[6 * i + j] = I0[3 * i + j];
  for (int k = 0; k < 3; k++) IA[6 * (3 + k) + 3 + k] = m;
  /* [h x] in the upper right, its transpose in the lower left */
  sym_expr* hx[9] = {Z(w), sym_neg(CTX, h[2]), h[1], h[2], Z(w), sym_neg(CTX, h[0]),
                     sym_neg(CTX, h[1]), h[0], Z(w)};
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      IA[6 * i + 3 + j] = sym_interm(CTX, hx[3 * i + j]);
      IA[6 * (3 + j) + i] = IA[6 * i + 3 + j];
    }
  /* bias force */
  sym_expr *F[3], *T[3], *rF[3], *Iw[3], *wIw[3], *wh[3], *wwh[3];
  comps(w, wb->F, rb->B, F);
  comps(w, wb->T, rb->B, T);
  cross3(w, rref, F, rF);
  for (int i = 0; i < 3; i++) Iw[i] = I(w, dotn(w, 3, &I0[3 * i], 1, om, 1));
  cross3(w, om, Iw, wIw);
  cross3(w, om, h, wh);
  for (int k = 0; k < 3; k++) wh[k] = I(w, wh[k]);
  cross3(w, om, wh, wwh);
  for (int k = 0; k < 3; k++) {
    rb->pA[k] = I(w, sym_sub(CTX, wIw[k], sym_add(CTX, T[k], rF[k])));
    rb->pA[3 + k] = I(w, sym_sub(CTX, wwh[k], F[k]));
  }
}

/* backward pass at body b: its articulated inertia and bias are complete; pass them on */
static void backward(mb_work* w, rbody* R, int b) {
  rbody* rb = &R[b];
  int k = rb->k;
  sym_expr** IA = rb->IA;
  sym_expr *D[36], *W[6][6];
  for (int c = 0; c < k; c++) {
    for (int i = 0; i < 6; i++) rb->U[c][i] = I(w, dotn(w, 6, &IA[6 * i], 1, rb->S[c], 1));
    rb->ures[c] = I(w, sym_neg(CTX, dotn(w, 6, rb->S[c], 1, rb->pA, 1)));
  }
  for (int a = 0; a < k; a++)
    for (int c = a; c < k; c++) D[6 * a + c] = D[6 * c + a] = I(w, dotn(w, 6, rb->S[a], 1, rb->U[c], 1));
  if (k == 1)
    rb->Dinv[0] = I(w, sym_div(CTX, sym_one(CTX), D[0]));
  else if (k > 1)
    invert_small(w, k, D, rb->Dinv);
  if (rb->parent < 0) return;
  /* W = U Dinv */
  for (int c = 0; c < k; c++)
    for (int i = 0; i < 6; i++) {
      sym_expr* t[6];
      for (int d = 0; d < k; d++) t[d] = sym_mul(CTX, rb->U[d][i], rb->Dinv[6 * d + c]);
      W[c][i] = I(w, sym_addn(CTX, k, t));
    }
  /* Ia = IA - W U^T, pa = pA + Ia c + W ures */
  sym_expr* Ia[36];
  for (int i = 0; i < 6; i++)
    for (int j = i; j < 6; j++) {
      sym_expr* t[7];
      int m = 0;
      t[m++] = IA[6 * i + j];
      for (int c = 0; c < k; c++) t[m++] = sym_neg(CTX, sym_mul(CTX, W[c][i], rb->U[c][j]));
      Ia[6 * i + j] = Ia[6 * j + i] = I(w, sym_addn(CTX, m, t));
    }
  sym_expr* pa[6];
  for (int i = 0; i < 6; i++) {
    sym_expr* t[8];
    int m = 0;
    t[m++] = rb->pA[i];
    t[m++] = dotn(w, 6, &Ia[6 * i], 1, rb->c, 1);
    for (int c = 0; c < k; c++) t[m++] = sym_mul(CTX, W[c][i], rb->ures[c]);
    pa[i] = I(w, sym_addn(CTX, m, t));
  }
  inertia_up(w, rb, Ia);
  force_up(w, rb, pa);
  rbody* ra = &R[rb->parent];
  for (int i = 0; i < 36; i++) ra->IA[i] = I(w, sym_add(CTX, ra->IA[i], Ia[i]));
  for (int i = 0; i < 6; i++) ra->pA[i] = I(w, sym_add(CTX, ra->pA[i], pa[i]));
}

/* forward pass at body b: accelerations and u' */
static void forward(mb_work* w, rbody* R, int b, sym_expr** udot) {
  rbody* rb = &R[b];
  sym_expr* A[6];
  if (rb->parent >= 0) {
    motion_down(w, rb, R[rb->parent].Acc, rb->cA, A);
  } else {
    /* the base accelerates at -g (gravity on every body through its acceleration) */
    sym_expr* a0[6];
    sym_expr* g[3];
    comps(w, w->gravity, rb->A, g);
    for (int k = 0; k < 3; k++) {
      a0[k] = Z(w);
      a0[3 + k] = sym_neg(CTX, g[k]);
    }
    motion_down(w, rb, a0, NULL, A);
  }
  for (int k = 0; k < 6; k++) A[k] = I(w, sym_add(CTX, A[k], rb->cB[k]));
  sym_expr* x[6];
  for (int c = 0; c < rb->k; c++)
    x[c] = I(w, sym_sub(CTX, rb->ures[c], dotn(w, 6, rb->U[c], 1, A, 1)));
  for (int c = 0; c < rb->k; c++) {
    sym_expr* t[6];
    for (int d = 0; d < rb->k; d++) t[d] = sym_mul(CTX, rb->Dinv[6 * c + d], x[d]);
    sym_expr* ud = I(w, sym_addn(CTX, rb->k, t));
    udot[rb->dof[c]] = ud;
    for (int i = 0; i < 6; i++)
      if (!sym_is_zero(rb->S[c][i])) A[i] = sym_add(CTX, A[i], sym_mul(CTX, rb->S[c][i], ud));
  }
  for (int k = 0; k < 6; k++) rb->Acc[k] = I(w, A[k]);
}

void mb_recursive(mb_work* w, sym_expr** udot) {
  int nb = w->m->nbodies;
  rbody* R = calloc((size_t)nb + 1, sizeof *R);
  if (!R) return;
  for (int b = 0; b < nb; b++) setup_body(w, R, b);
  for (int b = nb - 1; b >= 0; b--) backward(w, R, b);
  for (int b = 0; b < nb; b++) forward(w, R, b, udot);
  free(R);
}
