/* kf_model.h -- the contract between generated model code and the FMU runtime.
 *
 * kanefmu emits one C file per model (model.c) that defines everything declared here; the runtime
 * in templates/ (fmi2 entry points, CVODE stepping, state machine) uses nothing else of the model.
 * The same declarations let the runtime be built and tested against a hand-written model.
 *
 * Real variables live in one array whose index is the fmi2 value reference:
 *
 *   [ states x (nx) | derivatives dx (nx) | parameters p (np) | inputs in (ni) | outputs y (ny) ]
 *
 * with x = (q_1..q_nq, u_1..u_n): nq = n unless a joint has Euler parameters (four coordinates
 * for its three speeds). kf_vr_* below give the offsets. The runtime adds its own
 * settings after the model's reals (KF_VR_MAX_STEP) and as Integer value references (KF_IVR_*).
 * kf_x_nominal are the states' nominals as modelDescription.xml gives them (absolute tolerance
 * = rtol times the nominal); kf_default_tolerance is the DefaultExperiment tolerance.
 * Constants c are parameter-only subexpressions, recomputed by kf_constants whenever a parameter
 * changes, so the per-step functions never repeat them.
 */
#ifndef KF_MODEL_H
#define KF_MODEL_H

#ifdef __cplusplus
extern "C" {
#endif

/* sizes */
extern const int kf_nx; /* continuous states (q and u) */
extern const int kf_np; /* real parameters */
extern const int kf_ni; /* real inputs */
extern const int kf_ny; /* real outputs */
extern const int kf_nc; /* derived constants */
extern const int kf_nz; /* event indicators (one per condition of a piecewise if) */

/* identity: the guid written into modelDescription.xml, checked by fmi2Instantiate */
extern const char kf_guid[];
extern const char kf_model_name[];

/* start values and nominals, by position within their block */
extern const double kf_x_start[];   /* nx */
extern const double kf_x_nominal[]; /* nx */
extern const double kf_p_start[];   /* np */
extern const double kf_in_start[];  /* ni */
/* the model's DefaultExperiment tolerance: CVODE's relative tolerance when the importer sets none */
extern const double kf_default_tolerance;
/* names, for log messages: the same names modelDescription.xml gives, by value reference */
extern const char* const kf_real_names[]; /* 2*nx + np + ni + ny */

/* derived constants from parameters; returns 0, or nonzero when the parameters are invalid
 * (the runtime then logs and refuses them) */
int kf_constants(const double* p, double* c);

/* the model's equations: straight-line code, no allocation, no side effects */
void kf_derivatives(double t, const double* x, const double* p, const double* c, const double* in,
                    double* dx /* nx */);
void kf_outputs(double t, const double* x, const double* p, const double* c, const double* in,
                double* y /* ny */);
void kf_event_indicators(double t, const double* x, const double* p, const double* c,
                         const double* in, double* z /* nz */);

/* checks of the state after each completed step (fmi2DoStep, fmi2CompletedIntegratorStep):
 * kf_project moves x back where it has drifted from the states' manifold by more than tol (e.g.
 * Euler parameters to unit norm) and returns 1 when it changed x (an integrator restarts then);
 * kf_margins gives kf_nm margins in [0, 1] to attitudes where the coordinates are singular: while
 * margin i is below kf_margin_low the runtime has logged kf_margin_what[i], once per entry */
extern const int kf_nm;
extern const double kf_margin_low;
extern const char* const kf_margin_what[]; /* nm */
int kf_project(double* x, double tol);
void kf_margins(const double* x, double* margin /* nm */);

/* Jacobians of the derivatives and of the outputs with respect to the states and the inputs,
 * dense, column-major (entry (i, j) at [i + rows*j]) */
void kf_jac_derivatives(double t, const double* x, const double* p, const double* c,
                        const double* in, double* dfdx /* nx*nx */, double* dfdin /* nx*ni */);
void kf_jac_outputs(double t, const double* x, const double* p, const double* c, const double* in,
                    double* dydx /* ny*nx */, double* dydin /* ny*ni */);

/* value-reference layout of the Real block */
#define kf_vr_x 0
#define kf_vr_dx (kf_nx)
#define kf_vr_p (2 * kf_nx)
#define kf_vr_in (2 * kf_nx + kf_np)
#define kf_vr_y (2 * kf_nx + kf_np + kf_ni)
#define kf_nreal (2 * kf_nx + kf_np + kf_ni + kf_ny)

/* runtime settings, exposed as parameters in modelDescription.xml */
#define KF_VR_MAX_STEP (kf_nreal) /* Real: CVODE maximum internal step, 0 = no limit */
#define KF_IVR_SOLVER 0           /* Integer: 0 = BDF with Newton (default), 1 = Adams */

#ifdef __cplusplus
}
#endif
#endif
