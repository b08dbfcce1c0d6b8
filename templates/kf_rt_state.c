/* kf_rt_state.c -- fmi2GetFMUstate and friends.
 *
 * An FMU state is kept in its serialized form from the start, so saving, copying out,
 * reading back and restoring all go through one format and one validation:
 *
 *   offset  size  field
 *        0     8  magic "KFMUST\r\n"
 *        8     4  format version (KF_STATE_VERSION)
 *       12     4  header size (64)
 *       16     8  total size in bytes, trailer included
 *       24     8  FNV-1a hash of the model's GUID
 *       32    24  nx, np, ni, ny, nz, nc (int32)
 *       56     4  fmi2Type of the instance that saved it
 *       60     4  runtime flags: 1 = new inputs set since the last step, 2 = the explicit
 *                 Runge-Kutta method was found too slow for the model (solver auto); bits
 *                 2-3 the explicit method's order raise (its measuring window and trial are
 *                 forgotten by the saving and the restoring run alike);
 *                 128 = the forced Adams method was found stiff and BDF took over,
 *                 256 = the forced explicit method's stiffness warning was given
 *       64    24  state machine state, solver, toleranceDefined, stopTimeDefined,
 *                 a-step-was-made, status of the last step (int32)
 *       88    40  t, rtol, startTime, stopTime, lastSuccessfulTime (double)
 *      128  8(n)  the Real array, n = kf_nreal + 1 (KF_VR_MAX_STEP included)
 *      end-8   8  FNV-1a hash of every byte before it
 *
 * Numbers are in the host's byte order: a serialized state moves between processes and
 * instances of the same FMU on the same platform, as FMI 2.0 intends. Derived constants and
 * caches are not saved; they are recomputed. CVODE's history is not saved either: restoring
 * restarts CVODE, and saving restarts it too, so the run that saved and the run that
 * restored continue from the same start, bit for bit (the Runge-Kutta solver's carried step
 * size is forgotten on both sides alike). */
#include <math.h>
#include <string.h>

#include "kf_rt.h"

const char* kfrt_real_name(unsigned vr); /* kf_rt_common.c */

#define KF_STATE_MAGIC "KFMUST\r\n"
#define KF_STATE_VERSION 1u
#define KF_STATE_HEADER 64u
#define KF_STATE_FIXED 128u
#define KF_FMUSTATE_MAGIC 0x6b66666d75737431ull /* "kffmust1" */

typedef struct {
  uint64_t magic;
  size_t size;
  unsigned char data[];
} kf_fmustate;

uint64_t kfrt_hash(uint64_t h, const void* data, size_t n) {
  const unsigned char* b = (const unsigned char*)data;
  for (size_t i = 0; i < n; i++) {
    h ^= b[i];
    h *= 0x100000001b3ull;
  }
  return h;
}

static size_t blob_size(void) {
  return KF_STATE_FIXED + 8u * ((size_t)kf_nreal + 1u) + 8u;
}

static uint64_t guid_hash(void) { return kfrt_hash(KF_HASH_SEED, kf_guid, strlen(kf_guid)); }

static void put32(unsigned char* b, size_t off, int32_t v) { memcpy(b + off, &v, 4); }
static void putu32(unsigned char* b, size_t off, uint32_t v) { memcpy(b + off, &v, 4); }
static void put64(unsigned char* b, size_t off, uint64_t v) { memcpy(b + off, &v, 8); }
static void putd(unsigned char* b, size_t off, double v) { memcpy(b + off, &v, 8); }
static int32_t get32(const unsigned char* b, size_t off) {
  int32_t v;
  memcpy(&v, b + off, 4);
  return v;
}
static uint32_t getu32(const unsigned char* b, size_t off) {
  uint32_t v;
  memcpy(&v, b + off, 4);
  return v;
}
static uint64_t get64(const unsigned char* b, size_t off) {
  uint64_t v;
  memcpy(&v, b + off, 8);
  return v;
}
static double getd(const unsigned char* b, size_t off) {
  double v;
  memcpy(&v, b + off, 8);
  return v;
}

