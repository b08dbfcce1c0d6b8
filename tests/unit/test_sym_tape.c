/* sym/tape: op counts on hand-checked shapes, tape vs sym_eval on random expression sets, the
 * printed C compiled and run, byte-identical output */
#define _POSIX_C_SOURCE 200809L
#include <ctype.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "sym/expr.h"
#include "sym/tape.h"

static const sym_tape_opts no_pairs = {1, 1};
static const sym_tape_opts no_factor = {0, 1};

/* ---- names: q[i], u[i], p[i], c[i], t; short names for the hand-checked examples ---- */
static void c_name(void* ud, base_buf* b, const sym_expr* s) {
  (void)ud;
  static const char* arr[SYM_NSYMKINDS] = {"p", "q", "u", "ud", "in", "t", "zi", "c"};
  if (s->fn == SYM_TIME)
    base_buf_puts(b, "t");
  else
    base_buf_printf(b, "%s[%d]", arr[s->fn], (int)s->index);
}

static void short_name(void* ud, base_buf* b, const sym_expr* s) {
  (void)ud;
  base_buf_puts(b, s->name);
}

static int same(sym_opcount a, long adds, long muls, long divs, long funs, long assigns) {
  int ok =
      a.adds == adds && a.muls == muls && a.divs == divs && a.funs == funs && a.assigns == assigns;
  if (!ok)
    fprintf(stderr, "  counts: adds %ld muls %ld divs %ld funs %ld assigns %ld\n", a.adds, a.muls,
            a.divs, a.funs, a.assigns);
  return ok;
}

/* The operators of printed C counted from the text alone, by rules of C's syntax and none of the
 * tape's: binary + and -, a unary - on anything but a literal, and the comparison of a ?: are
 * adds; * muls; / divs; a name followed by ( a call; one assignment per ';'. A character the
 * rules do not know makes every count -1. */
static sym_opcount count_printed(const char* s) {
  sym_opcount k = {0, 0, 0, 0, 0};
  int after_operand = 0; /* the last token ended an operand (so a - is binary) */
  const char* p = s;
  while (*p) {
    unsigned char ch = (unsigned char)*p;
    if (ch == ' ' || ch == '\n') {
      p++;
    } else if (isalpha(ch) || ch == '_') {
      const char* q = p;
      while (isalnum((unsigned char)*q) || *q == '_') q++;
      int keyword = (q - p == 5 && !strncmp(p, "const", 5)) || (q - p == 6 && !strncmp(p, "double", 6));
      if (!keyword) {
        if (*q == '(') k.funs++;
        after_operand = *q != '(';
      }
      p = q;
    } else if (isdigit(ch) || ((ch == '-' || ch == '.') && !after_operand &&
                               (isdigit((unsigned char)p[1]) || p[1] == '.' ||
                                !strncmp(p + 1, "INFINITY", 8)))) {
      char* end = NULL;
      strtod(p, &end);
      if (end == p) break;
      p = end;
      after_operand = 1;
    } else if (ch == '[') {
      while (*p && *p != ']') p++;
      if (*p) p++;
      after_operand = 1;
    } else if (ch == ')') {
      p++;
      after_operand = 1;
    } else if (ch == '+' || ch == '-' || ch == '*' || ch == '/' || ch == '?') {
      if (ch == '*')
        k.muls++;
      else if (ch == '/')
        k.divs++;
      else
        k.adds++;
      p++;
      after_operand = 0;
    } else if (ch == ';') {
      k.assigns++;
      p++;
      after_operand = 0;
    } else if (ch == '(' || ch == '=' || ch == '<' || ch == '>' || ch == ':' || ch == ',') {
      p++;
      after_operand = 0;
    } else {
      break;
    }
  }
  if (*p) k.adds = k.muls = k.divs = k.funs = k.assigns = -1;
  return k;
}

/* prints outputs y[0..n-1] with the short names */
static const char* text_opts(sym_ctx* c, int n, sym_expr* const* es, sym_opcount* cnt,
                             int* ntemps, const sym_tape_opts* opts) {
  static base_buf b;
  static const char* tg[] = {"y[0]", "y[1]", "y[2]", "y[3]"};
  b.len = 0;
  if (b.data) b.data[0] = 0;
  sym_tape* t = sym_tape_build_opts(c, n, es, opts);
  if (!t) return "";
  sym_tape_print_c(&b, t, tg, short_name, NULL, 0);
  if (cnt) *cnt = sym_tape_count(t);
  if (ntemps) *ntemps = sym_tape_ntemps(t);
  sym_tape_free(t);
  return b.data ? b.data : "";
}

static const char* text(sym_ctx* c, int n, sym_expr* const* es, sym_opcount* cnt, int* ntemps) {
  return text_opts(c, n, es, cnt, ntemps, NULL);
}

/* the printed text, the tape's counts and the counts read off the text, against the expected */
#define CHECK_TEXT_OPTS(opts, c, n, es, want, ...)                                         \
  do {                                                                                     \
    sym_opcount cnt_;                                                                      \
    const char* got_ = text_opts(c, n, es, &cnt_, NULL, opts);                             \
    if (strcmp(got_, want) != 0) {                                                         \
      fprintf(stderr, "%s:%d: printed\n%s  expected\n%s", __FILE__, __LINE__, got_, want); \
      check_failures++;                                                                    \
    }                                                                                      \
    CHECK(same(cnt_, __VA_ARGS__));                                                        \
    CHECK(same(count_printed(got_), __VA_ARGS__));                                         \
    const sym_tape_opts* o_ = (opts);                                                      \
    if (!o_) CHECK(same(sym_count(c, n, es), __VA_ARGS__));                                \
  } while (0)
#define CHECK_TEXT(c, n, es, want, ...) CHECK_TEXT_OPTS(NULL, c, n, es, want, __VA_ARGS__)

