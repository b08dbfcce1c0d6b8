/* kf_runtime_info.h -- what the FMU runtime in templates/ offers, as data.
 *
 * The runtime (kf_rt_*.c) and the modelDescription.xml writer (src/emit/) both include this
 * header, so the <LogCategories>, the <ModelExchange>/<CoSimulation> capability flags and the
 * runtime's own variables (solver settings) are written from the same table the runtime obeys.
 * Everything here is a macro or a static inline function: including it costs nothing and
 * defines no symbol.
 */
#ifndef KF_RUNTIME_INFO_H
#define KF_RUNTIME_INFO_H

/* version of the runtime, for log messages and the generationTool attribute */
#define KF_RUNTIME_VERSION "0.1.0"

/* ---- log categories ---------------------------------------------------------------------
 * X(enum, name, description). The order is the bit order of the runtime's category mask.
 * Messages with status fmi2Error or fmi2Fatal always reach the logger; the others only when
 * their category is switched on (fmi2Instantiate's loggingOn switches all of them on or off,
 * except the logStatusWarning/Discard/Error/Fatal ones, which are on from the start;
 * fmi2SetDebugLogging then switches single categories, "logAll" standing for all of them). */
#define KF_LOG_CATEGORIES(X)                                                                   \
  X(KF_LOG_EVENTS, "logEvents", "Log state events (event indicator zero crossings)")        \
  X(KF_LOG_SINGULAR_LINEAR_SYSTEMS, "logSingularLinearSystems",                              \
    "Log singular linear systems (the runtime solves none; kept for importers)")            \
  X(KF_LOG_NONLINEAR_SYSTEMS, "logNonlinearSystems",                                          \
    "Log nonlinear systems (the runtime solves none; kept for importers)")                  \
  X(KF_LOG_DYNAMIC_STATES_SELECTION, "logDynamicStatesSelection",                             \
    "Log dynamic state selection (the states are fixed; kept for importers)")               \
  X(KF_LOG_STATUS_WARNING, "logStatusWarning", "Log messages with status fmi2Warning")       \
  X(KF_LOG_STATUS_DISCARD, "logStatusDiscard", "Log messages with status fmi2Discard")       \
  X(KF_LOG_STATUS_ERROR, "logStatusError", "Log messages with status fmi2Error")             \
  X(KF_LOG_STATUS_FATAL, "logStatusFatal", "Log messages with status fmi2Fatal")             \
  X(KF_LOG_STATUS_PENDING, "logStatusPending", "Log messages with status fmi2Pending")       \
  X(KF_LOG_ALL, "logAll", "Log everything: every call and the solver's restarts")

enum kf_log_category {
#define KF_LOG_ENUM_(e, name, desc) e,
  KF_LOG_CATEGORIES(KF_LOG_ENUM_)
#undef KF_LOG_ENUM_
  KF_NLOG
};

static inline const char* kf_log_category_name(int i) {
  static const char* const names[] = {
#define KF_LOG_NAME_(e, name, desc) name,
      KF_LOG_CATEGORIES(KF_LOG_NAME_)
#undef KF_LOG_NAME_
  };
  return i >= 0 && i < KF_NLOG ? names[i] : 0;
}

static inline const char* kf_log_category_description(int i) {
  static const char* const descs[] = {
#define KF_LOG_DESC_(e, name, desc) desc,
      KF_LOG_CATEGORIES(KF_LOG_DESC_)
#undef KF_LOG_DESC_
  };
  return i >= 0 && i < KF_NLOG ? descs[i] : 0;
}

/* ---- capability flags -----------------------------------------------------------------
 * X(attribute, value) for <ModelExchange> and <CoSimulation>, values as written in the XML.
 * The runtime implements exactly these: fmi2SetRealInputDerivatives of orders 1 and 2
 * (canInterpolateInputs), fmi2GetRealOutputDerivatives of order 1 (maxOutputDerivativeOrder). */
#define KF_ME_CAPABILITIES(X)                       \
  X("needsExecutionTool", "false")                  \
  X("completedIntegratorStepNotNeeded", "true")     \
  X("canBeInstantiatedOnlyOncePerProcess", "false") \
  X("canNotUseMemoryManagementFunctions", "false")  \
  X("canGetAndSetFMUstate", "true")                 \
  X("canSerializeFMUstate", "true")                 \
  X("providesDirectionalDerivative", "true")

#define KF_CS_CAPABILITIES(X)                         \
  X("needsExecutionTool", "false")                    \
  X("canHandleVariableCommunicationStepSize", "true") \
  X("canInterpolateInputs", "true")                   \
  X("maxOutputDerivativeOrder", "1")                  \
  X("canRunAsynchronuously", "false")                 \
  X("canBeInstantiatedOnlyOncePerProcess", "false")   \
  X("canNotUseMemoryManagementFunctions", "false")    \
  X("canGetAndSetFMUstate", "true")                   \
  X("canSerializeFMUstate", "true")                   \
  X("providesDirectionalDerivative", "true")