static void write_blob(const kf_inst* m, unsigned char* b) {
  const size_t n = blob_size();
  memset(b, 0, n);
  memcpy(b, KF_STATE_MAGIC, 8);
  putu32(b, 8, KF_STATE_VERSION);
  putu32(b, 12, KF_STATE_HEADER);
  put64(b, 16, (uint64_t)n);
  put64(b, 24, guid_hash());
  put32(b, 32, kf_nx);
  put32(b, 36, kf_np);
  put32(b, 40, kf_ni);
  put32(b, 44, kf_ny);
  put32(b, 48, kf_nz);
  put32(b, 52, kf_nc);
  put32(b, 56, (int32_t)m->type);
  put32(b, 60, (m->new_inputs ? 1 : 0) | (m->ark_stiff ? 2 : 0) | ((m->erk_raised & 3) << 2) |
                   (m->adams_stiff ? 128 : 0) | (m->erk_warned ? 256 : 0));
  put32(b, 64, m->state);
  put32(b, 68, m->solver);
  put32(b, 72, m->tol_defined);
  put32(b, 76, m->stop_defined);
  put32(b, 80, m->have_step);
  put32(b, 84, (int32_t)m->last_step_status);
  putd(b, 88, m->t);
  putd(b, 96, m->rtol);
  putd(b, 104, m->start_time);
  putd(b, 112, m->stop_time);
  putd(b, 120, m->last_ok_time);
  memcpy(b + KF_STATE_FIXED, m->r, 8u * ((size_t)kf_nreal + 1u));
  put64(b, n - 8, kfrt_hash(KF_HASH_SEED, b, n - 8));
}

/* the values a checksum cannot vouch for: each what fmi2SetupExperiment and fmi2SetReal would
 * accept; 0 after logging the first that is not */
static int check_values(kf_inst* m, const char* fn, const unsigned char* b) {
  static const char* const names[] = {"time", "tolerance", "startTime", "stopTime",
                                      "lastSuccessfulTime"};
  const int tol_def = get32(b, 72), stop_def = get32(b, 76), have_step = get32(b, 80);
  const int32_t last = get32(b, 84);
  if ((tol_def != 0 && tol_def != 1) || (stop_def != 0 && stop_def != 1) ||
      (have_step != 0 && have_step != 1) || last < (int32_t)fmi2OK || last > (int32_t)fmi2Pending) {
    kfrt_error(m, "%s: FMU state holds an invalid flag or status", fn);
    return 0;
  }
  for (int k = 0; k < 5; k++) {
    const double v = getd(b, 88 + 8u * (size_t)k);
    if (k == 3 && !stop_def) continue;
    if (!isfinite(v) || (k == 1 && !(v > 0.0))) {
      kfrt_error(m, "%s: FMU state holds %s = %g, not a %s", fn, names[k], v,
                 k == 1 ? "positive number" : "finite time");
      return 0;
    }
  }
  if (stop_def && getd(b, 112) < getd(b, 104)) {
    kfrt_error(m, "%s: FMU state holds stopTime %g before startTime %g", fn, getd(b, 112),
               getd(b, 104));
    return 0;
  }
  /* states, parameters and inputs (the derivatives and outputs are computed again) */
  for (int v = 0; v < kf_vr_y; v++) {
    if (v >= kf_vr_dx && v < kf_vr_p) continue;
    const double x = getd(b, KF_STATE_FIXED + 8u * (size_t)v);
    if (!isfinite(x)) {
      kfrt_error(m, "%s: FMU state holds %s = %g, not a finite number", fn, kfrt_real_name((unsigned)v), x);
      return 0;
    }
  }
  const double hmax = getd(b, KF_STATE_FIXED + 8u * (size_t)KF_VR_MAX_STEP);
  if (!isfinite(hmax) || hmax < 0.0 || (hmax > 0.0 && hmax < KF_MAX_STEP_MIN)) {
    kfrt_error(m, "%s: FMU state holds %s = %g, not 0 or a step of at least %g s", fn,
               KF_MAX_STEP_NAME, hmax, KF_MAX_STEP_MIN);
    return 0;
  }
  return 1;
}

