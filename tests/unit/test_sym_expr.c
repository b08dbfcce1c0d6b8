/* canonical forms, interning, folding, small variables, intermediates, errors */
#include <string.h>

#include "check.h"
#include "sym/expr.h"

static const char* str(sym_expr* e) {
  static base_buf b;
  b.len = 0;
  if (b.data) b.data[0] = 0;
  sym_print(&b, e);
  return b.data;
}

int main(void) {
  sym_ctx* c = sym_ctx_new();
  sym_expr* x = sym_symbol(c, SYM_COORD, 0, "x");
  sym_expr* y = sym_symbol(c, SYM_COORD, 1, "y");
  sym_expr* z = sym_symbol(c, SYM_SPEED, 0, "z");
  sym_expr* two = sym_num(c, 2);

  /* interning: equal structure, same pointer, whatever the construction order */
  CHECK(sym_add(c, x, y) == sym_add(c, y, x));
  CHECK(sym_mul(c, x, y) == sym_mul(c, y, x));
  CHECK(sym_add(c, sym_add(c, x, y), z) == sym_add(c, x, sym_add(c, z, y)));
  CHECK(sym_symbol(c, SYM_COORD, 0, "other") == x);
  /* x + x -> 2x, x - x -> 0, x*x -> x^2, x/x -> 1 */
  CHECK(sym_add(c, x, x) == sym_mul(c, two, x));
  CHECK(sym_is_zero(sym_sub(c, x, x)));
  CHECK(sym_mul(c, x, x) == sym_powi(c, x, 2));
  CHECK(sym_is_one(sym_div(c, x, x)));
  CHECK(sym_mul(c, sym_powi(c, x, 2), sym_powi(c, x, -2)) == sym_one(c));
  /* 0 and 1 rules, numeric folding */
  CHECK(sym_add(c, x, sym_zero(c)) == x);
  CHECK(sym_mul(c, x, sym_one(c)) == x);
  CHECK(sym_is_zero(sym_mul(c, x, sym_zero(c))));
  CHECK(sym_add(c, sym_num(c, 2), sym_num(c, 3)) == sym_num(c, 5));
  CHECK(sym_mul(c, sym_mul(c, two, x), sym_num(c, 3)) == sym_mul(c, sym_num(c, 6), x));
  CHECK(sym_fun1(c, SYM_COS, sym_zero(c)) == sym_one(c));
  /* numbers that cancel to within their rounding are 0: 0.6 - 0.2 - 0.4 is 5.6e-17 in doubles, and
   * so is that coefficient of x (a product of rotations whose exact entry is 0); a residue above a
   * few ulps of the terms is kept, and so is a small number that nothing cancelled */
  sym_expr* p6 = sym_num(c, 0.6), *m2 = sym_num(c, -0.2), *m4 = sym_num(c, -0.4);
  CHECK(0.6 - 0.2 - 0.4 != 0.0);
  CHECK(sym_is_zero(sym_addn(c, 3, (sym_expr*[]){p6, m2, m4})));
  CHECK(sym_addn(c, 4, (sym_expr*[]){sym_mul(c, p6, x), sym_mul(c, m2, x), sym_mul(c, m4, x), y}) ==
        y);
  CHECK(sym_add(c, sym_add(c, sym_num(c, 1.0), sym_num(c, -1.0 + 1e-14)), x) ==
        sym_add(c, sym_num(c, 1.0 - (1.0 - 1e-14)), x));
  CHECK(sym_add(c, sym_num(c, 1e-17), x)->num == 1e-17);
  /* collecting like terms inside sums: 2xy + 3yx = 5xy */
  sym_expr* xy = sym_mul(c, x, y);
  CHECK(sym_add(c, sym_mul(c, two, xy), sym_mul(c, sym_num(c, 3), sym_mul(c, y, x))) ==
        sym_mul(c, sym_num(c, 5), xy));
  /* -(a + b) + (a + b) = 0 */
  sym_expr* s = sym_add(c, x, sym_fun1(c, SYM_SIN, y));
  CHECK(sym_is_zero(sym_add(c, sym_neg(c, s), s)));
  /* even/odd functions */
  CHECK(sym_fun1(c, SYM_COS, sym_neg(c, x)) == sym_fun1(c, SYM_COS, x));
  CHECK(sym_fun1(c, SYM_SIN, sym_neg(c, x)) == sym_neg(c, sym_fun1(c, SYM_SIN, x)));
  /* ... also of negated sums, which are kept distributed (-(a + b) is -a - b) */
  sym_expr* ab = sym_add(c, x, sym_mul(c, two, y));
  CHECK(sym_fun1(c, SYM_COS, sym_neg(c, ab)) == sym_fun1(c, SYM_COS, ab));
  CHECK(sym_fun1(c, SYM_ABS, sym_neg(c, ab)) == sym_fun1(c, SYM_ABS, ab));
  CHECK(sym_fun1(c, SYM_SIN, sym_neg(c, ab)) == sym_neg(c, sym_fun1(c, SYM_SIN, ab)));
  CHECK(sym_powi(c, sym_neg(c, ab), 2) == sym_powi(c, ab, 2));
  CHECK(sym_powi(c, sym_neg(c, ab), 3) == sym_neg(c, sym_powi(c, ab, 3)));
  /* a huge integer exponent is no undefined behaviour in the smallness order */
  CHECK(sym_mul(c, x, sym_powi(c, x, 1e12)) == sym_powi(c, x, 1e12 + 1));
  /* like terms with constant coefficients share one derived constant: a*z + b*z = P*z */
  {
    sym_expr* pa = sym_symbol(c, SYM_PARAM, 1, "a");
    sym_expr* pb = sym_symbol(c, SYM_PARAM, 2, "b");
    sym_expr* zz = sym_fun1(c, SYM_SIN, x);
    sym_expr* g = sym_add(c, sym_mul(c, pa, zz), sym_mul(c, pb, zz));
    CHECK(g->kind == SYM_MUL && g->n == 2);
    double pv2[3] = {0, 0.25, -2.0}, qv2[2] = {0.4, 0};
    sym_env e2 = {{0}, 0};
    e2.v[SYM_PARAM] = pv2;
    e2.v[SYM_COORD] = qv2;
    CHECK_NEAR(sym_eval(c, g, &e2), (0.25 - 2.0) * sin(0.4), 1e-15);
    /* a*z - a*z still cancels */
    CHECK(sym_is_zero(sym_sub(c, sym_mul(c, pa, zz), sym_mul(c, pa, zz))));
  }
  /* printing is readable and stable */
  CHECK(strcmp(str(sym_sub(c, x, sym_mul(c, two, y))), "x - 2.0*y") == 0);

  /* exact division by zero is an error, not an abort; it propagates as nan */
  sym_expr* bad = sym_div(c, x, sym_zero(c));
  CHECK(sym_is_nan(bad));
  CHECK(sym_error(c) != NULL);
  CHECK(sym_is_nan(sym_add(c, bad, x)));
  sym_clear_error(c);
  CHECK(sym_is_nan(sym_fun1(c, SYM_LOG, sym_num(c, -1))));
  CHECK(sym_error(c) != NULL);
  sym_clear_error(c);

  /* intermediates: «e» is shared for the same e, trivial e is kept */
  sym_expr* e = sym_mul(c, sym_fun1(c, SYM_COS, x), y);
  sym_expr* z1 = sym_interm(c, e);
  CHECK(z1->kind == SYM_SYMBOL && z1->fn == SYM_INTERM && z1->def == e);
  CHECK(sym_interm(c, e) == z1);
  CHECK(sym_interm(c, x) == x);
  /* a parameter-only expression becomes a constant */
  sym_expr* p = sym_symbol(c, SYM_PARAM, 0, "m");
  sym_expr* pc = sym_interm(c, sym_mul(c, p, sym_add(c, p, two)));
  CHECK(pc->fn == SYM_CONST);
  double pv[1] = {3}, qv[2] = {0.3, -1.2}, uv[1] = {0.7};
  sym_env env = {{0}, 0};
  env.v[SYM_PARAM] = pv;
  env.v[SYM_COORD] = qv;
  env.v[SYM_SPEED] = uv;
  CHECK_NEAR(sym_eval(c, pc, &env), 15.0, 1e-15);
  CHECK_NEAR(sym_eval(c, z1, &env), cos(0.3) * -1.2, 1e-15);
  CHECK(sym_expand_interm(c, sym_add(c, z1, x)) == sym_add(c, e, x));
  /* constants times an intermediate standing for constants times a symbol: the constants meet,
   * so m*«n x» and n*«m x» are the same product and cancel */
  sym_expr* pn = sym_symbol(c, SYM_PARAM, 1, "n");
  sym_expr* nx = sym_interm(c, sym_mul(c, pn, x));
  sym_expr* mx = sym_interm(c, sym_mul(c, p, x));
  CHECK(nx->fn == SYM_INTERM && mx->fn == SYM_INTERM);
  CHECK(sym_mul(c, p, nx) == sym_mul(c, pn, mx));
  CHECK(sym_is_zero(sym_sub(c, sym_mul(c, p, nx), sym_mul(c, pn, mx))));
  /* ... but not for an intermediate standing for constants times another intermediate */
  sym_expr* nz = sym_interm(c, sym_mul(c, pn, z1));
  CHECK(sym_mul(c, p, nz) != sym_mul(c, pn, sym_mul(c, p, z1)));

  /* if(): folded for numeric conditions */
  CHECK(sym_if(c, SYM_REL_GT, sym_num(c, 1), x, y) == x);
  CHECK(sym_if(c, SYM_REL_GT, sym_num(c, 0), x, y) == y);
  CHECK(sym_if(c, SYM_REL_GE, sym_num(c, 0), x, y) == x);
  CHECK_NEAR(sym_eval(c, sym_if(c, SYM_REL_GT, sym_sub(c, x, y), x, y), &env), 0.3, 0);
  sym_ctx_free(c);

  /* small variables */
  c = sym_ctx_new();
  sym_expr* a = sym_symbol(c, SYM_COORD, 0, "a");
  sym_expr* b = sym_symbol(c, SYM_COORD, 1, "b");
  sym_expr* w = sym_symbol(c, SYM_SPEED, 0, "w");
  sym_expr* ab_before = sym_mul(c, a, b);
  sym_declare_small(c, a);
  sym_declare_small(c, b);
  CHECK(sym_fun1(c, SYM_SIN, a) == a);
  CHECK(sym_fun1(c, SYM_COS, a) == sym_one(c));
  CHECK(sym_fun1(c, SYM_TAN, b) == b);
  CHECK(sym_is_zero(sym_mul(c, a, b)));
  CHECK(sym_is_zero(sym_powi(c, a, 2)));
  CHECK(sym_mul(c, a, w) != sym_zero(c));
  CHECK(sym_is_zero(sym_small_truncate(c, ab_before)));
  /* sin(a)cos(b) + cos(a)sin(b) -> a + b */
  sym_expr* sa = sym_fun1(c, SYM_SIN, a);
  CHECK(sym_add(c, sym_mul(c, sa, sym_fun1(c, SYM_COS, b)),
                sym_mul(c, sym_fun1(c, SYM_COS, a), sym_fun1(c, SYM_SIN, b))) ==
        sym_add(c, a, b));
  sym_ctx_free(c);
  CHECK_DONE();
}
