/* kf_rt.h -- internals of the FMU runtime, shared by kf_rt_*.c and by nothing else.
 *
 * One kf_inst per fmi2Instantiate. It owns every byte it uses (through the importer's
 * allocateMemory/freeMemory) and, for Co-Simulation, its own SUNContext and CVODE memory, so
 * instances never share mutable data: any number may live in one process and step in
 * different threads at once.
 */
#ifndef KF_RT_H
#define KF_RT_H

#include <stddef.h>
#include <stdint.h>

#include "fmi2Functions.h"
#include "kf_model.h"
#include "kf_runtime_info.h"

#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>
#include <sundials/sundials_nonlinearsolver.h>
#include <sundials/sundials_nvector.h>

/* states of the FMI 2.0 state machines, as bits so a function lists where it is allowed */
enum {
  KF_INSTANTIATED = 1 << 0,
  KF_INIT_MODE = 1 << 1,
  KF_EVENT_MODE = 1 << 2,        /* ME */
  KF_CT_MODE = 1 << 3,           /* ME: continuous-time mode */
  KF_STEP_COMPLETE = 1 << 4,     /* CS */
  KF_STEP_IN_PROGRESS = 1 << 5,  /* CS: never entered, fmi2DoStep is synchronous */
  KF_STEP_FAILED = 1 << 6,       /* CS: after fmi2DoStep returned fmi2Discard */
  KF_STEP_CANCELED = 1 << 7,     /* CS: never entered */
  KF_TERMINATED = 1 << 8,
  KF_ERROR = 1 << 9,
  KF_FATAL = 1 << 10,
  /* not states: restrict a function to one interface type */
  KF_ONLY_ME = 1 << 16,
  KF_ONLY_CS = 1 << 17
};

#define KF_ANY_STATE                                                                   \
  (KF_INSTANTIATED | KF_INIT_MODE | KF_EVENT_MODE | KF_CT_MODE | KF_STEP_COMPLETE |   \
   KF_STEP_IN_PROGRESS | KF_STEP_FAILED | KF_STEP_CANCELED | KF_TERMINATED | KF_ERROR)
/* where fmi2FreeInstance, fmi2Reset and the FMU state functions are allowed */
#define KF_LIVE_STATES (KF_ANY_STATE & ~KF_STEP_IN_PROGRESS)

#define KF_INST_MAGIC 0x6b66696e73743031ull /* "kfinst01" */

typedef struct kf_inst {
  uint64_t magic;
  fmi2Type type;
  int state;
  char* name;
  fmi2CallbackFunctions cb;

  /* logging: one bit per kf_log_category */
  unsigned log_mask;

  /* experiment */
  int tol_defined;
  double rtol;
  double start_time;
  int stop_defined;
  double stop_time;

  /* the model's data: t and the Real array of kf_model.h, plus KF_VR_MAX_STEP at its end */
  double t;
  double* r;     /* kf_nreal + 1 */
  double* x;     /* = r + kf_vr_x */
  double* dx;    /* = r + kf_vr_dx, a cache */
  double* p;     /* = r + kf_vr_p */
  double* in;    /* = r + kf_vr_in */
  double* y;     /* = r + kf_vr_y, a cache */
  double* c;     /* kf_nc derived constants */
  /* inputs as polynomials in time (fmi2SetRealInputDerivatives): input i is
   * in[i] + in_d1[i] (t - in_t0[i]) + in_d2[i] (t - in_t0[i])^2 / 2 while in_poly */
  double* in_d1; /* ni */
  double* in_d2; /* ni */
  double* in_t0; /* ni */
  double* in_t;  /* ni: scratch, the inputs at one time */
  int in_poly;   /* some input has a non-zero derivative */
  double* y_fd;  /* 2 ny: scratch of fmi2GetRealOutputDerivatives */
  double* rk_work; /* 4 nx: scratch of the runtime's own Runge-Kutta loop (kf_rt_cs.c) */
  double* z;     /* kf_nz event indicators, a cache */
  double* margin;     /* kf_nm margins to singular attitudes (kf_margins), scratch */
  unsigned char* margin_near; /* kf_nm: margin i is below kf_margin_low and was logged */
  int solver;    /* KF_IVR_SOLVER */

  /* what is stale: derived constants after a parameter change; the caches after any change
   * of t, x, p or in */
  int c_dirty;
  int dx_ok, y_ok, z_ok;

  /* Jacobian scratch, column-major as kf_model.h has it */
  double* dfdx;  /* nx*nx */
  double* jac_cache; /* nx*nx: the Jacobian CVODE last had, valid when jac_cached */
  double* dfdin; /* nx*ni */
  double* dydx;  /* ny*nx */
  double* dydin; /* ny*ni */

  /* Co-Simulation */
  SUNContext sunctx;
  void* cvode;        /* CVODE memory, created at the first fmi2DoStep */
  N_Vector yv;        /* wraps x: CVODE's solution vector is the states' own storage */
  N_Vector abstol;
  SUNMatrix jac;
  SUNLinearSolver ls;
  SUNNonlinearSolver nls;
  int* roots;         /* kf_nz, CVodeGetRootInfo */
  int cv_solver;      /* the solver the CVODE memory was made for */
  double cv_rtol;     /* the tolerance it was made with */
  int cv_reinit;      /* restart CVODE (CVodeReInit) before integrating on */
  int cv_maxstep_dirty;
  int cv_tstop_set;   /* CVODE holds cv_tstop as its stop time (only with a stopTime) */
  int cv_quiet;       /* steps since CVODE was last (re)started: after two, it may step past */
  int cv_inputs_only; /* the pending restart is for new inputs alone */
  int jac_cached;     /* jac_cache holds a Jacobian of this CVODE run */
  int jac_reuse;      /* CVODE's next Jacobian request may take jac_cache */
  double cv_tstop;
  double* x_step;     /* kf_nx: the states at the start of the step, restored if it fails */
  int cv_failed_rhs;  /* the RHS callback saw a non-finite derivative ... */
  double cv_failed_t; /* ... at this time */
  int cv_failed_i;    /* ... in this state's derivative */
  fmi2Status cv_msg_status; /* status given to messages of CVODE's error handler */
  double last_ok_time;      /* fmi2LastSuccessfulTime */
  fmi2Status last_step_status;
  int have_step;            /* fmi2DoStep was called since the last (re)start */
  /* ARKODE (ARKStep), the one-step Runge-Kutta solver for steps with new inputs (kf_rt_cs.c) */
  void* ark;          /* ARKStep memory, made on demand */
  int ark_implicit;   /* it was made as DIRK (else explicit RK) */
  int ark_order;      /* explicit: of this order */
  double ark_rtol;    /* with this tolerance */
  N_Vector ark_y;     /* wraps x, as yv does */
  N_Vector ark_abstol;
  SUNMatrix ark_jac;
  SUNLinearSolver ark_ls;
  double ark_h;       /* its last step size, the next step's first one (0: estimate) */
  int ark_stiff;      /* solver auto: the explicit method was found too slow (stiff model) */
  int erk_raised;     /* the explicit method's order above kf_erk_order's (0..3), erk_choose */
  int erk_n;          /* communication steps in its present window */
  long erk_evals;     /* derivative evaluations in the window */
  double erk_base;    /* > 0: order erk_raised is on trial against this many evaluations a step */
  long erk_hold;      /* steps before the next trial */
#define KF_ERK_WINDOW 8 /* communication steps per window of the order choice (kf_rt_cs.c) */
  long stiff_next;    /* solver auto: no stiffness check before this many Runge-Kutta steps */
  int adams_stiff;    /* solver Adams: found stiff, BDF takes the steps (kf_rt_cs.c) */
  int erk_warned;     /* solver ERK: the stiffness warning was given */
  double rk4_h;       /* solver RK4: the fixed step last checked for stability (0: none) */
  uint64_t rk4_phash; /* solver RK4: hash of the parameters at that check */
  long check_next;    /* solver Adams / RK4: the next stability check at this many steps
                       * (n_rk_steps for RK4, n_cv_steps for Adams) */
  long n_cv_steps;    /* communication steps CVODE took */
  int new_inputs;     /* an input was set to a new value since the last fmi2DoStep */
  int cv_stale;       /* the Runge-Kutta solver stepped since CVODE did: CVODE must restart */
  long n_rk_steps;    /* communication steps the Runge-Kutta solver took, for tests */
  long n_reinit;            /* counters, for the logAll trace and tests */
  long n_events;
} kf_inst;

