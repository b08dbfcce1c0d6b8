/* frames, direction cosines, vectors and dyadics against matrices built independently here */
#include <string.h>

#include "check.h"
#include "sym/vec.h"

/* simple rotation matrices, rows = rotated unit vectors in the previous basis */
static void rot(int axis, double a, double R[9]) {
  double c = cos(a), s = sin(a);
  memset(R, 0, 9 * sizeof *R);
  int i = axis, j = (axis + 1) % 3, k = (axis + 2) % 3;
  R[3 * i + i] = 1;
  R[3 * j + j] = c;
  R[3 * j + k] = s;
  R[3 * k + j] = -s;
  R[3 * k + k] = c;
}
static void matmul(const double A[9], const double B[9], double C[9]) {
  double T[9];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      T[3 * i + j] = 0;
      for (int k = 0; k < 3; k++) T[3 * i + j] += A[3 * i + k] * B[3 * k + j];
    }
  memcpy(C, T, sizeof T);
}

/* the same rotation as symbolic rows */
static void srot(sym_ctx* c, int axis, sym_expr* q, sym_expr* R[9]) {
  sym_expr *co = sym_fun1(c, SYM_COS, q), *si = sym_fun1(c, SYM_SIN, q);
  for (int k = 0; k < 9; k++) R[k] = sym_zero(c);
  int i = axis, j = (axis + 1) % 3, k = (axis + 2) % 3;
  R[3 * i + i] = sym_one(c);
  R[3 * j + j] = co;
  R[3 * j + k] = si;
  R[3 * k + j] = sym_neg(c, si);
  R[3 * k + k] = co;
}

/* a chain of 5000 frames, past the 4096 once allowed (whose end was a NULL frame and a crash
 * in src/mb): the cosine between its ends is that of the summed angles about one axis */
static void test_many_frames(void) {
  sym_ctx* c = sym_ctx_new();
  vec_sys* s = vec_sys_new(c);
  const vec_frame* f = vec_root(s, "N");
  const vec_frame* N = f;
  enum { NF = 5000 };
  sym_expr* R[9];
  double a = 1e-3;
  for (int k = 0; k < NF && f; k++) {
    double cs = cos(a), sn = sin(a);
    for (int m = 0; m < 9; m++) R[m] = sym_zero(c);
    R[0] = sym_one(c);
    R[4] = R[8] = sym_num(c, cs);
    R[5] = sym_num(c, sn);
    R[7] = sym_num(c, -sn);
    char name[32];
    snprintf(name, sizeof name, "F%d", k);
    f = vec_frame_new(s, name, f, R);
  }
  CHECK(f != NULL);
  CHECK(vec_error(s) == NULL);
  if (f) {
    sym_expr* yy = vec_cos(s, N, 1, f, 1);
    CHECK(yy->kind == SYM_NUM);
    CHECK_NEAR(yy->num, cos(NF * a), 1e-9);
  }
  vec_sys_free(s);
  sym_ctx_free(c);
}