/* highest input derivative fmi2SetRealInputDerivatives takes */
#define KF_MAX_INPUT_DERIVATIVE_ORDER 2

/* ---- how the model's variables behave in the runtime -----------------------------------
 * causality/variability/initial the modelDescription must give each block of kf_model.h's
 * Real array, so that the runtime's set/get rules match what the importer reads. */
#define KF_STATE_CAUSALITY "local"
#define KF_STATE_VARIABILITY "continuous"
#define KF_STATE_INITIAL "exact" /* settable in Instantiated and Initialization Mode */
#define KF_DERIVATIVE_CAUSALITY "local"
#define KF_DERIVATIVE_VARIABILITY "continuous" /* initial="calculated", never settable */
#define KF_PARAMETER_CAUSALITY "parameter"
#define KF_PARAMETER_VARIABILITY "tunable" /* also settable in Event Mode / between steps */
#define KF_INPUT_CAUSALITY "input"
#define KF_INPUT_VARIABILITY "continuous"
#define KF_OUTPUT_CAUSALITY "output"
#define KF_OUTPUT_VARIABILITY "continuous" /* initial="calculated" */

/* ---- the runtime's own variables (value references from kf_model.h) --------------------- */
/* Real KF_VR_MAX_STEP: CVODE's largest internal step in s, 0 = no limit */
#define KF_MAX_STEP_NAME "solver.maxStep"
#define KF_MAX_STEP_START 0.0
#define KF_MAX_STEP_START_STR "0"
#define KF_MAX_STEP_CAUSALITY "parameter"
#define KF_MAX_STEP_VARIABILITY "tunable"
#define KF_MAX_STEP_UNIT "s"
/* a positive value below this is refused (fmi2SetReal, fmi2SetFMUstate): a step under 1e-9 s
 * falls below the resolution of the time after 10^6 s (2.2e-16 x 10^6 s) and asks fmi2DoStep for
 * more internal steps than it may take (KF_MAX_STEPS_CEILING, kf_rt_cs.c) */
#define KF_MAX_STEP_MIN 1e-9
#define KF_MAX_STEP_DESCRIPTION \
  "Co-Simulation: largest internal step of the solver (0 = no limit); with solver.method 5 " \
  "(RK4) the fixed step"
/* Integer KF_IVR_SOLVER: how fmi2DoStep integrates.
 * 0 = CVODE BDF with Newton and the dense Jacobian (stiff), 1 = CVODE Adams-Moulton with
 * fixed-point iteration (non-stiff), 2 = automatic (the default): CVODE BDF for steps whose
 * inputs hold still, ARKODE's one-step Runge-Kutta (explicit; implicit DIRK once the explicit one
 * proved too slow for the model) for steps that start with new inputs, 3 = ARKODE explicit
 * Runge-Kutta for every step, 4 = ARKODE implicit (DIRK, Newton, dense Jacobian) for every step,
 * 5 = classical Runge-Kutta of order 4 with a fixed step: solver.maxStep when positive (the
 * communication step cut into equal steps no longer than it), else the communication step */
#define KF_SOLVER_NAME "solver.method"
#define KF_SOLVER_BDF 0
#define KF_SOLVER_ADAMS 1
#define KF_SOLVER_AUTO 2
#define KF_SOLVER_ERK 3
#define KF_SOLVER_DIRK 4
#define KF_SOLVER_RK4 5
#define KF_SOLVER_START KF_SOLVER_AUTO
#define KF_SOLVER_START_STR "2"
#define KF_SOLVER_MIN_STR "0"
#define KF_SOLVER_MAX_STR "5"
#define KF_SOLVER_CAUSALITY "parameter"
#define KF_SOLVER_VARIABILITY "fixed"
#define KF_SOLVER_DESCRIPTION                                                                 \
  "Co-Simulation: 0 = CVODE BDF (stiff), 1 = CVODE Adams (non-stiff), 2 = automatic: BDF "   \
  "while the inputs hold, ARKODE Runge-Kutta for steps with new inputs, 3 = ARKODE explicit " \
  "Runge-Kutta, 4 = ARKODE implicit Runge-Kutta (DIRK), 5 = classical RK4 with a fixed step "   \
  "(solver.maxStep, or the communication step when it is 0)"

/* relative tolerance when fmi2SetupExperiment defines none and the model's own
 * DefaultExperiment tolerance (kf_default_tolerance) is not in (0, 1); absolute tolerance of
 * state i is rtol * |nominal_i| (1 where the nominal is 0) */
#define KF_DEFAULT_TOLERANCE 1e-6
#define KF_DEFAULT_TOLERANCE_STR "1e-6"

#endif
