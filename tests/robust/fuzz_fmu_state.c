/* fuzz_fmu_state.c -- libFuzzer target of fmi2DeSerializeFMUstate (templates/kf_rt_state.c),
 * linked with the runtime and tests/runtime/model_pendulum.c.
 *
 * Each input is tried as it is and once more with its checksum made valid (its last 8 bytes
 * replaced), so the fuzzer also reaches the checks of the values behind the envelope. Whatever
 * is accepted is restored and stepped: the instance must then return a valid status and finite
 * states, or refuse with fmi2Error/fmi2Discard; it must never crash or report NaN as a result.
 *
 *   build-asan/tests/robust/fuzz_fmu_state OUT/ tests/robust/seeds/state */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "kf_model.h"

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

static void quiet(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                  fmi2String category, fmi2String message, ...) {
  (void)env, (void)instance, (void)status, (void)category, (void)message;
}

static uint64_t fnv(const uint8_t* b, size_t n) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (size_t i = 0; i < n; i++) {
    h ^= b[i];
    h *= 0x100000001b3ull;
  }
  return h;
}

static fmi2Component inst;

static fmi2Component instance(void) {
  static fmi2CallbackFunctions cb = {quiet, calloc, free, NULL, NULL};
  if (inst) return inst;
  inst = fmi2Instantiate("fuzz", fmi2CoSimulation, kf_guid, "", &cb, fmi2False, fmi2False);
  if (!inst || fmi2SetupExperiment(inst, fmi2True, 1e-6, 0.0, fmi2False, 0.0) != fmi2OK ||
      fmi2EnterInitializationMode(inst) != fmi2OK || fmi2ExitInitializationMode(inst) != fmi2OK)
    abort();
  return inst;
}

static void try_state(const uint8_t* b, size_t n) {
  fmi2Component c = instance();
  fmi2FMUstate s = NULL;
  if (fmi2DeSerializeFMUstate(c, (const fmi2Byte*)b, n, &s) != fmi2OK || n < 96) {
    if (s) abort(); /* a refused state leaves nothing behind */
    return;
  }
  if (fmi2SetFMUstate(c, s) != fmi2OK) abort(); /* what deserializes, restores */
  double t; /* the state's time (offset 88 of the format in kf_rt_state.c) */
  memcpy(&t, b + 88, 8);
  fmi2ValueReference vr[2] = {0, 1};
  double x[2];
  fmi2Status ds = fmi2DoStep(c, t, 1e-3, fmi2True);
  if (ds == fmi2OK && (fmi2GetReal(c, vr, 2, x) != fmi2OK || !isfinite(x[0]) || !isfinite(x[1])))
    abort();
  if (fmi2FreeFMUstate(c, &s) != fmi2OK || s) abort();
  /* an instance left in an error state is started afresh */
  fmi2Status any;
  if (fmi2GetStatus(c, fmi2DoStepStatus, &any) == fmi2Error || ds >= fmi2Error) {
    fmi2FreeInstance(c);
    inst = NULL;
  }
}

/* KF_FUZZ_WRITE_SEEDS=DIR: writes valid states (after 0, 10 and 100 steps) as the seed corpus
 * and exits */
int LLVMFuzzerInitialize(int* argc, char*** argv);
int LLVMFuzzerInitialize(int* argc, char*** argv) {
  (void)argc, (void)argv;
  const char* dir = getenv("KF_FUZZ_WRITE_SEEDS");
  if (!dir) return 0;
  fmi2Component c = instance();
  int steps[3] = {0, 10, 100}, done = 0;
  for (int k = 0; k < 3; k++) {
    for (; done < steps[k]; done++)
      if (fmi2DoStep(c, done * 1e-3, 1e-3, fmi2True) != fmi2OK) abort();
    fmi2FMUstate s = NULL;
    size_t n = 0;
    if (fmi2GetFMUstate(c, &s) != fmi2OK || fmi2SerializedFMUstateSize(c, s, &n) != fmi2OK) abort();
    fmi2Byte* b = malloc(n);
    if (!b || fmi2SerializeFMUstate(c, s, b, n) != fmi2OK) abort();
    char path[4096];
    snprintf(path, sizeof path, "%s/pendulum_cs_%03d.state", dir, steps[k]);
    FILE* f = fopen(path, "wb");
    if (!f || fwrite(b, 1, n, f) != n || fclose(f) != 0) abort();
    free(b);
    fmi2FreeFMUstate(c, &s);
  }
  exit(0);
}

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try_state(data, size);
  if (size >= 16) {
    uint8_t* b = malloc(size);
    if (!b) return 0;
    memcpy(b, data, size);
    uint64_t h = fnv(b, size - 8);
    memcpy(b + size - 8, &h, 8);
    try_state(b, size);
    free(b);
  }
  return 0;
}
