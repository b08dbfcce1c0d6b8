/* sym/expr: scalar expressions as a hash-consed DAG.
 *
 * Structurally equal expressions are the same pointer. Sums and products are canonical:
 *   ADD: num + sum of terms; each term is a non-ADD, non-number node; a term with a numeric
 *        coefficient other than 1 is a MUL whose `num` is that coefficient. Terms are sorted by id
 *        and like terms are collected (x + x -> 2x, x - x -> 0).
 *   MUL: num * product of factors; each factor is a non-MUL, non-number node or a POW of such a
 *        node to a numeric exponent. Factors are sorted by the id of their base and like bases
 *        are collected (x*x -> x^2, x/x -> 1).
 * Ids are handed out in creation order, so the canonical order (and all output derived from it)
 * depends only on the order in which expressions are built: deterministic for the same input.
 *
 * Numbers are doubles; integers are exact; no rationals are kept (1/3 is the double nearest).
 * The engine never aborts: a failure (exact division by zero, an invalid function argument found
 * while folding numbers) sets ctx->err and returns the shared `nan` node, which every later
 * operation propagates, so a caller checks once at the end of a computation.
 */
#ifndef KF_SYM_EXPR_H
#define KF_SYM_EXPR_H

#include <stdint.h>

#include "base/base.h"

typedef enum {
  SYM_NUM,    /* number: num */
  SYM_SYMBOL, /* symbol: symkind, index, name, def (for intermediates) */
  SYM_ADD,    /* num + args[0] + ... + args[n-1] */
  SYM_MUL,    /* num * args[0] * ... * args[n-1] */
  SYM_POW,    /* args[0] ^ args[1] */
  SYM_FUN,    /* fn(args[0] [, args[1]]) */
  SYM_IF      /* args[0] rel 0 ? args[1] : args[2], rel is `>` or `>=` (fn field) */
} sym_kind;

typedef enum {
  SYM_PARAM,     /* model parameter p[index] */
  SYM_COORD,     /* generalized coordinate q[index] */
  SYM_SPEED,     /* generalized speed u[index] */
  SYM_SPEED_DOT, /* derivative of a speed u'[index] */
  SYM_INPUT,     /* model input in[index] */
  SYM_TIME,      /* time t */
  SYM_INTERM,    /* intermediate variable: stands for `def` (the paper's «...», Eq. 9) */
  SYM_CONST,     /* derived constant c[index]: a parameter-only expression `def` */
  SYM_SEED,      /* direction of a directional derivative (sym_jvp), seed[index] */
  SYM_NSYMKINDS
} sym_symkind;

typedef enum {
  SYM_SIN, SYM_COS, SYM_TAN, SYM_ASIN, SYM_ACOS, SYM_ATAN, SYM_ATAN2, SYM_SQRT, SYM_EXP,
  SYM_LOG, SYM_ABS, SYM_SIGN, SYM_MIN, SYM_MAX,
  SYM_NFNS
} sym_fn;

enum { SYM_REL_GT = 0, SYM_REL_GE = 1 }; /* relation of an SYM_IF, in its fn field */

/* node flags */
enum {
  SYM_F_SMALL = 1, /* symbol declared small */
  SYM_F_CONST = 2, /* depends on numbers and parameters only */
};

typedef struct sym_expr sym_expr;
struct sym_expr {
  uint32_t id;     /* creation order; also the canonical sort key */
  uint8_t kind;    /* sym_kind */
  uint8_t fn;      /* sym_fn for FUN, relation for IF, sym_symkind for SYMBOL */
  uint8_t flags;   /* SYM_F_* */
  uint8_t small;   /* order of smallness: 0 not small, 1 a small symbol (or sin of one), k a product of k */
  uint32_t n;      /* number of args */
  int32_t index;   /* SYMBOL: index within its kind */
  uint64_t hash;
  double num;      /* NUM: value; ADD: constant term; MUL: coefficient */
  const char* name; /* SYMBOL */
  sym_expr* def;   /* SYMBOL of kind INTERM or CONST: the expression it stands for */
  sym_expr* args[];
};

/* the table of operators as data: one row per function, used by printer, evaluator,
 * differentiator and op counter alike */
typedef struct {
  const char* name;  /* as written in model files */
  const char* c_name; /* as printed in C */
  int arity;
} sym_fn_info;
extern const sym_fn_info sym_fn_table[SYM_NFNS];
/* function by model-file name, -1 when unknown */
int sym_fn_lookup(const char* name);

typedef struct sym_ctx sym_ctx;

/* ---- context ---- */
sym_ctx* sym_ctx_new(void);
void sym_ctx_free(sym_ctx* ctx);
/* first error of the context, NULL if none; cleared by sym_clear_error */
const char* sym_error(const sym_ctx* ctx);
void sym_clear_error(sym_ctx* ctx);
/* number of distinct nodes and bytes in use, for benchmarks */
uint32_t sym_node_count(const sym_ctx* ctx);
size_t sym_bytes(const sym_ctx* ctx);

/* ---- leaves ---- */
sym_expr* sym_num(sym_ctx* ctx, double v);
sym_expr* sym_zero(sym_ctx* ctx);
sym_expr* sym_one(sym_ctx* ctx);
/* a symbol is identified by (kind, index); name is copied on first creation */
sym_expr* sym_symbol(sym_ctx* ctx, sym_symkind kind, int index, const char* name);
/* declare a symbol small: sin x -> x, cos x -> 1, tan x -> x, small*small -> 0 from now on */
void sym_declare_small(sym_ctx* ctx, sym_expr* symbol);
/* all symbols of a kind created so far, in index order; returns count */
int sym_symbols_of_kind(const sym_ctx* ctx, sym_symkind kind, sym_expr** out, int cap);

