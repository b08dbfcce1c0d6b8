/* model internals shared by lexer.c, parse.c, read.c, xmlpos.c, validate.c, check.c, eval.c and
 * schema.c; not part of the model.h contract (tests include it to reach the pieces one by one). */
#ifndef KF_MODEL_INTERNAL_H
#define KF_MODEL_INTERNAL_H

#include <stddef.h>

#include "model/model.h"

#include <libxml/tree.h>

/* ---- source text: byte offsets into the raw file become line:col ---- */
typedef struct {
  const char* diag_path; /* the caller's path: diagnostics outlive a model freed on error */
  const char* ast_path;  /* arena copy, for locs kept in the model */
  const char* text;
  size_t len;
  size_t* line_start; /* offset of the first byte of each line */
  int nlines;
} mdl_text;

/* builds the line table in `a` (text must stay alive) */
void mdl_text_init(mdl_text* t, base_arena* a, const char* text, size_t len, const char* diag_path,
                   const char* ast_path);
/* 1-based line and column (columns count characters, not UTF-8 continuation bytes) */
base_loc mdl_text_loc(const mdl_text* t, size_t offset, int for_diag);

/* a piece of text to lex: s[0..n) as decoded, raw[i] its byte offset in the file (raw[n] one past
 * the end). With text NULL (tests), offsets are columns on line 1 of `path`. */
typedef struct {
  const char* s;
  int n;
  const size_t* raw; /* NULL: offset base + i */
  size_t base;
  const mdl_text* text;
  const char* path; /* used when text is NULL */
} mdl_span;

base_loc mdl_span_loc(const mdl_span* sp, int i);  /* for the model's ASTs */
base_loc mdl_span_dloc(const mdl_span* sp, int i); /* for diagnostics */

/* ---- positions of XML start tags in the raw text (xmlpos.c; urdf.c uses them too) ---- */
/* where an element's start tag is: '<' and one past '>' (read.c keeps one in each element's
 * _private before anything else reads the document) */
typedef struct {
  size_t start, end;
} mdl_elpos;

/* the next start tag from *cursor; it must be `qname` (start tags come in document order) */
int mdl_xml_find_start_tag(const char* t, size_t n, size_t* cursor, const char* qname,
                           mdl_elpos* out);
/* the raw value [*vs, *ve) of attribute `name` in a start tag (and where its name starts) */
int mdl_xml_find_attr(const char* t, const mdl_elpos* p, const char* name, size_t* vs, size_t* ve,
                      size_t* name_start);

/* ---- URDF (urdf.c): a <robot> document converted into the text of a kanefmu model ---- */
/* root: the <robot> element (an xmlNode*, indexed by read.c); appends the model's XML to out.
 * Returns 0, or -1 with errors (file:line:col in the URDF) in d. */
int mdl_urdf_convert(base_buf* out, void* root, const mdl_text* text, const mdl_urdf_options* o,
                     base_diags* d);

/* ---- lexer ---- */
typedef enum {
  MDL_TOK_END,
  MDL_TOK_NUM,
  MDL_TOK_NAME,
  MDL_TOK_PLUS,
  MDL_TOK_MINUS,
  MDL_TOK_STAR,
  MDL_TOK_SLASH,
  MDL_TOK_CARET,
  MDL_TOK_LPAREN,
  MDL_TOK_RPAREN,
  MDL_TOK_COMMA,
  MDL_TOK_LT,
  MDL_TOK_LE,
  MDL_TOK_GT,
  MDL_TOK_GE,
  MDL_TOK_ERROR
} mdl_tok_kind;

typedef struct {
  mdl_tok_kind kind;
  int pos, len;    /* in the span's decoded text */
  double num;      /* NUM */
  const char* err; /* ERROR: what is wrong at pos */
} mdl_tok;

typedef struct {
  const char* s;
  int n, pos;
} mdl_lexer;

void mdl_lex_init(mdl_lexer* lx, const char* s, int n);
mdl_tok mdl_lex_next(mdl_lexer* lx);
/* how a token kind is written, for messages ("'+'", "a number", "the end") */
const char* mdl_tok_what(mdl_tok_kind k);