static void hand_checked(void) {
  sym_ctx* c = sym_ctx_new();
  sym_expr* a = sym_symbol(c, SYM_COORD, 0, "a");
  sym_expr* b = sym_symbol(c, SYM_COORD, 1, "b");
  sym_expr* cc = sym_symbol(c, SYM_COORD, 2, "c");
  sym_expr* d = sym_symbol(c, SYM_COORD, 3, "d");
  sym_expr* e = sym_symbol(c, SYM_COORD, 4, "e");
  sym_expr* x = sym_symbol(c, SYM_COORD, 5, "x");
  sym_expr* two = sym_num(c, 2);
  sym_expr* o[4];

  /* a*b + c*d - 2*e: the three products, two joins of which one is a subtraction; terms stay
   * in canonical (id) order except that a positive one leads */
  sym_expr* ab = sym_mul(c, a, b);
  sym_expr* cd = sym_mul(c, cc, d);
  o[0] = sym_sub(c, sym_add(c, ab, cd), sym_mul(c, two, e));
  CHECK_TEXT(c, 1, o, "y[0] = a*b - 2.0*e + c*d;\n", 2, 3, 0, 0, 1);
  /* x^3 by multiplication: two multiplies */
  o[0] = sym_powi(c, x, 3);
  CHECK_TEXT(c, 1, o, "y[0] = x*x*x;\n", 0, 2, 0, 0, 1);
  /* binary powering: x^4 = (x^2)^2, x^5 = (x^2)^2 x, x^8 = ((x^2)^2)^2 */
  o[0] = sym_powi(c, x, 4);
  CHECK_TEXT(c, 1, o, "const double z0 = x*x;\ny[0] = z0*z0;\n", 0, 2, 0, 0, 2);
  o[0] = sym_powi(c, x, 5);
  CHECK_TEXT(c, 1, o, "const double z0 = x*x;\ny[0] = z0*z0*x;\n", 0, 3, 0, 0, 2);
  o[0] = sym_powi(c, x, 8);
  CHECK_TEXT(c, 1, o, "const double z0 = x*x;\nconst double z1 = z0*z0;\ny[0] = z1*z1;\n", 0, 3, 0,
             0, 3);
  /* a/(b*c): one multiply, one division shared by the denominator */
  o[0] = sym_div(c, a, sym_mul(c, b, cc));
  CHECK_TEXT(c, 1, o, "y[0] = a/(b*c);\n", 0, 1, 1, 0, 1);
  /* a*b/(c*d^2) */
  o[0] = sym_div(c, sym_mul(c, a, b), sym_mul(c, cc, sym_powi(c, d, 2)));
  CHECK_TEXT(c, 1, o, "y[0] = a*b/(c*d*d);\n", 0, 3, 1, 0, 1);
  /* sin(x)*sin(x): the sine once, in a temporary */
  o[0] = sym_mul(c, sym_fun1(c, SYM_SIN, x), sym_fun1(c, SYM_SIN, x));
  CHECK_TEXT(c, 1, o, "const double z0 = sin(x);\ny[0] = z0*z0;\n", 0, 1, 0, 1, 2);
  /* (a + b)^2 through a temporary */
  o[0] = sym_powi(c, sym_add(c, a, b), 2);
  CHECK_TEXT(c, 1, o, "const double z0 = a + b;\ny[0] = z0*z0;\n", 1, 1, 0, 0, 2);
  /* a shared subexpression is computed once: a + b feeds two outputs */
  sym_expr* s = sym_add(c, a, b);
  o[0] = sym_mul(c, sym_fun1(c, SYM_SIN, s), cc);
  o[1] = sym_fun1(c, SYM_COS, s);
  CHECK_TEXT(c, 2, o, "const double z0 = a + b;\ny[0] = c*sin(z0);\ny[1] = cos(z0);\n", 1, 1, 0, 2,
             3);
  /* signs: a folded negation is free, an unfoldable one is a subtract, a coefficient absorbs it */
  o[0] = sym_sub(c, sym_one(c), x);
  CHECK_TEXT(c, 1, o, "y[0] = 1.0 - x;\n", 1, 0, 0, 0, 1);
  o[0] = sym_sub(c, b, a);
  CHECK_TEXT(c, 1, o, "y[0] = b - a;\n", 1, 0, 0, 0, 1);
  o[0] = sym_neg(c, sym_mul(c, a, b));
  CHECK_TEXT(c, 1, o, "y[0] = -a*b;\n", 1, 1, 0, 0, 1);
  o[0] = sym_mul(c, sym_num(c, -2), sym_mul(c, a, b));
  CHECK_TEXT(c, 1, o, "y[0] = -2.0*a*b;\n", 0, 2, 0, 0, 1);
  o[0] = sym_sub(c, sym_neg(c, a), b);
  CHECK_TEXT(c, 1, o, "y[0] = -a - b;\n", 2, 0, 0, 0, 1);
  o[0] = sym_sub(c, sym_mul(c, sym_num(c, -3), a), b);
  CHECK_TEXT(c, 1, o, "y[0] = -3.0*a - b;\n", 1, 1, 0, 0, 1);
  /* a coefficient over a denominator is the numerator: 2/x is one division */
  o[0] = sym_div(c, two, x);
  CHECK_TEXT(c, 1, o, "y[0] = 2.0/x;\n", 0, 0, 1, 0, 1);
  o[0] = sym_div(c, sym_num(c, -1), x);
  CHECK_TEXT(c, 1, o, "y[0] = -1.0/x;\n", 0, 0, 1, 0, 1);
  /* square roots and other powers */
  o[0] = sym_powi(c, x, 0.5);
  CHECK_TEXT(c, 1, o, "y[0] = sqrt(x);\n", 0, 0, 0, 1, 1);
  o[0] = sym_mul(c, a, sym_powi(c, x, -0.5));
  CHECK_TEXT(c, 1, o, "y[0] = a/sqrt(x);\n", 0, 0, 1, 1, 1);
  o[0] = sym_powi(c, x, -0.5);
  CHECK_TEXT(c, 1, o, "y[0] = 1.0/sqrt(x);\n", 0, 0, 1, 1, 1);
  o[0] = sym_powi(c, x, 1.5);
  CHECK_TEXT(c, 1, o, "y[0] = pow(x, 1.5);\n", 0, 0, 0, 1, 1);
  o[0] = sym_pow(c, x, a);
  CHECK_TEXT(c, 1, o, "y[0] = pow(x, a);\n", 0, 0, 0, 1, 1);
  /* a sum in a product and in a denominator is parenthesised */
  o[0] = sym_mul(c, sym_add(c, a, b), sym_sub(c, cc, d));
  CHECK_TEXT(c, 1, o, "y[0] = (a + b)*(c - d);\n", 2, 1, 0, 0, 1);
  o[0] = sym_div(c, a, sym_add(c, b, cc));
  CHECK_TEXT(c, 1, o, "y[0] = a/(b + c);\n", 1, 0, 1, 0, 1);
  o[0] = sym_sub(c, a, sym_mul(c, b, sym_add(c, cc, d)));
  CHECK_TEXT(c, 1, o, "y[0] = a - b*(c + d);\n", 2, 1, 0, 0, 1);
  /* functions by their C names; the comparison of an if is a subtract */
  o[0] = sym_fun2(c, SYM_MIN, sym_fun1(c, SYM_ABS, a), sym_fun1(c, SYM_SIGN, b));
  CHECK_TEXT(c, 1, o, "y[0] = fmin(fabs(a), kf_sign(b));\n", 0, 0, 0, 3, 1);
  o[0] = sym_if(c, SYM_REL_GT, sym_sub(c, x, a), b, sym_mul(c, two, cc));
  CHECK_TEXT(c, 1, o, "y[0] = (x - a > 0.0 ? b : 2.0*c);\n", 2, 1, 0, 0, 1);
  o[0] = sym_if(c, SYM_REL_GE, x, b, cc);
  CHECK_TEXT(c, 1, o, "y[0] = (x >= 0.0 ? b : c);\n", 1, 0, 0, 0, 1);
  o[0] = sym_if(c, SYM_REL_GT, sym_sub(c, sym_neg(c, x), a), b, cc);
  CHECK_TEXT(c, 1, o, "y[0] = (a + x < 0.0 ? b : c);\n", 2, 0, 0, 0, 1);
  /* numbers read back as the same double */
  o[0] = sym_mul(c, sym_num(c, 0.1), x);
  CHECK_TEXT(c, 1, o, "y[0] = 0.1*x;\n", 0, 1, 0, 0, 1);
  static const double vals[] = {1.0 / 3.0, 2.0 / 3.0, 1e-300, 6.02214076e23, 0.1 + 0.2};
  for (int i = 0; i < 5; i++) {
    o[0] = sym_mul(c, sym_num(c, vals[i]), x);
    const char* s = text(c, 1, o, NULL, NULL);
    CHECK(strncmp(s, "y[0] = ", 7) == 0);
    char* end;
    CHECK(strtod(s + 7, &end) == vals[i]);
    CHECK(strcmp(end, "*x;\n") == 0);
  }
  o[0] = sym_add(c, x, sym_num(c, 1e20));
  CHECK_TEXT(c, 1, o, "y[0] = x + 1e+20;\n", 1, 0, 0, 0, 1);
  /* an intermediate variable gets a temporary even when used once */
  o[0] = sym_mul(c, sym_interm(c, sym_add(c, sym_mul(c, a, b), cc)), d);
  CHECK_TEXT(c, 1, o, "const double z0 = c + a*b;\ny[0] = d*z0;\n", 1, 2, 0, 0, 2);
  /* an output used by another output is a temporary */
  o[0] = sym_add(c, a, b);
  o[1] = sym_mul(c, o[0], cc);
  CHECK_TEXT(c, 2, o, "const double z0 = a + b;\ny[0] = z0;\ny[1] = c*z0;\n", 1, 1, 0, 0, 3);
  /* leaves and numbers as outputs */
  o[0] = x;
  o[1] = sym_num(c, -0.5);
  CHECK_TEXT(c, 2, o, "y[0] = x;\ny[1] = -0.5;\n", 0, 0, 0, 0, 2);

  /* pairwise CSE: a*b shared by a*b*c and a*b*d; a + b by a + b + c and d - a - b */
  sym_expr* abc = sym_muln(c, 3, (sym_expr*[]){a, b, cc});
  sym_expr* abd = sym_muln(c, 3, (sym_expr*[]){a, b, d});
  o[0] = abc;
  o[1] = abd;
  CHECK_TEXT(c, 2, o, "const double z0 = a*b;\ny[0] = z0*c;\ny[1] = z0*d;\n", 0, 3, 0, 0, 3);
  o[0] = sym_addn(c, 3, (sym_expr*[]){a, b, cc});
  o[1] = sym_sub(c, d, sym_add(c, a, b));
  CHECK_TEXT(c, 2, o, "const double z0 = a + b;\ny[0] = z0 + c;\ny[1] = d - z0;\n", 3, 0, 0, 0, 3);
  /* the pair inside a denominator, and a product that is exactly the pair */
  o[0] = sym_div(c, cc, sym_mul(c, a, b));
  o[1] = sym_mul(c, abd, e);
  o[2] = sym_mul(c, a, b);
  CHECK_TEXT(c, 3, o, "const double z0 = a*b;\ny[0] = c/z0;\ny[1] = z0*d*e;\ny[2] = z0;\n", 0, 3, 1,
             0, 4);
  /* ... and the same without it */
  o[0] = abc;
  o[1] = abd;
  CHECK_TEXT_OPTS(&no_pairs, c, 2, o, "y[0] = a*b*c;\ny[1] = a*b*d;\n", 0, 4, 0, 0, 2);
  /* a pair's coefficients must match up to a common sign: 2a + b and -2a - b + c share */
  o[0] = sym_add(c, sym_mul(c, two, a), b);
  o[1] = sym_sub(c, cc, o[0]);
  o[2] = sym_add(c, sym_mul(c, sym_num(c, 3), a), b);
  CHECK_TEXT(c, 3, o,
             "const double z0 = 2.0*a + b;\ny[0] = z0;\ny[1] = c - z0;\ny[2] = 3.0*a + b;\n", 3, 2,
             0, 0, 4);
  /* common factors out of sums: x*a + x*b costs one multiply, not two. (Operands are made one
   * statement at a time: the order of a call's arguments is the compiler's, and the order of
   * creation is the order of a sum's terms.) */
  sym_expr* xa = sym_mul(c, x, a);
  sym_expr* xb = sym_mul(c, x, b);
  o[0] = sym_add(c, xa, xb);
  CHECK_TEXT(c, 1, o, "y[0] = x*(a + b);\n", 1, 1, 0, 0, 1);
  CHECK_TEXT_OPTS(&no_factor, c, 1, o, "y[0] = a*x + b*x;\n", 1, 2, 0, 0, 1);
  /* the most frequent factor first, then the inner sum again; a common coefficient goes out too */
  sym_expr* ad = sym_mul(c, a, d);
  sym_expr* bd = sym_mul(c, b, d);
  sym_expr* t1 = sym_muln(c, 3, (sym_expr*[]){two, x, ad});
  sym_expr* t2 = sym_muln(c, 3, (sym_expr*[]){two, x, bd});
  sym_expr* t3 = sym_muln(c, 3, (sym_expr*[]){two, x, cc});
  o[0] = sym_addn(c, 4, (sym_expr*[]){t1, t2, t3, e});
  CHECK_TEXT(c, 1, o, "y[0] = e + 2.0*x*(d*(a + b) + c);\n", 3, 3, 0, 0, 1);
  /* a common denominator */
  sym_expr* ax = sym_div(c, a, x);
  sym_expr* bcx = sym_div(c, sym_mul(c, b, cc), x);
  o[0] = sym_add(c, ax, bcx);
  CHECK_TEXT(c, 1, o, "y[0] = (a + b*c)/x;\n", 1, 1, 1, 0, 1);
  /* not where it saves nothing (x alone over y), nor a product used elsewhere, nor an
   * intermediate variable's definition */
  sym_expr* xda = sym_div(c, x, a);
  sym_expr* xdb = sym_div(c, x, b);
  o[0] = sym_add(c, xda, xdb);
  CHECK_TEXT(c, 1, o, "y[0] = x/a + x/b;\n", 1, 0, 2, 0, 1);
  o[0] = sym_add(c, xa, xb);
  o[1] = xa;
  CHECK_TEXT(c, 2, o, "const double z0 = a*x;\ny[0] = z0 + b*x;\ny[1] = z0;\n", 1, 2, 0, 0, 3);
  o[0] = sym_add(c, sym_interm(c, xa), xb);
  CHECK_TEXT(c, 1, o, "const double z0 = a*x;\ny[0] = b*x + z0;\n", 1, 2, 0, 0, 2);
  /* signs travel to where they are free: -a*b named once and used by two sums is not a
   * negation but two subtractions; an all-negative sum is stored as its magnitude */
  sym_expr* nab = sym_interm(c, sym_neg(c, sym_mul(c, a, b)));
  o[0] = sym_add(c, nab, cc);
  o[1] = sym_add(c, nab, d);
  CHECK_TEXT(c, 2, o, "const double z0 = a*b;\ny[0] = c - z0;\ny[1] = d - z0;\n", 2, 1, 0, 0, 3);
  sym_expr* nsum = sym_interm(c, sym_sub(c, sym_neg(c, a), b));
  o[0] = sym_add(c, nsum, cc);
  o[1] = sym_mul(c, nsum, sym_fun1(c, SYM_SIN, d));
  o[2] = sym_fun1(c, SYM_COS, nsum);
  CHECK_TEXT(c, 3, o,
             "const double z0 = a + b;\ny[0] = c - z0;\ny[1] = -z0*sin(d);\ny[2] = cos(z0);\n", 3,
             1, 0, 2, 4);
  /* ... even functions drop it */
  o[0] = sym_fun1(c, SYM_ABS, nab);
  CHECK_TEXT(c, 1, o, "y[0] = fabs(a*b);\n", 0, 1, 0, 1, 1);
  /* an intermediate and its own expansion are like terms once the intermediate is looked through */
  sym_expr* sb = sym_mul(c, sym_fun1(c, SYM_SIN, a), b);
  o[0] = sym_sub(c, sym_interm(c, sb), sb);
  CHECK_TEXT(c, 1, o, "y[0] = 0.0;\n", 0, 0, 0, 0, 1);
  o[0] = sym_add(c, sym_sub(c, sym_interm(c, sb), sym_mul(c, two, sb)), cc);
  CHECK_TEXT(c, 1, o, "const double z0 = b*sin(a);\ny[0] = c - z0;\n", 1, 1, 0, 1, 2);

  /* dead code: nodes no output needs are never visited */
  sym_expr* unused = sym_fun1(c, SYM_EXP, sym_add(c, a, x));
  (void)unused;
  o[0] = sym_mul(c, a, x);
  CHECK_TEXT(c, 1, o, "y[0] = a*x;\n", 0, 1, 0, 0, 1);
  CHECK(sym_error(c) == NULL);
  sym_ctx_free(c);
}

