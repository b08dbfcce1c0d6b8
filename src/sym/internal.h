/* sym internals shared by expr.c, transform.c and vec.c; not for other layers */
#ifndef KF_SYM_INTERNAL_H
#define KF_SYM_INTERNAL_H

#include "sym/expr.h"

/* open-addressing map from node id to node (memo tables, intermediate-variable table) */
typedef struct {
  uint32_t* keys;
  sym_expr** vals;
  uint32_t cap, n;
} idmap;

void idmap_init(idmap* m);
void idmap_free(idmap* m);
sym_expr* idmap_get(const idmap* m, uint32_t key);
void idmap_put(idmap* m, uint32_t key, sym_expr* val);

struct sym_ctx {
  base_arena arena;
  sym_expr** table; /* hash-cons table */
  uint32_t table_cap, table_n;
  uint32_t next_id;
  sym_expr *zero, *one, *nan;
  int nsmall;
  sym_expr** syms[SYM_NSYMKINDS]; /* symbols by kind and index */
  int nsyms[SYM_NSYMKINDS], nsyms_cap[SYM_NSYMKINDS];
  idmap interm_of, const_of; /* definition id -> named symbol */
  /* memos whose results depend on the nodes alone while no symbol is declared small:
   * sym_declare_small and sym_clear_error empty both */
  idmap hoisted;                 /* sym_hoist_consts's results, kept across calls */
  struct sym_mul_memo* mul_memo; /* sym_mul's recent products by operand ids, made on first use */
  double* eval_val;          /* evaluation memo, by node id */
  uint32_t* eval_stamp;
  uint32_t eval_cap, stamp;
  int no_grouping; /* > 0 while a sum regrouped by constant coefficients is rebuilt */
  int depth; /* recursion depth of the transformation under way */
  char err[256];
};

/* deeper than this, a recursive transformation stops with an error instead of overflowing the
 * C stack (the DAGs of real models are a few hundred levels deep) */
#define SYM_MAX_DEPTH 20000

sym_expr* sym_intern_node(sym_ctx* ctx, int kind, int fn, double num, uint32_t n,
                          sym_expr* const* args, int32_t index);
sym_expr* sym_fail(sym_ctx* ctx, const char* msg);
double sym_fold_fn(int fn, double x, double y);

#endif
