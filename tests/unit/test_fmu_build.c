#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <dlfcn.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <minizip/unzip.h>

#include "check.h"
#include "fmu/build.h"
#include "fmu/zip.h"

/* a complete kf_model.h model: x' = -k x, y = 2 x */
static const char* model_c =
    "#include \"kf_model.h\"\n"
    "#include \"model.h\"\n"
    "const int kf_nx = 1, kf_np = 1, kf_ni = 0, kf_ny = 1, kf_nc = 0, kf_nz = 0;\n"
    "const char kf_guid[] = \"{00000000-0000-0000-0000-000000000001}\";\n"
    "const char kf_model_name[] = \"decay\";\n"
    "const double kf_x_start[] = {1.0};\n"
    "const double kf_x_nominal[] = {1.0};\n"
    "const double kf_default_tolerance = 1e-6;\n"
    "const double kf_p_start[] = {DECAY_K};\n"
    "const double kf_in_start[] = {0.0};\n"
    "const char* const kf_real_names[] = {\"x\", \"der(x)\", \"k\", \"y\"};\n"
    "int kf_constants(const double* p, double* c) { (void)p; (void)c; return 0; }\n"
    "void kf_derivatives(double t, const double* x, const double* p, const double* c,\n"
    "                    const double* in, double* dx) {\n"
    "  (void)t; (void)c; (void)in; dx[0] = -p[0] * x[0]; }\n"
    "void kf_outputs(double t, const double* x, const double* p, const double* c,\n"
    "                const double* in, double* y) {\n"
    "  (void)t; (void)p; (void)c; (void)in; y[0] = 2.0 * x[0]; }\n"
    "void kf_event_indicators(double t, const double* x, const double* p, const double* c,\n"
    "                         const double* in, double* z) {\n"
    "  (void)t; (void)x; (void)p; (void)c; (void)in; (void)z; }\n"
    "const int kf_nm = 0;\nconst double kf_margin_low = 0.0;\n"
    "const char* const kf_margin_what[] = {0};\n"
    "int kf_project(double* x, double tol) { (void)x; (void)tol; return 0; }\n"
    "void kf_margins(const double* x, double* m) { (void)x; (void)m; }\n"
    "void kf_jac_derivatives(double t, const double* x, const double* p, const double* c,\n"
    "                        const double* in, double* dfdx, double* dfdin) {\n"
    "  (void)t; (void)x; (void)c; (void)in; (void)dfdin; dfdx[0] = -p[0]; }\n"
    "void kf_jac_outputs(double t, const double* x, const double* p, const double* c,\n"
    "                    const double* in, double* dydx, double* dydin) {\n"
    "  (void)t; (void)x; (void)p; (void)c; (void)in; (void)dydin; dydx[0] = 2.0; }\n";

static const char* model_h = "#define DECAY_K 0.5\n";

static char work[] = "/tmp/kf-test-build-XXXXXX";
static char out_dir[512], tmp_dir[512];

/* number of entries in dir other than . and .. */
static int dir_entries(const char* dir) {
  DIR* d = opendir(dir);
  if (!d) return -1;
  int n = 0;
  struct dirent* e;
  while ((e = readdir(d)))
    if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) n++;
  closedir(d);
  return n;
}

static fmu_input input(const char* code) {
  fmu_input in;
  memset(&in, 0, sizeof in);
  in.model_identifier = "decay";
  in.model_c = code;
  in.model_h = model_h;
  in.model_description = "<fmiModelDescription/>\n";
  in.documentation = "<html></html>\n";
  in.mtime = 1600000000;
  in.mtime_set = 1;
  return in;
}

static char* extract(unzFile uz, const char* name, size_t* n) {
  if (unzLocateFile(uz, name, 1) != UNZ_OK) return NULL;
  unz_file_info fi;
  if (unzGetCurrentFileInfo(uz, &fi, NULL, 0, NULL, 0, NULL, 0) != UNZ_OK) return NULL;
  char* buf = malloc(fi.uncompressed_size + 1);
  if (!buf || unzOpenCurrentFile(uz) != UNZ_OK) {
    free(buf);
    return NULL;
  }
  int r = unzReadCurrentFile(uz, buf, (unsigned)fi.uncompressed_size);
  if (unzCloseCurrentFile(uz) != UNZ_OK || r != (int)fi.uncompressed_size) {
    free(buf);
    return NULL;
  }
  buf[r] = 0;
  *n = (size_t)r;
  return buf;
}