/* evaluation at the boundaries random points never reach: if at 0 (> vs >=), sign of 0 */
static void boundaries(void) {
  sym_ctx* c = sym_ctx_new();
  sym_expr* x = sym_symbol(c, SYM_COORD, 0, "x");
  sym_expr* a = sym_symbol(c, SYM_COORD, 1, "a");
  sym_expr* b = sym_symbol(c, SYM_COORD, 2, "b");
  sym_expr* o[6] = {sym_if(c, SYM_REL_GE, x, a, b),
                    sym_if(c, SYM_REL_GT, x, a, b),
                    sym_fun1(c, SYM_SIGN, x),
                    sym_mul(c, sym_fun1(c, SYM_SIGN, x), a),
                    sym_if(c, SYM_REL_GE, sym_sub(c, sym_neg(c, x), a), a, b),
                    sym_if(c, SYM_REL_GT, sym_sub(c, sym_neg(c, x), a), a, b)};
  sym_tape* t = sym_tape_build(c, 6, o);
  double q[3] = {0.0, 2.0, 3.0}, got[6], want[6];
  sym_env env;
  memset(&env, 0, sizeof env);
  env.v[SYM_COORD] = q;
  for (int k = 0; k < 3 && t; k++) {
    q[0] = k == 0 ? 0.0 : (k == 1 ? -0.5 : 0.5);
    sym_tape_eval(t, &env, got);
    sym_eval_many(c, 6, o, &env, want);
    for (int i = 0; i < 6; i++) CHECK(got[i] == want[i]);
  }
  /* -x - a at x = -2, a = 2 is exactly 0: >= takes a, > takes b, also when flipped to <= and < */
  q[0] = -2.0;
  if (t) sym_tape_eval(t, &env, got);
  CHECK(got[4] == 2.0 && got[5] == 3.0);
  q[0] = 0.0;
  if (t) sym_tape_eval(t, &env, got);
  CHECK(got[0] == 2.0 && got[1] == 3.0 && got[2] == 0.0);
  sym_tape_free(t);
  sym_ctx_free(c);
}

