/* sym/vec: basis-free vectors and dyadics over a tree of body frames (paper Eqs. 5-9).
 *
 * A vector is a sum of (scalar x unit vector) terms whose unit vectors may belong to different
 * frames; a dyadic is a sum of (scalar x unit vector x unit vector) terms. Frames form a tree,
 * each a rotation of its parent: b_i = sum_j R[3i+j] a_j. A dot or cross product of unit vectors of
 * two frames uses their direction cosines, found through the tree and cached; where frames share
 * an axis the cosines are exact numbers (after a rotation about axis 3, b3.a3 = 1, no trig).
 * Expressing a vector in a chosen frame is a dot product with that frame's basis dyadic.
 *
 * Terms are kept merged and sorted (by frame, then axis), so equal vectors written in the same
 * bases have equal term lists. Values are small structs; term storage lives in the vec_sys arena.
 */
#ifndef KF_SYM_VEC_H
#define KF_SYM_VEC_H

#include "sym/expr.h"

typedef struct vec_sys vec_sys;
typedef struct vec_frame vec_frame;

typedef struct {
  sym_expr* c;
  const vec_frame* f;
  int i; /* axis 0..2 */
} vec_term;

typedef struct {
  int n;
  const vec_term* t;
} sym_vec;

typedef struct {
  sym_expr* c;
  const vec_frame* f1;
  int i1;
  const vec_frame* f2;
  int i2;
} dyad_term;

typedef struct {
  int n;
  const dyad_term* t;
} sym_dyad;

struct vec_frame {
  int id;
  int depth;
  const char* name;
  const vec_frame* parent;
  sym_expr* R[9]; /* rows: this frame's unit vectors in the parent's basis */
  const vec_sys* sys;
};

vec_sys* vec_sys_new(sym_ctx* ctx);
void vec_sys_free(vec_sys* s);
/* first error (a frame of another system, ...), NULL if none */
const char* vec_error(const vec_sys* s);

/* the root (inertial) frame */
const vec_frame* vec_root(vec_sys* s, const char* name);
/* a frame rotated from parent: unit vector i is sum_j R[3i+j] * parent unit vector j */
const vec_frame* vec_frame_new(vec_sys* s, const char* name, const vec_frame* parent,
                               sym_expr* const R[9]);
/* direction cosine a_i . b_j */
sym_expr* vec_cos(vec_sys* s, const vec_frame* a, int i, const vec_frame* b, int j);

/* ---- vectors ---- */
sym_vec vec_zero(void);
sym_vec vec_unit(vec_sys* s, const vec_frame* f, int i);
/* c0 f0 + c1 f1 + c2 f2 */
sym_vec vec_in(vec_sys* s, const vec_frame* f, sym_expr* const c[3]);
sym_vec vec_add(vec_sys* s, sym_vec a, sym_vec b);
sym_vec vec_sub(vec_sys* s, sym_vec a, sym_vec b);
sym_vec vec_scale(vec_sys* s, sym_expr* k, sym_vec v);
sym_vec vec_neg(vec_sys* s, sym_vec v);
sym_expr* vec_dot(vec_sys* s, sym_vec a, sym_vec b);
/* a x b; a term pair of different frames is evaluated in the frame of a's term */
sym_vec vec_cross(vec_sys* s, sym_vec a, sym_vec b);
/* v . F (F's basis dyadic): the same vector written in frame f only */
sym_vec vec_express(vec_sys* s, sym_vec v, const vec_frame* f);
/* component of v along f_i */
sym_expr* vec_comp(vec_sys* s, sym_vec v, const vec_frame* f, int i);
/* the paper's «v»: every non-trivial coefficient replaced by an intermediate variable */
sym_vec vec_interm(vec_sys* s, sym_vec v);
/* maps each coefficient through fn (e.g. sym_diff against a speed) */
typedef sym_expr* (*vec_coef_fn)(void* ud, sym_ctx* ctx, sym_expr* c);
sym_vec vec_map(vec_sys* s, sym_vec v, vec_coef_fn fn, void* ud);
int vec_is_zero(sym_vec v);

/* ---- dyadics ---- */
sym_dyad dyad_zero(void);
/* sum_ij M[3i+j] f_i f_j */
sym_dyad dyad_in(vec_sys* s, const vec_frame* f, sym_expr* const M[9]);
sym_dyad dyad_basis(vec_sys* s, const vec_frame* f);
sym_dyad dyad_outer(vec_sys* s, sym_vec a, sym_vec b);
sym_dyad dyad_add(vec_sys* s, sym_dyad a, sym_dyad b);
sym_dyad dyad_scale(vec_sys* s, sym_expr* k, sym_dyad d);
/* v . D and D . v */
sym_vec vec_dot_dyad(vec_sys* s, sym_vec v, sym_dyad d);
sym_vec dyad_dot_vec(vec_sys* s, sym_dyad d, sym_vec v);
/* v x D: sum c (v x f1_i) f2_j */
sym_dyad vec_cross_dyad(vec_sys* s, sym_vec v, sym_dyad d);
/* F . D . F: D with both sides written in frame f */
sym_dyad dyad_express(vec_sys* s, sym_dyad d, const vec_frame* f);
sym_dyad dyad_interm(vec_sys* s, sym_dyad d);
/* component f_i . D . g_j */
sym_expr* dyad_comp(vec_sys* s, sym_dyad d, const vec_frame* f, int i, const vec_frame* g, int j);


#endif
