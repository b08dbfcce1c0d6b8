/* fmu_pack: packages a hand-written kf_model.h model (tests/runtime/model_*.c, linked into
 * this program) as an FMU, the way kanefmu packages a generated one: the variable table from
 * the model's own sizes, names and start values, modelDescription.xml, documentation, then
 * fmu_build with the model's source text.
 *
 *   fmu_pack_<model> MODEL.c OUT.fmu
 *
 * Dependencies come from the model's Jacobians, sampled at a few points around the start
 * values (an entry that is nonzero at any of them is a dependency); every derivative and
 * output is taken to depend on every parameter, which is safe for an importer.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "emit/docs.h"
#include "emit/modeldesc.h"
#include "emit/vartable.h"
#include "fmu/build.h"
#include "fmu/zip.h"
#include "kf_model.h"

#ifndef KANEFMU_VERSION
#define KANEFMU_VERSION "test"
#endif

static int fail(base_diags* d, const char* what) {
  base_diags_print(d, stderr);
  fprintf(stderr, "fmu_pack: %s failed\n", what);
  return 1;
}

int main(int argc, char** argv) {
  if (argc != 3) {
    fprintf(stderr, "usage: %s MODEL.c OUT.fmu\n", argv[0]);
    return 2;
  }
  base_diags d = {0};
  char* code = fmu_read_file(&d, argv[1], NULL);
  if (!code) return fail(&d, "reading the model");

  base_arena a;
  base_arena_init(&a);
  emit_vartable t;
  emit_vartable_init(&t, &a, kf_model_name, NULL, KANEFMU_VERSION);
  t.description = "hand-written test model of the FMU runtime";
  t.n_event_indicators = kf_nz;
  t.has_experiment = 1;
  t.start_time = 0.0;
  t.stop_time = 5.0;
  const int nx = kf_nx, np = kf_np, ni = kf_ni, ny = kf_ny;
  for (int i = 0; i < nx; i++)
    emit_vartable_add_state(&t, kf_real_names[i], NULL, NULL, kf_x_start[i]);
  emit_vartable_add_derivatives(&t);
  for (int i = 0; i < np; i++)
    emit_vartable_add_parameter(&t, kf_real_names[kf_vr_p + i], NULL, NULL, kf_p_start[i]);
  for (int i = 0; i < ni; i++)
    emit_vartable_add_input(&t, kf_real_names[kf_vr_in + i], NULL, NULL, kf_in_start[i]);
  for (int i = 0; i < ny; i++) emit_vartable_add_output(&t, kf_real_names[kf_vr_y + i], NULL, NULL);
  emit_vartable_add_runtime_settings(&t);
  /* the table and the model must name every Real alike */
  for (int vr = 0; vr < kf_nreal; vr++) {
    int i = emit_vartable_find(&t, kf_real_names[vr]);
    if (i < 0 || t.vars[i].vr != (unsigned)vr || t.vars[i].type != EMIT_REAL) {
      fprintf(stderr, "fmu_pack: '%s' (value reference %d) is not where the table puts it\n",
              kf_real_names[vr], vr);
      return 1;
    }
  }

  /* structural dependencies from the Jacobians at perturbed start values */
  double* x = calloc((size_t)nx + 1, sizeof *x);
  double* in = calloc((size_t)ni + 1, sizeof *in);
  double* c = calloc((size_t)kf_nc + 1, sizeof *c);
  double* fx = calloc((size_t)(nx * nx) + 1, sizeof *fx);
  double* fin = calloc((size_t)(nx * ni) + 1, sizeof *fin);
  double* yx = calloc((size_t)(ny * nx) + 1, sizeof *yx);
  double* yin = calloc((size_t)(ny * ni) + 1, sizeof *yin);
  int* dep = calloc((size_t)((nx + ny) * (nx + ni)) + 1, sizeof *dep);
  if (kf_constants(kf_p_start, c) != 0) {
    fprintf(stderr, "fmu_pack: the model rejects its own start parameters\n");
    return 1;
  }
  for (int sample = 0; sample < 4; sample++) {
    for (int j = 0; j < nx; j++) x[j] = kf_x_start[j] + 0.1 * (sample + 1) * (j % 2 ? -1 : 1);
    for (int j = 0; j < ni; j++) in[j] = kf_in_start[j] + 0.3 * sample;
    kf_jac_derivatives(0.0, x, kf_p_start, c, in, fx, fin);
    kf_jac_outputs(0.0, x, kf_p_start, c, in, yx, yin);
    for (int r = 0; r < nx; r++) {
      for (int j = 0; j < nx; j++) dep[r * (nx + ni) + j] |= fx[r + nx * j] != 0.0;
      for (int j = 0; j < ni; j++) dep[r * (nx + ni) + nx + j] |= fin[r + nx * j] != 0.0;
    }
    for (int r = 0; r < ny; r++) {
      for (int j = 0; j < nx; j++) dep[(nx + r) * (nx + ni) + j] |= yx[r + ny * j] != 0.0;
      for (int j = 0; j < ni; j++) dep[(nx + r) * (nx + ni) + nx + j] |= yin[r + ny * j] != 0.0;
    }
  }
  int* list = calloc((size_t)(nx + ni + np) + 1, sizeof *list);
  for (int r = 0; r < nx + ny; r++) {
    int n = 0;
    for (int j = 0; j < nx + ni; j++)
      if (dep[r * (nx + ni) + j]) list[n++] = j < nx ? j : kf_vr_in + (j - nx);
    for (int j = 0; j < np; j++) list[n++] = kf_vr_p + j;
    /* table index == value reference for the model's Reals */
    emit_vartable_set_deps(&t, r < nx ? kf_vr_dx + r : kf_vr_y + (r - nx), n, list);
  }
  free(x), free(in), free(c), free(fx), free(fin), free(yx), free(yin), free(dep), free(list);

  base_buf md = {0}, doc = {0};
  if (emit_modeldesc_write(&md, &d, &t, kf_guid, NULL) != BASE_OK)
    return fail(&d, "modelDescription.xml");
  base_buf eq = {0};
  base_buf_printf(&eq, "hand-written model: see sources/model.c (%s)\n", argv[1]);
  emit_docs_write(&doc, &t, eq.data);

  fmu_input fi;
  memset(&fi, 0, sizeof fi);
  fi.model_identifier = t.model_identifier;
  fi.model_c = code;
  fi.model_description = md.data;
  fi.documentation = doc.data;
  /* a test tool, not installed: the runtime of the tree it is compiled from, found from this
   * file's own path (tests/fmu/fmu_pack.c -> templates/), unless $KANEFMU_TEMPLATES names one */
  base_buf tdir = {0};
  const char* slash = strrchr(__FILE__, '/');
  if (slash) base_buf_printf(&tdir, "%.*s/../../templates", (int)(slash - __FILE__), __FILE__);
  const char* env = getenv("KANEFMU_TEMPLATES");
  fi.templates_dir = env && *env ? env : tdir.data;
  if (fmu_build(argv[2], &d, &fi) != BASE_OK) return fail(&d, "fmu_build");
  base_buf_free(&md);
  base_buf_free(&doc);
  base_buf_free(&eq);
  base_buf_free(&tdir);
  free(code);
  base_arena_free(&a);
  base_diags_free(&d);
  return 0;
}