/* ---- random expression sets ---- */
typedef struct {
  uint64_t s;
} rng;
static uint32_t rnd(rng* r) {
  r->s = r->s * 6364136223846793005ull + 1442695040888963407ull;
  return (uint32_t)(r->s >> 33);
}
static double rndu(rng* r) { return (rnd(r) + 0.5) / 2147483648.0; } /* (0, 1) */

enum {
  NQ = 6,
  NU = 3,
  NP = 4,
  POOL = 64
};

typedef struct {
  sym_ctx* c;
  rng r;
  sym_expr* leaf[NQ + NU + NP + 1];
  int nleaf;
  sym_expr* pool[POOL]; /* earlier expressions, reused for sharing */
  int npool;
} gen;

static sym_expr* g_expr(gen* g, int depth);

static sym_expr* g_leaf(gen* g) {
  if (g->npool && rnd(&g->r) % 3 == 0) return g->pool[rnd(&g->r) % (uint32_t)g->npool];
  return g->leaf[rnd(&g->r) % (uint32_t)g->nleaf];
}

/* bounded: powers of it stay well-conditioned (a large x^5 inside a cosine would amplify
 * rounding differences past any fair tolerance) */
static sym_expr* g_bounded(gen* g, int depth) {
  sym_ctx* c = g->c;
  sym_expr* e = g_expr(g, depth);
  switch (rnd(&g->r) % 4) {
    case 0: return sym_fun1(c, SYM_SIN, e);
    case 1: return sym_fun1(c, SYM_COS, e);
    case 2: return sym_fun1(c, SYM_ATAN, e);
    default: return g->leaf[rnd(&g->r) % (uint32_t)g->nleaf];
  }
}