/* ---- parser: precedence climbing over the operator table in parse.c ---- */
/* parses a comma-separated list of at most `max` expressions into out[] (starts[i]: where item i
 * begins, for messages about the item as a whole); returns the count, or -1 after reporting the
 * first syntax error in diags. Names are left unresolved (ref/index/type set by check.c). */
int mdl_parse_list(mdl_ast** out, base_loc* starts, int max, base_arena* a, const mdl_span* sp,
                   base_diags* d);

/* ---- functions of the expression language, as data (check.c types them, eval.c evaluates) ---- */
typedef enum {
  MDL_FN_SIN,
  MDL_FN_COS,
  MDL_FN_TAN,
  MDL_FN_ASIN,
  MDL_FN_ACOS,
  MDL_FN_ATAN,
  MDL_FN_ATAN2,
  MDL_FN_SQRT,
  MDL_FN_EXP,
  MDL_FN_LOG,
  MDL_FN_ABS,
  MDL_FN_SIGN,
  MDL_FN_MIN,
  MDL_FN_MAX,
  MDL_FN_IF,
  MDL_FN_DOT,
  MDL_FN_CROSS,
  MDL_FN_MAG,
  MDL_FN_POS,
  MDL_FN_VEL,
  MDL_FN_ANGVEL,
  MDL_FN_KINETIC,           /* kinetic(): kinetic energy of all bodies */
  MDL_FN_GRAVITY_POTENTIAL, /* gravity_potential(): potential energy of gravity */
  MDL_NFNS
} mdl_fn;

typedef struct {
  const char* name;
  int nargs;
  mdl_type arg; /* type of every argument (if: see check.c) */
  mdl_type ret;
  int kinematic; /* depends on the motion (pos, vel, angvel, kinetic, gravity_potential) */
} mdl_fn_info;

extern const mdl_fn_info mdl_fns[MDL_NFNS];
int mdl_fn_find(const char* name); /* -1 when unknown */

/* ---- evaluation ---- */
/* value of a constant expression: scalars in v[0] (returns 0), vectors in v[0..2] (returns 1).
 * Unit vectors count as the axes of one frame (callers have checked they are parallel). Returns
 * -1 for anything that is not constant. */
int mdl_eval_any(double v[3], const mdl_model* m, const mdl_ast* e);
/* eigenvalues (ascending) of the symmetric 3x3 [[a0,a3,a4],[a3,a1,a5],[a4,a5,a2]], by Jacobi */
void mdl_sym3_eig(double lam[3], const double a[6]);

/* ---- the embedded schema (schema.c): the text of kanefmu-model.xsd ---- */
/* returns a malloc'd copy of the embedded XSD text */
char* mdl_schema_text(void);

/* ---- the model-wide name table (check.c) ---- */
typedef enum {
  MDL_NK_PARAM,
  MDL_NK_INPUT,
  MDL_NK_COORD,
  MDL_NK_SPEED,
  MDL_NK_BODY,
  MDL_NK_POINT,
  MDL_NK_LOAD,
  MDL_NK_OUTPUT,
  MDL_NK_EULER /* an Euler parameter q_<body>_e<k>: index into model.coords */
} mdl_name_kind;

typedef struct {
  const char* name;
  mdl_name_kind kind;
  int index;
  base_loc loc;
} mdl_name;

typedef struct {
  mdl_name* items;
  int n, cap;
  int* slots; /* open addressing: index+1 into items, 0 empty */
  int nslots;
} mdl_names;

void mdl_names_free(mdl_names* t);
/* adds a name; returns the earlier entry if the name is taken (nothing added), else NULL */
const mdl_name* mdl_names_add(mdl_names* t, const char* name, mdl_name_kind kind, int index,
                              base_loc loc);
const mdl_name* mdl_names_find(const mdl_names* t, const char* name);
/* the nearest name (of the kinds in `kinds`, a bit mask) close enough to be a typo, or NULL */
const char* mdl_names_suggest(const mdl_names* t, const char* name, unsigned kinds);
/* "a parameter", "a coordinate", ... */
const char* mdl_name_kind_what(mdl_name_kind k);
/* Levenshtein distance, capped: returns cap + 1 when larger */
int mdl_edit_distance(const char* a, const char* b, int cap);