/* a serialized state this instance can restore; 0 after logging what is wrong */
static int check_blob(kf_inst* m, const char* fn, const unsigned char* b, size_t size) {
  const size_t n = blob_size();
  if (size < KF_STATE_FIXED + 8u || memcmp(b, KF_STATE_MAGIC, 8) != 0) {
    kfrt_error(m, "%s: not a kanefmu FMU state (%zu bytes, no magic)", fn, size);
    return 0;
  }
  if (getu32(b, 8) != KF_STATE_VERSION || getu32(b, 12) != KF_STATE_HEADER) {
    kfrt_error(m, "%s: FMU state format %u, this runtime reads format %u", fn, getu32(b, 8),
               KF_STATE_VERSION);
    return 0;
  }
  if (get64(b, 16) != (uint64_t)size || size != n) {
    kfrt_error(m, "%s: FMU state is %zu bytes, its header says %llu, this model needs %zu", fn,
               size, (unsigned long long)get64(b, 16), n);
    return 0;
  }
  if (get64(b, 24) != guid_hash() || get32(b, 32) != kf_nx || get32(b, 36) != kf_np ||
      get32(b, 40) != kf_ni || get32(b, 44) != kf_ny || get32(b, 48) != kf_nz ||
      get32(b, 52) != kf_nc) {
    kfrt_error(m, "%s: FMU state belongs to another model (GUID or sizes differ)", fn);
    return 0;
  }
  if (get64(b, n - 8) != kfrt_hash(KF_HASH_SEED, b, n - 8)) {
    kfrt_error(m, "%s: FMU state is corrupt (checksum mismatch)", fn);
    return 0;
  }
  int32_t type = get32(b, 56), st = get32(b, 64), solver = get32(b, 68);
  const int me_states = KF_INSTANTIATED | KF_INIT_MODE | KF_EVENT_MODE | KF_CT_MODE |
                        KF_TERMINATED | KF_ERROR;
  const int cs_states = KF_INSTANTIATED | KF_INIT_MODE | KF_STEP_COMPLETE | KF_STEP_FAILED |
                        KF_STEP_CANCELED | KF_TERMINATED | KF_ERROR;
  if (type != (int32_t)m->type) {
    kfrt_error(m, "%s: FMU state was saved by a %s instance", fn,
               type == fmi2CoSimulation ? "Co-Simulation" : "Model Exchange");
    return 0;
  }
  int allowed = m->type == fmi2ModelExchange ? me_states : cs_states;
  /* exactly one known bit */
  if (st <= 0 || (st & (st - 1)) != 0 || !(st & allowed) ||
      (solver < KF_SOLVER_BDF || solver > KF_SOLVER_RK4)) {
    kfrt_error(m, "%s: FMU state holds an invalid state machine state or solver", fn);
    return 0;
  }
  return check_values(m, fn, b);
}

static void read_blob(kf_inst* m, const unsigned char* b) {
  m->state = get32(b, 64);
  m->solver = get32(b, 68);
  m->tol_defined = get32(b, 72);
  m->stop_defined = get32(b, 76);
  m->have_step = get32(b, 80);
  m->last_step_status = (fmi2Status)get32(b, 84);
  m->t = getd(b, 88);
  m->rtol = getd(b, 96);
  m->start_time = getd(b, 104);
  m->stop_time = getd(b, 112);
  m->last_ok_time = getd(b, 120);
  m->new_inputs = (get32(b, 60) & 1) != 0;
  m->ark_stiff = (get32(b, 60) & 2) != 0;
  m->erk_raised = (get32(b, 60) >> 2) & 3;
  kfrt_erk_window_forget(m);
  m->adams_stiff = (get32(b, 60) & 128) != 0;
  m->erk_warned = (get32(b, 60) & 256) != 0;
  m->ark_h = 0.0;
  /* input derivatives are not part of a state: the importer sets them again */
  for (int i = 0; i < kf_ni; i++) m->in_d1[i] = m->in_d2[i] = m->in_t0[i] = 0.0;
  m->in_poly = 0;
  memcpy(m->r, b + KF_STATE_FIXED, 8u * ((size_t)kf_nreal + 1u));
  m->c_dirty = 1;
  kfrt_touch(m);
  m->cv_reinit = 1;
  m->cv_inputs_only = 0;
  m->cv_maxstep_dirty = 1;
}

static kf_fmustate* handle(kf_inst* m, const char* fn, fmi2FMUstate s) {
  kf_fmustate* h = (kf_fmustate*)s;
  if (!h) {
    kfrt_error(m, "%s: FMUstate is NULL", fn);
    return NULL;
  }
  if (h->magic != KF_FMUSTATE_MAGIC) {
    kfrt_error(m, "%s: FMUstate is not an FMU state of this FMU (freed?)", fn);
    return NULL;
  }
  return h;
}