/* bounded away from zero and positive: safe for logs, roots, negative powers */
static sym_expr* g_pos(gen* g, int depth) {
  sym_ctx* c = g->c;
  sym_expr* e = g_expr(g, depth);
  switch (rnd(&g->r) % 3) {
    case 0: return sym_add(c, sym_num(c, 1.5), sym_powi(c, sym_fun1(c, SYM_ATAN, e), 2));
    case 1: return sym_fun1(c, SYM_EXP, sym_fun1(c, SYM_SIN, e));
    default: return sym_add(c, sym_num(c, 2), sym_fun1(c, SYM_COS, e));
  }
}

static sym_expr* g_expr(gen* g, int depth) {
  sym_ctx* c = g->c;
  if (depth <= 0) return g_leaf(g);
  sym_expr* e;
  sym_expr* t[5];
  int n = 2 + (int)(rnd(&g->r) % 3);
  static const double coefs[] = {1, 1, -1, 2, -3, 0.5, -0.25};
  static const double expos[] = {2, 3, 4, 5, -1, -2, 0.5, -0.5, 1.5, -1.5};
  switch (rnd(&g->r) % 12) {
    case 0:
    case 1:
      for (int i = 0; i < n; i++)
        t[i] = sym_mul(c, sym_num(c, coefs[rnd(&g->r) % 7]), g_expr(g, depth - 1));
      e = sym_addn(c, n, t);
      break;
    case 2:
    case 3:
      for (int i = 0; i < n; i++) t[i] = g_expr(g, depth - 1);
      t[n] = sym_num(c, coefs[rnd(&g->r) % 7]);
      e = sym_muln(c, n + 1, t);
      break;
    case 4: {
      double k = expos[rnd(&g->r) % 10];
      int safe = k == floor(k) && k > 0;
      e = sym_powi(c, safe ? g_bounded(g, depth - 1) : g_pos(g, depth - 1), k);
      break;
    }
    case 5: e = sym_fun1(c, rnd(&g->r) % 2 ? SYM_SIN : SYM_COS, g_expr(g, depth - 1)); break;
    case 6: e = sym_fun1(c, SYM_ATAN, g_expr(g, depth - 1)); break;
    case 7: e = sym_fun1(c, rnd(&g->r) % 2 ? SYM_LOG : SYM_SQRT, g_pos(g, depth - 1)); break;
    case 8: {
      static const sym_fn f2[] = {SYM_ATAN2, SYM_MIN, SYM_MAX};
      e = sym_fun2(c, f2[rnd(&g->r) % 3], g_expr(g, depth - 1), g_expr(g, depth - 1));
      break;
    }
    case 9:
      e = sym_if(c, (int)(rnd(&g->r) % 2), g_expr(g, depth - 1), g_expr(g, depth - 1),
                 g_expr(g, depth - 1));
      break;
    case 10: e = sym_div(c, g_expr(g, depth - 1), g_pos(g, depth - 1)); break;
    default: e = sym_interm(c, g_expr(g, depth - 1)); break;
  }
  if (rnd(&g->r) % 4 == 0) e = sym_fun1(c, rnd(&g->r) % 2 ? SYM_ABS : SYM_SIGN, e);
  if (g->npool < POOL)
    g->pool[g->npool++] = e;
  else
    g->pool[rnd(&g->r) % POOL] = e;
  return e;
}