static void test_success(void) {
  char out[600];
  snprintf(out, sizeof out, "%s/decay.fmu", out_dir);
  fmu_input in = input(model_c);
  base_diags d = {0};
  base_code rc = fmu_build(out, &d, &in);
  CHECK(rc == BASE_OK);
  if (rc != BASE_OK) base_diags_print(&d, stderr);
  base_diags_free(&d);
  CHECK(dir_entries(out_dir) == 1); /* the .fmu and nothing else */
  CHECK(dir_entries(tmp_dir) == 0); /* the temporary directory is gone */

  unzFile uz = unzOpen(out);
  CHECK(uz != NULL);
  if (!uz) return;
  const char* want[] = {"modelDescription.xml",     "binaries/linux64/decay.so",
                        "documentation/index.html", "sources/model.c",
                        "sources/model.h",          "sources/kf_rt_common.c",
                        "sources/kf_model.h",       "sources/kf_runtime_info.h",
                        "sources/fmi2Functions.h",  "sources/fmi2TypesPlatform.h",
                        "sources/fmi2.map",         "sources/build-recipe.txt",
                        "sources/README.txt"};
  for (size_t i = 0; i < sizeof want / sizeof want[0]; i++) {
    int found = unzLocateFile(uz, want[i], 1) == UNZ_OK;
    if (!found) fprintf(stderr, "  missing entry %s\n", want[i]);
    CHECK(found);
  }
  size_t n;
  char* md = extract(uz, "modelDescription.xml", &n);
  CHECK(md && strcmp(md, in.model_description) == 0);
  free(md);
  char* src = extract(uz, "sources/model.c", &n);
  CHECK(src && strcmp(src, model_c) == 0);
  free(src);

  /* the library loads, exports the fmi2 functions and hides the model's and CVODE's */
  char* so = extract(uz, "binaries/linux64/decay.so", &n);
  CHECK(so != NULL);
  unzClose(uz);
  if (!so) return;
  char so_path[600];
  snprintf(so_path, sizeof so_path, "%s/decay.so", work);
  FILE* f = fopen(so_path, "wb");
  CHECK(f && fwrite(so, 1, n, f) == n);
  if (f) fclose(f);
  free(so);
  void* h = dlopen(so_path, RTLD_NOW | RTLD_LOCAL);
  CHECK(h != NULL);
  if (h) {
    typedef const char* (*str_fn)(void);
    str_fn version;
    *(void**)&version = dlsym(h, "fmi2GetVersion");
    CHECK(version && strcmp(version(), "2.0") == 0);
    CHECK(dlsym(h, "kf_derivatives") == NULL);
    CHECK(dlsym(h, "CVodeCreate") == NULL);
    dlclose(h);
  }
  remove(so_path);

  /* reproducible: the same input and time give the same archive */
  char out2[600];
  snprintf(out2, sizeof out2, "%s/again.fmu", out_dir);
  base_diags d2 = {0};
  CHECK(fmu_build(out2, &d2, &in) == BASE_OK);
  size_t na, nb;
  char* a = fmu_read_file(&d2, out, &na);
  char* b = fmu_read_file(&d2, out2, &nb);
  CHECK(a && b && na == nb && memcmp(a, b, na) == 0);
  free(a);
  free(b);
  base_diags_free(&d2);
  remove(out2);
}

static void test_compile_error(void) {
  char out[600];
  snprintf(out, sizeof out, "%s/decay.fmu", out_dir);
  /* an earlier good build is at the output path: a failed build must leave it alone */
  size_t n0;
  base_diags d0 = {0};
  char* before = fmu_read_file(&d0, out, &n0);
  CHECK(before != NULL);
  base_diags_free(&d0);

  base_buf bad = {0};
  base_buf_printf(&bad, "%s\nint broken( {\n", model_c);
  fmu_input in = input(bad.data);
  base_diags d = {0};
  CHECK(fmu_build(out, &d, &in) != BASE_OK);
  CHECK(d.nerrors >= 1);
  if (d.n) {
    /* the compiler's own message, with paths relative to the FMU, not the temporary dir */
    CHECK(strstr(d.items[0].msg, "sources/model.c:") != NULL);
    CHECK(strstr(d.items[0].msg, "error") != NULL);
    CHECK(strstr(d.items[0].msg, tmp_dir) == NULL);
  }
  base_diags_free(&d);
  base_buf_free(&bad);
  CHECK(dir_entries(out_dir) == 1);
  CHECK(dir_entries(tmp_dir) == 0);
  size_t n1;
  base_diags d1 = {0};
  char* after = fmu_read_file(&d1, out, &n1);
  CHECK(before && after && n0 == n1 && memcmp(before, after, n0) == 0);
  free(before);
  free(after);
  base_diags_free(&d1);
  remove(out);

  /* from scratch: no output at all */
  base_buf bad2 = {0};
  base_buf_printf(&bad2, "%s\nint broken( {\n", model_c);
  in = input(bad2.data);
  base_diags d2 = {0};
  CHECK(fmu_build(out, &d2, &in) != BASE_OK);
  base_diags_free(&d2);
  base_buf_free(&bad2);
  CHECK(dir_entries(out_dir) == 0);
  CHECK(dir_entries(tmp_dir) == 0);
}

