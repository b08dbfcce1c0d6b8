#include <math.h>
#include <string.h>

#include "model/internal.h"

const mdl_fn_info mdl_fns[MDL_NFNS] = {
    [MDL_FN_SIN] = {"sin", 1, MDL_SCALAR, MDL_SCALAR, 0},
    [MDL_FN_COS] = {"cos", 1, MDL_SCALAR, MDL_SCALAR, 0},
    [MDL_FN_TAN] = {"tan", 1, MDL_SCALAR, MDL_SCALAR, 0},
    [MDL_FN_ASIN] = {"asin", 1, MDL_SCALAR, MDL_SCALAR, 0},
    [MDL_FN_ACOS] = {"acos", 1, MDL_SCALAR, MDL_SCALAR, 0},
    [MDL_FN_ATAN] = {"atan", 1, MDL_SCALAR, MDL_SCALAR, 0},
    [MDL_FN_ATAN2] = {"atan2", 2, MDL_SCALAR, MDL_SCALAR, 0},
    [MDL_FN_SQRT] = {"sqrt", 1, MDL_SCALAR, MDL_SCALAR, 0},
    [MDL_FN_EXP] = {"exp", 1, MDL_SCALAR, MDL_SCALAR, 0},
    [MDL_FN_LOG] = {"log", 1, MDL_SCALAR, MDL_SCALAR, 0},
    [MDL_FN_ABS] = {"abs", 1, MDL_SCALAR, MDL_SCALAR, 0},
    [MDL_FN_SIGN] = {"sign", 1, MDL_SCALAR, MDL_SCALAR, 0},
    [MDL_FN_MIN] = {"min", 2, MDL_SCALAR, MDL_SCALAR, 0},
    [MDL_FN_MAX] = {"max", 2, MDL_SCALAR, MDL_SCALAR, 0},
    [MDL_FN_IF] = {"if", 3, MDL_SCALAR, MDL_SCALAR, 0},
    [MDL_FN_DOT] = {"dot", 2, MDL_VECTOR, MDL_SCALAR, 0},
    [MDL_FN_CROSS] = {"cross", 2, MDL_VECTOR, MDL_VECTOR, 0},
    [MDL_FN_MAG] = {"mag", 1, MDL_VECTOR, MDL_SCALAR, 0},
    [MDL_FN_POS] = {"pos", 1, MDL_POINTT, MDL_VECTOR, 1},
    [MDL_FN_VEL] = {"vel", 1, MDL_POINTT, MDL_VECTOR, 1},
    [MDL_FN_ANGVEL] = {"angvel", 1, MDL_BODYT, MDL_VECTOR, 1},
    [MDL_FN_KINETIC] = {"kinetic", 0, MDL_SCALAR, MDL_SCALAR, 1},
    [MDL_FN_GRAVITY_POTENTIAL] = {"gravity_potential", 0, MDL_SCALAR, MDL_SCALAR, 1},
};

int mdl_fn_find(const char* name) {
  for (int i = 0; i < MDL_NFNS; i++)
    if (strcmp(mdl_fns[i].name, name) == 0) return i;
  return -1;
}

static int cmp_true(int op, double x, double y) {
  switch (op) {
    case MDL_LT: return x < y;
    case MDL_LE: return x <= y;
    case MDL_GT: return x > y;
    default: return x >= y;
  }
}