int main(void) {
  test_many_frames();
  sym_ctx* c = sym_ctx_new();
  vec_sys* s = vec_sys_new(c);
  sym_expr* q[5];
  for (int i = 0; i < 5; i++) q[i] = sym_symbol(c, SYM_COORD, i, NULL);
  const vec_frame* N = vec_root(s, "N");
  sym_expr* R[9];
  /* body-fixed 1-2-3 sequence, then a child about 3 and a grandchild about 1 */
  srot(c, 0, q[0], R);
  const vec_frame* F1 = vec_frame_new(s, "F1", N, R);
  srot(c, 1, q[1], R);
  const vec_frame* F2 = vec_frame_new(s, "F2", F1, R);
  srot(c, 2, q[2], R);
  const vec_frame* B = vec_frame_new(s, "B", F2, R);
  srot(c, 2, q[3], R);
  const vec_frame* C = vec_frame_new(s, "C", B, R);
  srot(c, 0, q[4], R);
  const vec_frame* D = vec_frame_new(s, "D", C, R);

  /* exact where frames share an axis: c3 . b3 = 1 with no trigonometry */
  CHECK(vec_cos(s, C, 2, B, 2) == sym_one(c));
  CHECK(sym_is_zero(vec_cos(s, C, 2, B, 0)));
  CHECK(sym_is_zero(vec_cos(s, D, 0, B, 2))); /* d1 = c1, and c1 is orthogonal to b3 */
  CHECK(!sym_is_zero(vec_cos(s, D, 1, B, 2)));
  CHECK(vec_cos(s, D, 0, C, 0) == sym_one(c));

  unsigned seed = 7;
  for (int trial = 0; trial < 50; trial++) {
    double qv[5];
    for (int i = 0; i < 5; i++) {
      seed = seed * 1103515245u + 12345u;
      qv[i] = ((seed >> 8) & 0xffff) / 65536.0 * 6.0 - 3.0;
    }
    sym_env env = {{0}, 0};
    env.v[SYM_COORD] = qv;
    double M1[9], M2[9], M3[9], M4[9], M5[9], NB[9], ND[9];
    rot(0, qv[0], M1);
    rot(1, qv[1], M2);
    rot(2, qv[2], M3);
    rot(2, qv[3], M4);
    rot(0, qv[4], M5);
    /* rows of NB: b_i in N; b = M3 M2 M1 n */
    matmul(M2, M1, NB);
    matmul(M3, NB, NB);
    matmul(M4, NB, ND);
    matmul(M5, ND, ND);
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 3; j++) {
        /* n_i . b_j = NB[j][i] */
        CHECK_NEAR(sym_eval(c, vec_cos(s, N, i, B, j), &env), NB[3 * j + i], 1e-13);
        CHECK_NEAR(sym_eval(c, vec_cos(s, D, i, N, j), &env), ND[3 * i + j], 1e-13);
        /* d_i . b_j = sum_k ND[i][k] NB[j][k] */
        double db = 0;
        for (int k = 0; k < 3; k++) db += ND[3 * i + k] * NB[3 * j + k];
        CHECK_NEAR(sym_eval(c, vec_cos(s, D, i, B, j), &env), db, 1e-13);
      }
    /* dot and cross of mixed-frame vectors against the same in N coordinates */
    sym_expr* ca[3] = {q[0], sym_num(c, 2), sym_fun1(c, SYM_COS, q[1])};
    sym_expr* cb[3] = {sym_num(c, -1), q[2], q[3]};
    sym_vec a = vec_add(s, vec_in(s, B, ca), vec_scale(s, q[4], vec_unit(s, N, 1)));
    sym_vec b = vec_in(s, D, cb);
    double an[3], bn[3];
    double cav[3] = {qv[0], 2, cos(qv[1])}, cbv[3] = {-1, qv[2], qv[3]};
    for (int k = 0; k < 3; k++) {
      an[k] = (k == 1 ? qv[4] : 0);
      bn[k] = 0;
      for (int i = 0; i < 3; i++) {
        an[k] += cav[i] * NB[3 * i + k];
        bn[k] += cbv[i] * ND[3 * i + k];
      }
    }
    double dot = an[0] * bn[0] + an[1] * bn[1] + an[2] * bn[2];
    CHECK_NEAR(sym_eval(c, vec_dot(s, a, b), &env), dot, 1e-12);
    sym_vec x = vec_cross(s, a, b);
    double xn[3] = {an[1] * bn[2] - an[2] * bn[1], an[2] * bn[0] - an[0] * bn[2],
                    an[0] * bn[1] - an[1] * bn[0]};
    for (int k = 0; k < 3; k++) {
      CHECK_NEAR(sym_eval(c, vec_comp(s, x, N, k), &env), xn[k], 1e-12);
      /* expressing in a frame = dotting with its basis dyadic; the vector is unchanged */
      sym_vec xe = vec_express(s, x, C);
      sym_vec xd = vec_dot_dyad(s, x, dyad_basis(s, C));
      CHECK_NEAR(sym_eval(c, vec_comp(s, xe, N, k), &env), xn[k], 1e-12);
      CHECK_NEAR(sym_eval(c, vec_comp(s, xd, N, k), &env), xn[k], 1e-12);
    }
    /* a dyadic: a b . v = a (b . v); v x (a b) . w = (v x a)(b . w); F . D . F unchanged */
    sym_dyad ab = dyad_outer(s, a, b);
    sym_vec v = vec_unit(s, C, 0);
    sym_vec abv = dyad_dot_vec(s, ab, v);
    sym_expr* bv = vec_dot(s, b, v);
    sym_vec vab = vec_dot_dyad(s, v, ab);
    sym_expr* va = vec_dot(s, v, a);
    sym_dyad abe = dyad_express(s, ab, N);
    for (int k = 0; k < 3; k++) {
      CHECK_NEAR(sym_eval(c, vec_comp(s, abv, N, k), &env),
                 sym_eval(c, sym_mul(c, bv, vec_comp(s, a, N, k)), &env), 1e-12);
      CHECK_NEAR(sym_eval(c, vec_comp(s, vab, N, k), &env),
                 sym_eval(c, sym_mul(c, va, vec_comp(s, b, N, k)), &env), 1e-12);
      for (int j = 0; j < 3; j++)
        CHECK_NEAR(sym_eval(c, dyad_comp(s, abe, N, k, N, j), &env), an[k] * bn[j], 1e-12);
    }
  }
  /* a frame of another tree is an error, not a crash */
  vec_sys* other = vec_sys_new(c);
  const vec_frame* M = vec_root(other, "M");
  vec_cos(s, M, 0, N, 0);
  CHECK(vec_error(s) != NULL);
  vec_sys_free(other);
  CHECK(sym_error(c) == NULL);
  vec_sys_free(s);
  sym_ctx_free(c);
  CHECK_DONE();
}