static void gen_init(gen* g, sym_ctx* c, uint64_t seed) {
  memset(g, 0, sizeof *g);
  g->c = c;
  g->r.s = seed;
  char name[16];
  for (int i = 0; i < NQ; i++) {
    snprintf(name, sizeof name, "q%d", i);
    g->leaf[g->nleaf++] = sym_symbol(c, SYM_COORD, i, name);
  }
  for (int i = 0; i < NU; i++) {
    snprintf(name, sizeof name, "u%d", i);
    g->leaf[g->nleaf++] = sym_symbol(c, SYM_SPEED, i, name);
  }
  for (int i = 0; i < NP; i++) {
    snprintf(name, sizeof name, "p%d", i);
    g->leaf[g->nleaf++] = sym_symbol(c, SYM_PARAM, i, name);
  }
  g->leaf[g->nleaf++] = sym_symbol(c, SYM_TIME, 0, "t");
}

/* an expression set: outputs of random depth, some derivatives, one named constant */
static int gen_set(gen* g, sym_expr** out, int cap) {
  int n = 0;
  sym_ctx* c = g->c;
  sym_expr* p01 = sym_add(c, sym_mul(c, g->leaf[NQ + NU], g->leaf[NQ + NU + 1]), sym_one(c));
  sym_expr* k = sym_const(c, p01);
  while (n < cap - 2) {
    sym_expr* e = g_expr(g, 2 + (int)(rnd(&g->r) % 4));
    if (rnd(&g->r) % 5 == 0) e = sym_mul(c, e, k);
    out[n++] = e;
  }
  out[n] = sym_diff(c, out[0], g->leaf[0]);
  n++;
  out[n] = sym_diff(c, out[1], g->leaf[NQ]);
  n++;
  return n;
}

typedef struct {
  double q[NQ], u[NU], p[NP], c[16], t;
} point;

static void rand_point(rng* r, point* pt, sym_env* env, sym_ctx* c) {
  for (int i = 0; i < NQ; i++) pt->q[i] = 2 * rndu(r) - 1;
  for (int i = 0; i < NU; i++) pt->u[i] = 2 * rndu(r) - 1;
  for (int i = 0; i < NP; i++) pt->p[i] = 0.5 + rndu(r);
  pt->t = rndu(r);
  memset(env, 0, sizeof *env);
  env->v[SYM_COORD] = pt->q;
  env->v[SYM_SPEED] = pt->u;
  env->v[SYM_PARAM] = pt->p;
  env->t = pt->t;
  /* derived constants as the emitter will provide them: from their definitions */
  sym_expr* ks[16];
  int nk = sym_symbols_of_kind(c, SYM_CONST, ks, 16);
  for (int i = 0; i < nk && i < 16; i++) pt->c[ks[i]->index] = sym_eval(c, ks[i]->def, env);
  env->v[SYM_CONST] = pt->c;
}

enum {
  NOUT = 24
};

static void random_sets(void) {
  rng r = {12345};
  int compared = 0;
  for (int set = 0; set < 30; set++) {
    sym_ctx* c = sym_ctx_new();
    gen g;
    gen_init(&g, c, 1000 + (uint64_t)set);
    sym_expr* out[NOUT];
    int n = gen_set(&g, out, NOUT);
    CHECK(sym_error(c) == NULL);
    for (int cse = 0; cse < 2; cse++) {
      sym_tape* t = sym_tape_build_opts(c, n, out, cse ? NULL : &no_pairs);
      CHECK(t != NULL);
      if (!t) continue;
      /* the counts are the operators of the printed C, read off the text */
      sym_opcount k = sym_tape_count(t);
      base_buf pr = {0};
      char tgn[NOUT][16];
      const char* tgs[NOUT];
      for (int i = 0; i < n; i++) {
        snprintf(tgn[i], sizeof tgn[i], "y[%d]", i);
        tgs[i] = tgn[i];
      }
      sym_tape_print_c(&pr, t, tgs, c_name, NULL, 2);
      sym_opcount k2 = count_printed(pr.data ? pr.data : "");
      CHECK(k.adds == k2.adds && k.muls == k2.muls && k.divs == k2.divs && k.funs == k2.funs &&
            k.assigns == k2.assigns);
      base_buf_free(&pr);
      CHECK(k.assigns == sym_tape_ntemps(t) + n);
      for (int pt_i = 0; pt_i < 5; pt_i++) {
        point pt;
        sym_env env;
        rand_point(&r, &pt, &env, c);
        double want[NOUT], got[NOUT];
        sym_eval_many(c, n, out, &env, want);
        sym_tape_eval(t, &env, got);
        for (int i = 0; i < n; i++) {
          CHECK_NEAR(got[i], want[i], 1e-12);
          compared++;
        }
      }
      sym_tape_free(t);
    }
    sym_ctx_free(c);
  }
  CHECK(compared == 30 * 2 * 5 * NOUT);
}