/* ---- building ---- */
sym_expr* sym_add(sym_ctx* ctx, sym_expr* a, sym_expr* b);
sym_expr* sym_sub(sym_ctx* ctx, sym_expr* a, sym_expr* b);
sym_expr* sym_addn(sym_ctx* ctx, int n, sym_expr* const* terms);
sym_expr* sym_mul(sym_ctx* ctx, sym_expr* a, sym_expr* b);
sym_expr* sym_muln(sym_ctx* ctx, int n, sym_expr* const* factors);
sym_expr* sym_neg(sym_ctx* ctx, sym_expr* a);
sym_expr* sym_div(sym_ctx* ctx, sym_expr* a, sym_expr* b); /* error on exact division by 0 */
sym_expr* sym_pow(sym_ctx* ctx, sym_expr* base, sym_expr* expo);
sym_expr* sym_powi(sym_ctx* ctx, sym_expr* base, double expo);
sym_expr* sym_fun1(sym_ctx* ctx, sym_fn fn, sym_expr* a);
sym_expr* sym_fun2(sym_ctx* ctx, sym_fn fn, sym_expr* a, sym_expr* b);
/* if(c rel 0, a, b); the condition c is what becomes an event indicator */
sym_expr* sym_if(sym_ctx* ctx, int rel, sym_expr* c, sym_expr* a, sym_expr* b);
/* the paper's «e»: e itself when trivial (number, symbol, number*symbol), otherwise a new
 * intermediate symbol standing for e (the same one for the same e) */
sym_expr* sym_interm(sym_ctx* ctx, sym_expr* e);
/* a named derived constant for a parameter-only expression (the same one for the same e);
 * e itself when it is a number or a single parameter */
sym_expr* sym_const(sym_ctx* ctx, sym_expr* e);

/* ---- queries ---- */
static inline int sym_is_num(const sym_expr* e) { return e->kind == SYM_NUM; }
static inline int sym_is_zero(const sym_expr* e) { return e->kind == SYM_NUM && e->num == 0.0; }
static inline int sym_is_one(const sym_expr* e) { return e->kind == SYM_NUM && e->num == 1.0; }
int sym_is_nan(const sym_expr* e);
/* does e depend on symbol s? (looks through intermediates) */
int sym_depends_on(sym_ctx* ctx, sym_expr* e, sym_expr* s);

/* ---- transformations (memoised per call) ---- */
/* partial derivative de/dx, x a symbol; intermediates are differentiated through their defs */
sym_expr* sym_diff(sym_ctx* ctx, sym_expr* e, sym_expr* x);
/* total time derivative; dsym(sym) gives the time derivative of a symbol (NULL means constant);
 * time itself has derivative 1 */
typedef sym_expr* (*sym_dsym_fn)(void* ud, sym_ctx* ctx, sym_expr* symbol);
sym_expr* sym_dt(sym_ctx* ctx, sym_expr* e, sym_dsym_fn dsym, void* ud);
/* replace symbols: map(sym) returns the replacement or NULL to keep it */
typedef sym_expr* (*sym_map_fn)(void* ud, sym_ctx* ctx, sym_expr* symbol);
sym_expr* sym_subst(sym_ctx* ctx, sym_expr* e, sym_map_fn map, void* ud);
/* directional derivatives (Jacobian-vector products) of es: the derivative of each es[i] along
 * tangent(sym) for every leaf symbol (NULL: zero; constants and time are not differentiated
 * unless tangent says so); intermediates are differentiated through their definitions and the
 * results are named, so the tangent code shares the structure of the original */
void sym_jvp(sym_ctx* ctx, int n, sym_expr* const* es, sym_map_fn tangent, void* ud,
             sym_expr** out);
/* rebuild e with the small-variable rules applied (useful after declaring more symbols small) */
sym_expr* sym_small_truncate(sym_ctx* ctx, sym_expr* e);
/* replace every intermediate and constant symbol by its definition, recursively */
sym_expr* sym_expand_interm(sym_ctx* ctx, sym_expr* e);
/* out[i] = es[i] with every parameter-only part named as a constant (SYM_CONST): a node that
 * depends on parameters alone, and the parameter-only operands of a sum or product taken
 * together; through intermediates, sharing the work over the n expressions */
void sym_hoist_consts(sym_ctx* ctx, int n, sym_expr* const* es, sym_expr** out);

/* ---- numerical evaluation ---- */
/* values by symbol kind and index: env.v[SYM_COORD][i] is q_i; env.t is time.
 * Intermediates and constants are evaluated through their definitions. */
typedef struct {
  const double* v[SYM_NSYMKINDS];
  double t;
} sym_env;
double sym_eval(sym_ctx* ctx, sym_expr* e, const sym_env* env);
/* evaluate several at once sharing the work */
void sym_eval_many(sym_ctx* ctx, int n, sym_expr* const* es, const sym_env* env, double* out);

/* ---- printing (for listings and debugging; the C emitter uses sym/tape) ---- */
void sym_print(base_buf* b, const sym_expr* e);

#endif
