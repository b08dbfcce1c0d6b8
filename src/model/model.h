/* model: the model file (docs/model-format.md) read into a validated, constant description.
 *
 * Expressions stay as syntax trees (mdl_ast) with their source places: they mention unit vectors
 * and kinematic functions (pos, vel, angvel) whose meaning only the formalism (src/mb) can give,
 * so mb evaluates them. The reader has already checked every name and every scalar/vector type,
 * so evaluation cannot fail on them; mb reports anything else it finds with the node's loc.
 */
#ifndef KF_MODEL_MODEL_H
#define KF_MODEL_MODEL_H

#include "base/base.h"

typedef enum {
  MDL_NUM,    /* num */
  MDL_NAME,   /* ref says what the name resolved to */
  MDL_NEG,    /* -a[0] */
  MDL_ADD,    /* a[0] + a[1] */
  MDL_SUB,    /* a[0] - a[1] */
  MDL_MUL,    /* a[0] * a[1]   (scalar*scalar, scalar*vector, vector*scalar) */
  MDL_DIV,    /* a[0] / a[1]   (divisor scalar) */
  MDL_POW,    /* a[0] ^ a[1]   (scalars) */
  MDL_CMP,    /* a[0] cmp a[1], only as the condition of if(); cmp in `op` */
  MDL_CALL    /* fn(a[0], ...): name in `name`, args a[0..n-1] */
} mdl_ast_kind;

typedef enum { MDL_LT, MDL_LE, MDL_GT, MDL_GE } mdl_cmp;

/* what a name refers to */
typedef enum {
  MDL_REF_PARAM,   /* index into model.params */
  MDL_REF_INPUT,   /* index into model.inputs */
  MDL_REF_TIME,
  MDL_REF_COORD,   /* index into model.dofs: q_<dof> */
  MDL_REF_SPEED,   /* index into model.dofs: u_<dof> */
  MDL_REF_UNIT,    /* unit vector: body index (-1 = N), axis 0..2 */
  MDL_REF_POINT,   /* index into model.points (every body's origin and cm are points too) */
  MDL_REF_BODY,    /* body index, -1 = N (argument of angvel) */
  MDL_REF_LOCAL,   /* a name local to one expression: lineforce `length` (0), `length_rate` (1) */
  MDL_REF_EULER    /* index into model.coords: an Euler parameter q_<body>_e<k> */
} mdl_ref_kind;

typedef enum { MDL_SCALAR, MDL_VECTOR, MDL_POINTT, MDL_BODYT, MDL_BOOL } mdl_type;

typedef struct mdl_ast mdl_ast;
struct mdl_ast {
  mdl_ast_kind kind;
  mdl_type type;     /* checked by the reader */
  base_loc loc;
  double num;
  const char* name;  /* NAME: the identifier; CALL: the function name */
  int op;            /* CMP: mdl_cmp */
  mdl_ref_kind ref;
  int index;         /* NAME: see mdl_ref_kind */
  int axis;          /* NAME of a unit vector */
  int n;
  mdl_ast** a;
};

typedef struct {
  const char* name;
  const char* unit;        /* "" when none */
  const char* description; /* "" when none */
  double value;            /* evaluated start value */
  mdl_ast* expr;           /* as written (may refer to earlier parameters) */
  base_loc loc;
} mdl_param;

typedef struct {
  const char* name, *unit, *description;
  double start;
  base_loc loc;
} mdl_input;

/* one degree of freedom of a joint: coordinate q_<name>, speed u_<name> */
typedef struct {
  const char* name;
  int body;        /* owning body */
  int is_rotation; /* 0: translation */
  int slot;        /* 0..2: position within its joint's translations or rotations */
  base_loc loc;
} mdl_dof;

typedef struct {
  const char* name;
  int parent;           /* -1 = N */
  mdl_ast* mass;        /* scalar */
  mdl_ast* cm[3];       /* body frame, from body origin */
  mdl_ast* inertia[6];  /* Ixx Iyy Izz Ixy Ixz Iyz about cm, body axes */
  mdl_ast* joint[3];    /* joint point in parent frame, from parent origin */
  int ntrans;
  mdl_ast* trans_dir[3]; /* vectors, constant in the parent frame */
  int trans_dof[3];      /* indices into model.dofs */
  int nrot;              /* 0, 1 or 3 */
  int rot_axes[3];       /* 1..3 */
  int rot_dof[3];
  int euler;             /* 3 rotations with coordinates="euler": four Euler parameters */
  mdl_ast* d_rot;        /* vector or NULL (default: parent axis i1) */
  mdl_ast* d_ref;        /* vector or NULL (default: parent axis i1 mod 3 + 1) */
  int origin_point, cm_point; /* indices into model.points */
  base_loc loc;
} mdl_body;

/* one coordinate of the state: q_<dof> of a dof, or one of the four Euler parameters
 * q_<body>_e0..e3 that stand for the three angles of a joint with coordinates="euler" (its dofs
 * keep their speeds u_<dof>; q_<dof> then names the angle, computed from the parameters) */
typedef struct {
  const char* name; /* "q_<dof>" or "q_<body>_e<k>" */
  int dof;          /* the dof; Euler parameters: the joint's first rotation dof */
  int euler;        /* -1, or k of e_k (e0 the scalar part) */
} mdl_coord;

typedef struct {
  const char* name;
  int body;        /* -1 = N */
  mdl_ast* at[3];  /* body frame, from body origin; for <body>.cm the body's cm expressions */
  int is_cm;       /* the <body>.cm point: at = cm */
  base_loc loc;
} mdl_point;