/* ---- the reader's state (read.c builds, check.c resolves) ---- */
typedef struct {
  mdl_model* m;
  base_diags* d;
  mdl_text text;
  mdl_names names;
  int tree_ok; /* parents resolved without cycles: frame checks can follow them */
} mdl_reader;

/* records an error (warning) with loc moved to the caller's path */
void mdl_err(mdl_reader* rd, base_code code, base_loc loc, const char* fmt, ...)
    __attribute__((format(printf, 4, 5)));
void mdl_warn(mdl_reader* rd, base_loc loc, const char* fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* what an expression may use */
enum {
  MDL_ALLOW_UNITS = 1,   /* unit vectors */
  MDL_ALLOW_VARYING = 2, /* inputs, t, coordinates, speeds, pos/vel/angvel */
  MDL_ALLOW_LENGTH = 4   /* length, length_rate (lineforce magnitude) */
};

typedef struct {
  const char* what; /* "mass of body 'B'", for messages */
  int allow;        /* MDL_ALLOW_* */
  int param_limit;  /* only parameters with a smaller index (parameter values); -1: all */
  int frame;        /* unit vectors must be fixed in this body (-1 = N); -2: any frame */
  int self;         /* unit vectors of this body and the bodies it carries are refused; -2 none */
} mdl_cx;

/* resolves every name of e, types every node and checks the result has type `want`; `start` is
 * where the expression begins. Returns 0, or -1 after reporting one error. */
int mdl_check_expr(mdl_reader* rd, mdl_ast* e, base_loc start, mdl_type want, const mdl_cx* cx);
/* n constant values (a position, the inertia): each must evaluate to a finite number; the first
 * that does not is an error at its place, named by `parts` ("x", "y", "z" or "Ixx", ...).
 * Returns 0 when all are finite. */
int mdl_check_finite(mdl_reader* rd, mdl_ast* const* e, int n, const char* what,
                     const char* const* parts);
/* the body whose axes are parallel to b's: climbs while joints have no rotation (-1 = N) */
int mdl_frame_root(const mdl_model* m, int b);

/* ---- the XML reader: read.c builds the model from the XML tree, xmlpos.c finds places in
 * the raw text (start tags, attributes, line:col), validate.c reports libxml2 parse and schema
 * errors there ---- */
typedef struct {
  mdl_reader r;
  xmlDoc* doc;
  int xml_failed;
  xmlNode **param_el, **body_el, **point_el, **load_el, **output_el;
  xmlNode *gravity_el, *experiment_el, *root;
  xmlNode** small_el;
  xmlNode** initial_el;
  xmlNode** nominal_el;
  int nnominal_el;
  int nsmall_el, ninitial_el, nuser_points;
  const xmlNode* last_node; /* schema errors: one per element and attribute */
  char last_attr[128];
} mdl_xreader;

static inline base_arena* mdl_xr_arena(mdl_xreader* rd) { return &rd->r.m->arena; }

static inline int mdl_is_ws(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

/* xmlpos.c */
void mdl_xml_index(mdl_xreader* rd, xmlNode* node, size_t* cursor);
base_loc mdl_el_loc(mdl_xreader* rd, const xmlNode* el);
int mdl_get_attr(mdl_xreader* rd, xmlNode* el, const char* name, mdl_span* sp);
/* where an attribute's value starts (its first non-blank), or the element when absent */
base_loc mdl_attr_loc(mdl_xreader* rd, xmlNode* el, const char* name);
/* where an attribute's name is (for "no such attribute") */
base_loc mdl_attr_name_loc(mdl_xreader* rd, xmlNode* el, const char* name);

/* validate.c */
/* libxml2 reports where it noticed the problem, usually just past it: for the two commonest
 * mistakes, step back to the token itself and say what to do */
void mdl_on_xml_error(void* ud, xmlErrorPtr err);
int mdl_validate(mdl_xreader* rd);

#endif