/* returns 0 scalar, 1 vector, 2 bool (v[0] 0/1), -1 not constant */
static int eval(double v[3], const mdl_model* m, const mdl_ast* e) {
  double x[3], y[3], z[3];
  int tx, ty;
  v[0] = v[1] = v[2] = 0;
  switch (e->kind) {
    case MDL_NUM: v[0] = e->num; return 0;
    case MDL_NAME:
      if (e->ref == MDL_REF_PARAM && e->index >= 0 && m && e->index < m->nparams) {
        v[0] = m->params[e->index].value;
        return 0;
      }
      if (e->ref == MDL_REF_UNIT && e->axis >= 0 && e->axis < 3) {
        v[e->axis] = 1;
        return 1;
      }
      return -1;
    case MDL_NEG:
      if ((tx = eval(x, m, e->a[0])) < 0 || tx == 2) return -1;
      for (int i = 0; i < 3; i++) v[i] = -x[i];
      return tx;
    case MDL_ADD:
    case MDL_SUB:
      if ((tx = eval(x, m, e->a[0])) < 0 || (ty = eval(y, m, e->a[1])) < 0) return -1;
      if (tx != ty || tx == 2) return -1;
      for (int i = 0; i < 3; i++) v[i] = e->kind == MDL_ADD ? x[i] + y[i] : x[i] - y[i];
      return tx;
    case MDL_MUL:
      if ((tx = eval(x, m, e->a[0])) < 0 || (ty = eval(y, m, e->a[1])) < 0) return -1;
      if (tx == 0 && ty == 0) {
        v[0] = x[0] * y[0];
        return 0;
      }
      if (tx == 0 && ty == 1) {
        for (int i = 0; i < 3; i++) v[i] = x[0] * y[i];
        return 1;
      }
      if (tx == 1 && ty == 0) {
        for (int i = 0; i < 3; i++) v[i] = x[i] * y[0];
        return 1;
      }
      return -1;
    case MDL_DIV:
      if ((tx = eval(x, m, e->a[0])) < 0 || (ty = eval(y, m, e->a[1])) != 0 || tx == 2) return -1;
      for (int i = 0; i < 3; i++) v[i] = x[i] / y[0];
      return tx;
    case MDL_POW:
      if (eval(x, m, e->a[0]) != 0 || eval(y, m, e->a[1]) != 0) return -1;
      v[0] = pow(x[0], y[0]);
      return 0;
    case MDL_CMP:
      if (eval(x, m, e->a[0]) != 0 || eval(y, m, e->a[1]) != 0) return -1;
      v[0] = cmp_true(e->op, x[0], y[0]);
      return 2;
    case MDL_CALL: break;
  }
  int f = mdl_fn_find(e->name);
  if (f < 0 || e->n != mdl_fns[f].nargs || mdl_fns[f].kinematic) return -1;
  if (f == MDL_FN_IF) {
    if (eval(x, m, e->a[0]) != 2) return -1;
    return eval(v, m, e->a[x[0] != 0 ? 1 : 2]);
  }
  int want = mdl_fns[f].arg == MDL_VECTOR ? 1 : 0;
  if (eval(x, m, e->a[0]) != want) return -1;
  if (e->n > 1 && eval(y, m, e->a[1]) != want) return -1;
  switch ((mdl_fn)f) {
    case MDL_FN_SIN: v[0] = sin(x[0]); return 0;
    case MDL_FN_COS: v[0] = cos(x[0]); return 0;
    case MDL_FN_TAN: v[0] = tan(x[0]); return 0;
    case MDL_FN_ASIN: v[0] = asin(x[0]); return 0;
    case MDL_FN_ACOS: v[0] = acos(x[0]); return 0;
    case MDL_FN_ATAN: v[0] = atan(x[0]); return 0;
    case MDL_FN_ATAN2: v[0] = atan2(x[0], y[0]); return 0;
    case MDL_FN_SQRT: v[0] = sqrt(x[0]); return 0;
    case MDL_FN_EXP: v[0] = exp(x[0]); return 0;
    case MDL_FN_LOG: v[0] = log(x[0]); return 0;
    case MDL_FN_ABS: v[0] = fabs(x[0]); return 0;
    case MDL_FN_SIGN: v[0] = x[0] > 0 ? 1 : x[0] < 0 ? -1 : 0; return 0;
    case MDL_FN_MIN: v[0] = x[0] < y[0] ? x[0] : y[0]; return 0;
    case MDL_FN_MAX: v[0] = x[0] > y[0] ? x[0] : y[0]; return 0;
    case MDL_FN_DOT: v[0] = x[0] * y[0] + x[1] * y[1] + x[2] * y[2]; return 0;
    case MDL_FN_CROSS:
      z[0] = x[1] * y[2] - x[2] * y[1];
      z[1] = x[2] * y[0] - x[0] * y[2];
      z[2] = x[0] * y[1] - x[1] * y[0];
      memcpy(v, z, sizeof z);
      return 1;
    case MDL_FN_MAG: v[0] = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]); return 0;
    default: return -1;
  }
}

int mdl_eval_any(double v[3], const mdl_model* m, const mdl_ast* e) {
  int t = eval(v, m, e);
  return t == 2 ? -1 : t;
}

double mdl_eval_const(const mdl_model* m, const mdl_ast* e) {
  double v[3];
  if (!e || eval(v, m, e) != 0) return NAN;
  return v[0];
}

/* cyclic Jacobi: each rotation zeroes one off-diagonal entry; a few sweeps reach round-off */
void mdl_sym3_eig(double lam[3], const double a6[6]) {
  double a[3][3] = {{a6[0], a6[3], a6[4]}, {a6[3], a6[1], a6[5]}, {a6[4], a6[5], a6[2]}};
  for (int sweep = 0; sweep < 50; sweep++) {
    double off = fabs(a[0][1]) + fabs(a[0][2]) + fabs(a[1][2]);
    double diag = fabs(a[0][0]) + fabs(a[1][1]) + fabs(a[2][2]);
    if (off == 0 || off <= 1e-300 || off < 1e-17 * diag) break;
    for (int p = 0; p < 2; p++) {
      for (int q = p + 1; q < 3; q++) {
        if (a[p][q] == 0) continue;
        double theta = (a[q][q] - a[p][p]) / (2 * a[p][q]);
        double t = (theta >= 0 ? 1 : -1) / (fabs(theta) + sqrt(theta * theta + 1));
        double c = 1 / sqrt(t * t + 1), s = t * c;
        /* A <- J^T A J with J the rotation in the (p, q) plane */
        for (int k = 0; k < 3; k++) {
          double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < 3; k++) {
          double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
      }
    }
  }
  lam[0] = a[0][0];
  lam[1] = a[1][1];
  lam[2] = a[2][2];
  for (int i = 0; i < 2; i++)
    for (int j = 0; j < 2 - i; j++)
      if (lam[j] > lam[j + 1]) {
        double tmp = lam[j];
        lam[j] = lam[j + 1];
        lam[j + 1] = tmp;
      }
}