typedef enum { MDL_FORCE, MDL_LINEFORCE, MDL_MOMENT } mdl_load_kind;

typedef struct {
  mdl_load_kind kind;
  const char* name;
  int body;      /* FORCE, MOMENT: the body acted on */
  int point;     /* FORCE: application point; LINEFORCE: point1 */
  int point2;    /* LINEFORCE */
  int reaction;  /* body receiving the reaction, -1 = N (i.e. none), -2 = no reaction given */
  mdl_ast* expr; /* FORCE, MOMENT: vector; LINEFORCE: scalar magnitude (tension > 0) */
  base_loc loc;
} mdl_load;

typedef struct {
  const char* name, *unit, *description;
  mdl_ast* expr; /* scalar */
  base_loc loc;
} mdl_output;

typedef struct {
  const char* file; /* path as given */
  const char* name;
  const char* description;
  mdl_param* params;   int nparams;
  mdl_input* inputs;   int ninputs;
  mdl_body* bodies;    int nbodies;   /* parents come before children */
  mdl_dof* dofs;       int ndofs;     /* in body order, translations before rotations */
  mdl_point* points;   int npoints;
  mdl_load* loads;     int nloads;
  mdl_output* outputs; int noutputs;
  mdl_ast* gravity;    /* vector or NULL */
  int* small;          int nsmall;    /* dof indices declared small... */
  int* small_is_speed;                /* ...and whether the coordinate (0) or the speed (1) */
  int has_experiment;
  double start_time, stop_time, step_size, tolerance;
  base_arena arena;    /* owns everything above */
  double* q_start;     /* ndofs: start values of the coordinates (<initial>; default 0) */
  double* u_start;     /* ndofs: start values of the speeds */
  double* q_nominal;   /* ndofs: nominals of the coordinates (<nominal>; 0 where none is given) */
  double* u_nominal;   /* ndofs: nominals of the speeds */
  /* the state's coordinates, in dof order with each Euler joint's four parameters in place of
   * its three angles; ncoords == ndofs when no joint has coordinates="euler" */
  mdl_coord* coords;   int ncoords;
  int* dof_coord;      /* ndofs: the coordinate of dof i (Euler dofs: the joint's e0) */
  double* coord_start;   /* ncoords: start values (Euler parameters from the initial angles) */
  double* coord_nominal; /* ncoords: nominals (1 for Euler parameters) */
} mdl_model;

/* limits on what is read, each reported with its value and the place that breaks it: the file's
 * size (checked before reading, and while reading what has no size, like a pipe), the bodies, the
 * dofs, and the other elements (parameters, inputs, points, forces, outputs, initial, small) */
#define MDL_MAX_FILE_BYTES (64u << 20)
#define MDL_MAX_BODIES 4096
#define MDL_MAX_DOFS 4096
#define MDL_MAX_ITEMS 65536

/* how a URDF file (root element <robot>, docs/urdf.md) becomes a model; zero-initialised fields
 * take the defaults given */
typedef struct {
  int floating_base;     /* the root link gets a 6-DOF free joint (default: fixed to N) */
  int gravity_set;       /* gravity[] given; default 9.81 m/s2 along -z */
  double gravity[3];
  int snap_set;          /* snap given; default MDL_URDF_SNAP */
  double snap;           /* rpy angles within this of a multiple of pi/2 become that multiple */
  double friction_speed; /* Coulomb friction's smoothing speed; 0: MDL_URDF_FRICTION_SPEED */
  const char* const* pose_links; /* links whose pose becomes outputs */
  int npose_links;
} mdl_urdf_options;

#define MDL_URDF_SNAP 5e-5
#define MDL_URDF_FRICTION_SPEED 1e-2

typedef struct {
  const mdl_urdf_options* urdf; /* NULL: defaults */
  base_buf* converted;          /* not NULL: receives the model text a URDF file became */
} mdl_read_options;

/* reads, schema-validates and checks a model file. Returns NULL with errors in diags on any
 * error; warnings (e.g. inertia violating the triangle inequality) are added to diags too. */
mdl_model* mdl_read_file(const char* path, base_diags* diags);
/* the same from a string (tests); `path` is used in messages */
mdl_model* mdl_read_string(const char* text, const char* path, base_diags* diags);
/* the same with options (NULL: defaults) */
mdl_model* mdl_read_file_opts(const char* path, const mdl_read_options* o, base_diags* diags);
mdl_model* mdl_read_string_opts(const char* text, const char* path, const mdl_read_options* o,
                                base_diags* diags);
void mdl_free(mdl_model* m);

/* adds outputs for every body's origin (<b>_x/_y/_z), mass center (<b>_cm_x/...) and axes
 * (<b>_R11 ... <b>_R33: N's axis i . b's axis k), for scripts/view.py (src/model/pose.c) */
base_code mdl_add_pose_outputs(mdl_model* m, base_diags* d);

/* the nominal of coordinate (speed = 0) or speed (1) i: the model's <nominal>, else the
 * magnitude of its start value where that is not 0, else 1 */
double mdl_state_nominal(const mdl_model* m, int speed, int i);

/* the Euler parameters e0..e3 (e0 the scalar part) of the rotation by angles q[0..2] about
 * the successive body axes axes[0..2] (1..3): e = e_a1(q1) e_a2(q2) e_a3(q3) */
void mdl_euler_from_angles(const int axes[3], const double q[3], double e[4]);

/* evaluates a scalar AST that uses numbers and parameters only (NAN if it uses anything else) */
double mdl_eval_const(const mdl_model* m, const mdl_ast* e);

#endif