/* ---- the printed C, compiled and run ---- */
static int write_program(const char* path, const sym_tape* t, int n) {
  base_buf b = {0};
  char tg[NOUT][16];
  const char* tgs[NOUT];
  for (int i = 0; i < n; i++) {
    snprintf(tg[i], sizeof tg[i], "y[%d]", i);
    tgs[i] = tg[i];
  }
  base_buf_puts(&b,
                "#include <math.h>\n#include <stdio.h>\n"
                "static double kf_sign(double x) { return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0); }\n"
                "static void f(const double* q, const double* u, const double* p, "
                "const double* c, double t, double* y) {\n");
  sym_tape_print_c(&b, t, tgs, c_name, NULL, 2);
  base_buf_printf(&b,
                  "}\nint main(void) {\n"
                  "  double q[%d], u[%d], p[%d], c[16], t, y[%d];\n"
                  "  for (int i = 0; i < %d; i++) if (scanf(\"%%lf\", &q[i]) != 1) return 1;\n"
                  "  for (int i = 0; i < %d; i++) if (scanf(\"%%lf\", &u[i]) != 1) return 1;\n"
                  "  for (int i = 0; i < %d; i++) if (scanf(\"%%lf\", &p[i]) != 1) return 1;\n"
                  "  for (int i = 0; i < 16; i++) if (scanf(\"%%lf\", &c[i]) != 1) return 1;\n"
                  "  if (scanf(\"%%lf\", &t) != 1) return 1;\n"
                  "  f(q, u, p, c, t, y);\n"
                  "  for (int i = 0; i < %d; i++) printf(\"%%.17g\\n\", y[i]);\n"
                  "  return 0;\n}\n",
                  NQ, NU, NP, n, NQ, NU, NP, n);
  FILE* fp = fopen(path, "w");
  if (!fp) {
    base_buf_free(&b);
    return 0;
  }
  fputs(b.data, fp);
  fclose(fp);
  base_buf_free(&b);
  return 1;
}

static void compiled(void) {
  char dir[] = "/tmp/kf_tape_XXXXXX";
  if (!mkdtemp(dir)) {
    CHECK(!"mkdtemp failed");
    return;
  }
  char src[256], exe[256], in[256], outp[256], cmd[1200];
  snprintf(src, sizeof src, "%s/tape.c", dir);
  snprintf(exe, sizeof exe, "%s/tape", dir);
  snprintf(in, sizeof in, "%s/in.txt", dir);
  snprintf(outp, sizeof outp, "%s/out.txt", dir);
  rng r = {777};
  int compared = 0;
  for (int set = 0; set < 6; set++) {
    sym_ctx* c = sym_ctx_new();
    gen g;
    gen_init(&g, c, 5000 + (uint64_t)set);
    sym_expr* out[NOUT];
    int n = gen_set(&g, out, NOUT);
    sym_tape* t = sym_tape_build(c, n, out);
    CHECK(t != NULL);
    if (!t || !write_program(src, t, n)) {
      CHECK(!"could not write the program");
      sym_tape_free(t);
      sym_ctx_free(c);
      continue;
    }
    snprintf(cmd, sizeof cmd, "cc -std=c11 -O1 -Wall -Werror -o %s %s -lm", exe, src);
    int rc = system(cmd);
    CHECK(rc == 0);
    for (int pt_i = 0; rc == 0 && pt_i < 3; pt_i++) {
      point pt;
      sym_env env;
      rand_point(&r, &pt, &env, c);
      FILE* fp = fopen(in, "w");
      CHECK(fp != NULL);
      if (!fp) break;
      for (int i = 0; i < NQ; i++) fprintf(fp, "%.17g\n", pt.q[i]);
      for (int i = 0; i < NU; i++) fprintf(fp, "%.17g\n", pt.u[i]);
      for (int i = 0; i < NP; i++) fprintf(fp, "%.17g\n", pt.p[i]);
      for (int i = 0; i < 16; i++) fprintf(fp, "%.17g\n", pt.c[i]);
      fprintf(fp, "%.17g\n", pt.t);
      fclose(fp);
      snprintf(cmd, sizeof cmd, "%s < %s > %s", exe, in, outp);
      CHECK(system(cmd) == 0);
      double want[NOUT], tape[NOUT];
      sym_eval_many(c, n, out, &env, want);
      sym_tape_eval(t, &env, tape);
      fp = fopen(outp, "r");
      CHECK(fp != NULL);
      if (!fp) break;
      for (int i = 0; i < n; i++) {
        double v;
        CHECK(fscanf(fp, "%lf", &v) == 1);
        CHECK_NEAR(v, want[i], 1e-12);
        CHECK_NEAR(v, tape[i], 1e-14);
        compared++;
      }
      fclose(fp);
    }
    sym_tape_free(t);
    sym_ctx_free(c);
  }
  CHECK(compared == 6 * 3 * NOUT);
  remove(src);
  remove(exe);
  remove(in);
  remove(outp);
  remove(dir);
}

/* ---- determinism: the same construction in two fresh contexts prints the same bytes ---- */
static char* print_set(uint64_t seed) {
  sym_ctx* c = sym_ctx_new();
  gen g;
  gen_init(&g, c, seed);
  sym_expr* out[NOUT];
  int n = gen_set(&g, out, NOUT);
  sym_tape* t = sym_tape_build(c, n, out);
  base_buf b = {0};
  const char* tgs[NOUT];
  char tg[NOUT][16];
  for (int i = 0; i < n; i++) {
    snprintf(tg[i], sizeof tg[i], "y[%d]", i);
    tgs[i] = tg[i];
  }
  if (t) sym_tape_print_c(&b, t, tgs, c_name, NULL, 2);
  sym_tape_free(t);
  sym_ctx_free(c);
  return b.data;
}