static void test_bad_inputs(void) {
  char out[600];
  snprintf(out, sizeof out, "%s/x.fmu", out_dir);
  fmu_input in = input(model_c);
  base_diags d = {0};
  in.model_identifier = "not an identifier";
  CHECK(fmu_build(out, &d, &in) != BASE_OK && d.nerrors == 1);
  base_diags_free(&d);

  /* a templates directory whose recipe uses a placeholder the builder does not know */
  char tdir[600], recipe[700];
  snprintf(tdir, sizeof tdir, "%s/templates", work);
  snprintf(recipe, sizeof recipe, "%s/build-recipe.txt", tdir);
  CHECK(mkdir(tdir, 0755) == 0);
  FILE* f = fopen(recipe, "w");
  CHECK(f != NULL);
  if (f) {
    fputs("# comment {nonsense}\n\n{cc} {model_c} -o {output} {nonsense}\n", f);
    fclose(f);
  }
  in = input(model_c);
  in.templates_dir = tdir;
  /* no fmi_headers/ beside it and none named: an error, never the source tree's copy */
  base_diags dh = {0};
  CHECK(fmu_build(out, &dh, &in) != BASE_OK);
  CHECK(dh.n >= 1 && strstr(dh.items[0].msg, "FMI headers not found") != NULL);
  base_diags_free(&dh);
  setenv("KANEFMU_FMI_HEADERS", "fmi_headers", 1); /* tests run from the repo root */
  base_diags d2 = {0};
  CHECK(fmu_build(out, &d2, &in) != BASE_OK);
  CHECK(d2.n >= 1 && strstr(d2.items[0].msg, "nonsense") != NULL);
  base_diags_free(&d2);
  /* the same directory through $KANEFMU_TEMPLATES; the argument wins over the variable */
  in.templates_dir = NULL;
  setenv("KANEFMU_TEMPLATES", tdir, 1);
  CHECK(strcmp(fmu_templates_dir(&in), tdir) == 0);
  base_diags de = {0};
  CHECK(fmu_build(out, &de, &in) != BASE_OK);
  CHECK(de.n >= 1 && strstr(de.items[0].msg, "nonsense") != NULL);
  base_diags_free(&de);
  in.templates_dir = "/elsewhere";
  CHECK(strcmp(fmu_templates_dir(&in), "/elsewhere") == 0);
  unsetenv("KANEFMU_TEMPLATES");
  unsetenv("KANEFMU_FMI_HEADERS");
  in.templates_dir = NULL;
  CHECK(strstr(fmu_templates_dir(&in), "/templates") != NULL);
  in.templates_dir = tdir;
  /* a missing recipe */
  remove(recipe);
  base_diags d3 = {0};
  CHECK(fmu_build(out, &d3, &in) != BASE_OK && d3.nerrors == 1);
  base_diags_free(&d3);
  rmdir(tdir);
  /* an output directory that does not exist */
  in = input(model_c);
  base_diags d4 = {0};
  CHECK(fmu_build("/nonexistent-kf-dir/x.fmu", &d4, &in) != BASE_OK);
  base_diags_free(&d4);
  CHECK(dir_entries(out_dir) == 0);
  CHECK(dir_entries(tmp_dir) == 0);
}

static void test_recipe_expand(void) {
  const char* recipe =
      "# a comment line {ignored}\n"
      "  \n"
      "{cc} -O2 {cflags} -I{templates} {templates}/a.c -Wl,--x={templates}/m.map "
      "-o {output}\n";
  const char* vals[] = {"cc", "ccache gcc", "templates", "/t t", "output", "o.so", NULL, NULL};
  const char* cflags[] = {"-Wall", "-Werror"};
  char** args;
  base_diags d = {0};
  int n = fmu_recipe_expand(&args, &d, recipe, vals, cflags, 2);
  const char* want[] = {"ccache",  "gcc",    "-O2",      "-Wall",
                        "-Werror", "-I/t t", "/t t/a.c", "-Wl,--x=/t t/m.map",
                        "-o",      "o.so"};
  CHECK(n == (int)(sizeof want / sizeof want[0]));
  for (int i = 0; i < n && i < (int)(sizeof want / sizeof want[0]); i++)
    CHECK(strcmp(args[i], want[i]) == 0);
  if (n > 0) fmu_recipe_free(args, n);
  CHECK(fmu_recipe_expand(&args, &d, "# only comments\n", vals, NULL, 0) < 0);
  CHECK(fmu_recipe_expand(&args, &d, "a\nb\n", vals, NULL, 0) < 0);
  CHECK(d.nerrors == 2);
  base_diags_free(&d);
}

int main(void) {
  if (!mkdtemp(work)) return 2;
  snprintf(out_dir, sizeof out_dir, "%s/out", work);
  snprintf(tmp_dir, sizeof tmp_dir, "%s/tmp", work);
  if (mkdir(out_dir, 0755) || mkdir(tmp_dir, 0755)) return 2;
  setenv("TMPDIR", tmp_dir, 1); /* so the test sees what the build leaves there */
  test_recipe_expand();
  test_success();
  test_compile_error();
  test_bad_inputs();
  rmdir(out_dir);
  rmdir(tmp_dir);
  rmdir(work);
  CHECK_DONE();
}