/* *out reused when it is a state of the right size, else replaced */
static kf_fmustate* make_state(kf_inst* m, const char* fn, fmi2FMUstate* out) {
  const size_t n = blob_size();
  kf_fmustate* h = (kf_fmustate*)*out;
  if (h) {
    if (!handle(m, fn, h)) return NULL;
    if (h->size == n) return h;
    h->magic = 0;
    kfrt_free(m, h);
    *out = NULL;
  }
  h = (kf_fmustate*)kfrt_alloc(m, 1, sizeof(kf_fmustate) + n);
  if (!h) return NULL;
  h->magic = KF_FMUSTATE_MAGIC;
  h->size = n;
  *out = h;
  return h;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
  static const char fn[] = "fmi2GetFMUstate";
  kf_inst* m = kfrt_enter(c, fn, KF_LIVE_STATES);
  if (!m) return fmi2Error;
  if (!FMUstate) {
    kfrt_error(m, "%s: FMUstate is NULL", fn);
    return fmi2Error;
  }
  kf_fmustate* h = make_state(m, fn, FMUstate);
  if (!h) return fmi2Error;
  write_blob(m, h->data);
  /* the saving run restarts CVODE here as a restoring run will */
  m->cv_reinit = 1;
  m->cv_inputs_only = 0;
  m->ark_h = 0.0;
  kfrt_erk_window_forget(m);
  return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
  static const char fn[] = "fmi2SetFMUstate";
  kf_inst* m = kfrt_enter(c, fn, KF_LIVE_STATES);
  if (!m) return fmi2Error;
  kf_fmustate* h = handle(m, fn, FMUstate);
  if (!h || !check_blob(m, fn, h->data, h->size)) return fmi2Error;
  read_blob(m, h->data);
  return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
  static const char fn[] = "fmi2FreeFMUstate";
  kf_inst* m = kfrt_enter(c, fn, KF_LIVE_STATES);
  if (!m) return fmi2Error;
  if (!FMUstate) {
    kfrt_error(m, "%s: FMUstate is NULL", fn);
    return fmi2Error;
  }
  if (!*FMUstate) return fmi2OK;
  kf_fmustate* h = handle(m, fn, *FMUstate);
  if (!h) return fmi2Error;
  h->magic = 0;
  kfrt_free(m, h);
  *FMUstate = NULL;
  return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t* size) {
  static const char fn[] = "fmi2SerializedFMUstateSize";
  kf_inst* m = kfrt_enter(c, fn, KF_LIVE_STATES);
  if (!m) return fmi2Error;
  kf_fmustate* h = handle(m, fn, FMUstate);
  if (!h) return fmi2Error;
  if (!size) {
    kfrt_error(m, "%s: size is NULL", fn);
    return fmi2Error;
  }
  *size = h->size;
  return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size) {
  static const char fn[] = "fmi2SerializeFMUstate";
  kf_inst* m = kfrt_enter(c, fn, KF_LIVE_STATES);
  if (!m) return fmi2Error;
  kf_fmustate* h = handle(m, fn, FMUstate);
  if (!h) return fmi2Error;
  if (!serializedState) {
    kfrt_error(m, "%s: serializedState is NULL", fn);
    return fmi2Error;
  }
  if (size < h->size) {
    kfrt_error(m, "%s: size %zu is less than the state's %zu bytes", fn, size, h->size);
    return fmi2Error;
  }
  memcpy(serializedState, h->data, h->size);
  return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate* FMUstate) {
  static const char fn[] = "fmi2DeSerializeFMUstate";
  kf_inst* m = kfrt_enter(c, fn, KF_LIVE_STATES);
  if (!m) return fmi2Error;
  if (!serializedState || !FMUstate) {
    kfrt_error(m, "%s: serializedState or FMUstate is NULL", fn);
    return fmi2Error;
  }
  if (!check_blob(m, fn, (const unsigned char*)serializedState, size)) return fmi2Error;
  kf_fmustate* h = make_state(m, fn, FMUstate);
  if (!h) return fmi2Error;
  memcpy(h->data, serializedState, size);
  return fmi2OK;
}