static void determinism(void) {
  for (uint64_t seed = 1; seed <= 5; seed++) {
    char* a = print_set(seed);
    char* b = print_set(seed);
    CHECK(a && b && strlen(a) > 100);
    CHECK(a && b && strcmp(a, b) == 0);
    free(a);
    free(b);
  }
}

/* a DAG far deeper than any recursion could take: built and evaluated iteratively, and no
 * statement nests more than a bounded number of parentheses */
static void deep(void) {
  sym_ctx* c = sym_ctx_new();
  sym_expr* a = sym_symbol(c, SYM_PARAM, 0, "a");
  sym_expr* b = sym_symbol(c, SYM_PARAM, 1, "b");
  sym_expr* e = sym_symbol(c, SYM_COORD, 0, "x");
  enum {
    N = 100000
  };
  for (int k = 0; k < N; k++) e = sym_add(c, sym_mul(c, sym_fun1(c, SYM_SIN, e), a), b);
  sym_tape* t = sym_tape_build(c, 1, &e);
  CHECK(t != NULL);
  if (t) {
    double p[2] = {0.7, 0.3}, q[1] = {0.2}, got;
    sym_env env;
    memset(&env, 0, sizeof env);
    env.v[SYM_PARAM] = p;
    env.v[SYM_COORD] = q;
    sym_tape_eval(t, &env, &got);
    double v = 0.2;
    for (int k = 0; k < N; k++) v = sin(v) * 0.7 + 0.3;
    CHECK_NEAR(got, v, 1e-12);
    sym_opcount k = sym_tape_count(t);
    CHECK(k.adds == N && k.muls == N && k.funs == N && k.divs == 0);
    base_buf bb = {0};
    const char* tg[1] = {"y"};
    sym_tape_print_c(&bb, t, tg, short_name, NULL, 0);
    int depth = 0, maxdepth = 0;
    for (size_t i = 0; i < bb.len; i++) {
      if (bb.data[i] == '(' && ++depth > maxdepth) maxdepth = depth;
      if (bb.data[i] == ')') depth--;
    }
    CHECK(maxdepth <= 64);
    base_buf_free(&bb);
  }
  sym_tape_free(t);
  sym_ctx_free(c);
}

/* a tape printed in two ranges: values the second range reads from the first pass through the
 * scratch array, a slot is reused once its value is dead, the rest stay locals */
static void split_ranges(void) {
  sym_ctx* c = sym_ctx_new();
  sym_expr* a = sym_symbol(c, SYM_COORD, 0, "a");
  sym_expr* b = sym_symbol(c, SYM_COORD, 1, "b");
  sym_expr* cc = sym_symbol(c, SYM_COORD, 2, "c");
  sym_expr* d = sym_symbol(c, SYM_COORD, 3, "d");
  sym_expr* z0 = sym_interm(c, sym_add(c, sym_mul(c, a, b), cc));
  sym_expr* z1 = sym_interm(c, sym_add(c, sym_mul(c, z0, d), a));
  sym_expr* z2 = sym_interm(c, sym_add(c, sym_mul(c, z1, cc), b));
  sym_expr* o[1] = {sym_mul(c, z0, z2)};
  sym_tape* t = sym_tape_build(c, 1, o);
  CHECK(t && sym_tape_nstmts(t) == 4);
  if (!t) return;
  static const char* tg[] = {"y[0]"};
  int bounds[3] = {0, 2, 4}, slot[3];
  /* z0 and z1 cross into the second range; neither may share a slot */
  CHECK(sym_tape_slots(t, 2, bounds, slot) == 2);
  CHECK(slot[0] >= 0 && slot[1] >= 0 && slot[0] != slot[1] && slot[2] == -1);
  base_buf b1 = {0}, b2 = {0};
  sym_tape_print_c_range(&b1, t, tg, short_name, NULL, 0, 0, 2, slot, "w", NULL, NULL);
  sym_tape_print_c_range(&b2, t, tg, short_name, NULL, 0, 2, 4, slot, "w", NULL, NULL);
  char want1[200], want2[200];
  snprintf(want1, sizeof want1,
           "const double z0 = c + a*b;\nw[%d] = z0;\nconst double z1 = a + d*z0;\nw[%d] = z1;\n",
           slot[0], slot[1]);
  snprintf(want2, sizeof want2, "const double z2 = b + c*w[%d];\ny[0] = w[%d]*z2;\n", slot[1],
           slot[0]);
  CHECK(b1.data && strcmp(b1.data, want1) == 0);
  CHECK(b2.data && strcmp(b2.data, want2) == 0);
  if (b1.data && strcmp(b1.data, want1)) fprintf(stderr, "got:\n%s", b1.data);
  if (b2.data && strcmp(b2.data, want2)) fprintf(stderr, "got:\n%s", b2.data);
  base_buf_free(&b1);
  base_buf_free(&b2);
  sym_tape_free(t);
  /* y = z2 alone, one statement a range: z0 is read in range 1 only, so z2 (defined in range 2)
   * takes its slot again; z1, written in range 1 where z0 is still read, may not */
  o[0] = z2;
  t = sym_tape_build(c, 1, o);
  CHECK(t && sym_tape_nstmts(t) == 4);
  if (!t) return;
  int b4[5] = {0, 1, 2, 3, 4}, s4[3];
  CHECK(sym_tape_slots(t, 4, b4, s4) == 2);
  CHECK(s4[0] >= 0 && s4[1] >= 0 && s4[0] != s4[1] && s4[2] == s4[0]);
  sym_tape_free(t);
  sym_ctx_free(c);
}

int main(void) {
  hand_checked();
  deep();
  boundaries();
  random_sets();
  compiled();
  determinism();
  split_ranges();
  CHECK_DONE();
}