/* ---- kf_rt_common.c ---- */

/* a new window for the explicit method's order choice (kf_rt_cs.c erk_choose) */
void kfrt_erk_window_forget(kf_inst* m);

/* the instance behind c if it may call fn in its state (mask of KF_* bits), else NULL after
 * logging why; the caller returns fmi2Error */
kf_inst* kfrt_enter(fmi2Component c, const char* fn, int mask);
void kfrt_log(kf_inst* m, fmi2Status status, int category, const char* fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
#define kfrt_error(m, ...) kfrt_log((m), fmi2Error, KF_LOG_STATUS_ERROR, __VA_ARGS__)
int kfrt_log_on(const kf_inst* m, int category);
const char* kfrt_state_name(int state);
const char* kfrt_real_name(unsigned vr);
void* kfrt_alloc(kf_inst* m, size_t n, size_t size);
void kfrt_free(kf_inst* m, void* p);

/* lazily recompute derived constants; 0 when the parameters are invalid (logged) */
int kfrt_constants(kf_inst* m, const char* fn);
/* evaluate the caches; 0 (logged) when the constants are invalid or a value is not finite */
int kfrt_eval_dx(kf_inst* m, const char* fn);
int kfrt_eval_y(kf_inst* m, const char* fn);
int kfrt_eval_z(kf_inst* m, const char* fn);
void kfrt_touch(kf_inst* m); /* t, x, p or in changed: the caches are stale */
/* the inputs at time t: in itself, or its polynomials where input derivatives were set */
const double* kfrt_inputs(kf_inst* m, double t);
int kfrt_all_finite(const double* v, int n, int* first_bad);
/* the relative tolerance when the importer sets none: the model's DefaultExperiment tolerance
 * (KF_DEFAULT_TOLERANCE should it be out of (0, 1)) */
double kfrt_default_tolerance(void);
/* after a completed step at m->t: a warning for each margin to a singular attitude that has
 * fallen below kf_margin_low since it was last above 1.5 kf_margin_low */
void kfrt_check_margins(kf_inst* m, const char* fn);
/* start values into the Real array (Instantiate and Reset) */
void kfrt_set_start_values(kf_inst* m);

/* ---- kf_rt_cs.c ---- */
int kfrt_cs_create(kf_inst* m);     /* the SUNContext; 0 on failure (logged) */
void kfrt_cs_destroy(kf_inst* m);   /* all SUNDIALS objects */
void kfrt_cs_forget(kf_inst* m);    /* the CVODE memory, kept SUNContext: made anew on demand */

/* ---- kf_rt_state.c ---- */
uint64_t kfrt_hash(uint64_t h, const void* data, size_t n);
#define KF_HASH_SEED 0xcbf29ce484222325ull

#endif
