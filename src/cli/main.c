/* kanefmu: the command line */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "emit/cgen.h"
#include "emit/docs.h"
#include "emit/modeldesc.h"
#include "fmu/build.h"
#include "fmu/zip.h"
#include "mb/mb.h"
#include "model/model.h"

static void usage(FILE* f) {
  fprintf(f,
          "usage: kanefmu <command> MODEL [options]\n"
          "\n"
          "commands:\n"
          "  build MODEL -o NAME.fmu   an FMI 2.0 FMU (Model Exchange and Co-Simulation);\n"
          "        [--chart | --chart=PNG]  with a work-precision chart in its documentation\n"
          "                            (made for the model's experiment, or one from kanefmu chart)\n"
          "  eqs MODEL [-o DIR]        the generated C (DIR/model.c) and a listing of the\n"
          "                            equations (DIR/equations.txt); DIR defaults to .\n"
          "  stats MODEL               one line of JSON: sizes, operation counts, timing\n"
          "  chart MODEL [options]     error against CPU time of CS runs (kanefmu chart -h)\n"
          "  simplify MODEL [options]  propose <small> variables for a scene\n"
          "  --version                 the version\n");
}

/* writes text to path through a temporary file and a rename, so no partial file is left */
static int write_atomic(const char* path, const char* text, size_t n, base_diags* d) {
  size_t len = strlen(path);
  char* tmp = malloc(len + 16);
  snprintf(tmp, len + 16, "%s.tmp-XXXXXX", path);
  int fd = mkstemp(tmp);
  if (fd < 0) {
    base_error(d, BASE_ERR_IO, (base_loc){path, 0, 0}, "cannot write: %s", strerror(errno));
    free(tmp);
    return 1;
  }
  /* mkstemp makes the file private; these are ordinary files, readable as the umask allows */
  mode_t mask = umask(0);
  umask(mask);
  fchmod(fd, 0666 & ~mask);
  FILE* f = fdopen(fd, "wb");
  int ok = f && fwrite(text, 1, n, f) == n;
  if (f) ok = (fclose(f) == 0) && ok;
  if (!ok || rename(tmp, path) != 0) {
    base_error(d, BASE_ERR_IO, (base_loc){path, 0, 0}, "cannot write: %s", strerror(errno));
    unlink(tmp);
    free(tmp);
    return 1;
  }
  free(tmp);
  return 0;
}

static int fail(base_diags* d) {
  base_diags_print(d, stderr);
  base_diags_free(d);
  return 1;
}

typedef struct {
  const char* model_path;
  const char* out;
  const char* chart; /* build --chart=PNG: embed this chart; --chart: make one (chart_run) */
  int chart_run;
} args;

static int parse_args(int argc, char** argv, args* a) {
  memset(a, 0, sizeof *a);
  for (int i = 2; i < argc; i++) {
    if (!strcmp(argv[i], "-o") && i + 1 < argc) {
      a->out = argv[++i];
    } else if ((!strcmp(argv[i], "--chart") || !strncmp(argv[i], "--chart=", 8)) &&
               !strcmp(argv[1], "build")) {
      a->chart_run = argv[i][7] == 0;
      a->chart = a->chart_run ? NULL : argv[i] + 8;
    } else if (argv[i][0] == '-') {
      fprintf(stderr, "kanefmu: error: unknown option '%s'\n", argv[i]);
      return 1;
    } else if (!a->model_path) {
      a->model_path = argv[i];
    } else {
      fprintf(stderr, "kanefmu: error: more than one model given ('%s')\n", argv[i]);
      return 1;
    }
  }
  if (!a->model_path) {
    fprintf(stderr, "kanefmu: error: no model file given\n");
    usage(stderr);
    return 1;
  }
  return 0;
}

/* the model and its equations; NULL with the errors in d. The model is kept even then: the
 * diagnostics point into it (file names), so it is freed after they are printed */
static mb_system* formulate(const char* path, mdl_model** model, base_diags* d) {
  *model = mdl_read_file(path, d);
  if (!*model) return NULL;
  return mb_formulate(*model, d);
}

static int fail_model(base_diags* d, mdl_model* m) {
  int rc = fail(d);
  mdl_free(m);
  return rc;
}

static void print_warnings(base_diags* d) {
  if (d->n) base_diags_print(d, stderr);
  base_diags_free(d);
}

/* the end of stats' JSON line: which bodies' masses Step 1 lumped into which (fixed bodies) */
static void print_lumped(const mb_system* s) {
  printf(", \"lumped\": {");
  for (int i = 0, k = 0; i < s->nbodies; i++) {
    if (s->bodies[i].fixed_into < 0) continue;
    printf("%s\"%s\": \"%s\"", k++ ? ", " : "", s->bodies[i].name,
           s->bodies[s->bodies[i].fixed_into].name);
  }
  printf("}}\n");
}

static int cmd_stats(const args* a) {
  base_diags d = {0};
  double t0 = base_now_ms();
  mdl_model* m;
  mb_system* s = formulate(a->model_path, &m, &d);
  if (!s) return fail_model(&d, m);
  sym_opcount c = emit_count_derivatives(s);
  double ms = base_now_ms() - t0;
  printf("{\"model\": \"%s\", \"bodies\": %d, \"dof\": %d, \"adds\": %ld, \"multiplies\": %ld, "
         "\"divides\": %ld, \"functions\": %ld, \"assignments\": %ld, "
         "\"muls_divs_funs\": %ld, \"mass_matrix_zeros\": %d, \"fill\": %d, "
         "\"generation_ms\": %.3f",
         m->name, m->nbodies, s->n, c.adds, c.muls, c.divs, c.funs, c.assigns,
         c.muls + c.divs + c.funs, s->nzeros, s->fill, ms);
  print_lumped(s);
  mb_free(s);
  print_warnings(&d);
  mdl_free(m);
  return 0;
}

static int cmd_eqs(const args* a) {
  base_diags d = {0};
  mdl_model* m;
  mb_system* s = formulate(a->model_path, &m, &d);
  if (!s) return fail_model(&d, m);
  const char* dir = a->out ? a->out : ".";
  if (mkdir(dir, 0755) != 0 && errno != EEXIST) {
    base_error(&d, BASE_ERR_IO, (base_loc){dir, 0, 0}, "cannot create directory: %s",
               strerror(errno));
    mb_free(s);
    return fail_model(&d, m);
  }
  base_arena arena;
  base_arena_init(&arena);
  emit_vartable t;
  emit_vartable_for_model(&t, &arena, s, KANEFMU_VERSION);
  base_buf code = {0}, listing = {0};
  char guid[39];
  emit_cgen_stats st;
  int rc = emit_model_c(&code, &d, s, &t, guid, &st) != BASE_OK;
  if (!rc) {
    mb_listing(&listing, s);
    base_buf_printf(&listing,
                    "\noperation counts of kf_derivatives: %ld adds, %ld multiplies, %ld divides, "
                    "%ld function calls, %ld assignments\n",
                    st.derivatives.adds, st.derivatives.muls, st.derivatives.divs,
                    st.derivatives.funs, st.derivatives.assigns);
    size_t n = strlen(dir) + 32;
    char* p1 = malloc(n);
    char* p2 = malloc(n);
    snprintf(p1, n, "%s/model.c", dir);
    snprintf(p2, n, "%s/equations.txt", dir);
    rc = write_atomic(p1, code.data, code.len, &d) || write_atomic(p2, listing.data, listing.len, &d);
    if (rc) unlink(p1);
    free(p1);
    free(p2);
  }
  base_buf_free(&code);
  base_buf_free(&listing);
  base_arena_free(&arena);
  mb_free(s);
  if (rc) return fail_model(&d, m);
  print_warnings(&d);
  mdl_free(m);
  return 0;
}

/* `kanefmu chart` and `kanefmu simplify` are Python drivers (tools/kftool.py), found beside the
 * command like its templates: $KANEFMU_TOOLS, else <exe>/../share/kanefmu/tools (installed, and
 * the same layout in the build tree). Run with $KANEFMU_PYTHON (default python3); KANEFMU_EXE
 * tells them which kanefmu to call back. Returns only on failure. */
static int run_python_tool(int argc, char** argv) {
  static char exe[2048], dir[4096], script[4200];
  ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  exe[n > 0 ? n : 0] = 0;
  const char* env = getenv("KANEFMU_TOOLS");
  if (env && *env) {
    snprintf(dir, sizeof dir, "%s", env);
  } else {
    char* slash = strrchr(exe, '/');
    snprintf(dir, sizeof dir, "%.*s/../share/kanefmu/tools", slash ? (int)(slash - exe) : 1,
             slash ? exe : ".");
  }
  snprintf(script, sizeof script, "%s/kftool.py", dir);
  if (access(script, R_OK) != 0) {
    fprintf(stderr, "kanefmu: error: %s: %s (set KANEFMU_TOOLS to the directory of kftool.py)\n",
            script, strerror(errno));
    return 1;
  }
  const char* py = getenv("KANEFMU_PYTHON");
  if (!py || !*py) py = "python3";
  if (exe[0]) setenv("KANEFMU_EXE", exe, 1);
  char** av = calloc((size_t)argc + 3, sizeof *av);
  av[0] = (char*)py;
  av[1] = script;
  for (int i = 1; i < argc; i++) av[i + 1] = argv[i];
  fflush(NULL);
  execvp(py, av);
  fprintf(stderr, "kanefmu: error: cannot run %s: %s (set KANEFMU_PYTHON)\n", py, strerror(errno));
  free(av);
  return 1;
}

/* build --chart: the chart PNG (made now by `kanefmu chart` for the model's experiment, or the
 * one given) and its caption (the summary `kanefmu chart` writes beside the PNG, if there) */
static int chart_for_docs(const args* a, unsigned char** png, size_t* len, char** caption,
                          base_diags* d) {
  char dir[] = "/tmp/kanefmu-chart-XXXXXX";
  char png_path[64], csv_path[64], txt_path[4200];
  const char* path = a->chart;
  if (a->chart_run) {
    if (!mkdtemp(dir)) {
      base_error(d, BASE_ERR_IO, (base_loc){dir, 0, 0}, "cannot create: %s", strerror(errno));
      return 1;
    }
    snprintf(png_path, sizeof png_path, "%s/chart.png", dir);
    snprintf(csv_path, sizeof csv_path, "%s/chart.csv", dir);
    char* av[] = {"kanefmu", "chart", (char*)a->model_path, "--png", png_path, "--csv", csv_path,
                  NULL};
    fflush(NULL);
    pid_t pid = fork();
    if (pid == 0) _exit(run_python_tool(7, av) ? 127 : 0);
    int status = 0;
    if (pid < 0 || waitpid(pid, &status, 0) < 0 || !WIFEXITED(status) || WEXITSTATUS(status)) {
      base_error(d, BASE_ERR_IO, (base_loc){a->model_path, 0, 0},
                 "kanefmu chart failed, so the FMU is not built (make a chart with `kanefmu chart` "
                 "and give it with --chart=PNG)");
      unlink(png_path);
      unlink(csv_path);
      snprintf(txt_path, sizeof txt_path, "%s/chart.txt", dir);
      unlink(txt_path);
      rmdir(dir);
      return 1;
    }
    path = png_path;
  }
  *png = (unsigned char*)fmu_read_file(d, path, len);
  int rc = !*png;
  if (!rc && (*len < 8 || memcmp(*png, "\x89PNG\r\n\x1a\n", 8) != 0)) {
    base_error(d, BASE_ERR_INPUT, (base_loc){path, 0, 0}, "not a PNG file");
    rc = 1;
  }
  size_t n = strlen(path);
  snprintf(txt_path, sizeof txt_path, "%.*s.txt", (int)(n > 4 ? n - 4 : n), path);
  if (!rc && access(txt_path, R_OK) == 0) *caption = fmu_read_file(d, txt_path, NULL);
  if (a->chart_run) {
    unlink(png_path);
    unlink(txt_path);
    unlink(csv_path);
    rmdir(dir);
  }
  return rc;
}

static int cmd_build(const args* a) {
  base_diags d = {0};
  if (!a->out) {
    fprintf(stderr, "kanefmu: error: build needs -o NAME.fmu\n");
    return 1;
  }
  mdl_model* m;
  mb_system* s = formulate(a->model_path, &m, &d);
  if (!s) return fail_model(&d, m);
  base_arena arena;
  base_arena_init(&arena);
  emit_vartable t;
  emit_vartable_for_model(&t, &arena, s, KANEFMU_VERSION);
  base_buf code = {0}, md = {0}, doc = {0}, listing = {0};
  char guid[39];
  emit_cgen_stats st;
  int rc = emit_model_c(&code, &d, s, &t, guid, &st) != BASE_OK;
  if (!rc) rc = emit_modeldesc_write(&md, &d, &t, guid, NULL) != BASE_OK;
  unsigned char* png = NULL;
  char* caption = NULL;
  size_t png_len = 0;
  if (!rc && (a->chart || a->chart_run)) rc = chart_for_docs(a, &png, &png_len, &caption, &d);
  if (!rc) {
    mb_listing(&listing, s);
    emit_docs_info info;
    memset(&info, 0, sizeof info);
    info.equations = listing.data;
    info.stats = &st;
    info.system = s;
    info.chart_png = png;
    info.chart_png_len = png_len;
    info.chart_caption = caption;
    emit_docs_write_info(&doc, &t, &info);
    fmu_input in;
    memset(&in, 0, sizeof in);
    in.model_identifier = t.model_identifier;
    in.model_c = code.data;
    in.model_description = md.data;
    in.documentation = doc.data;
    rc = fmu_build(a->out, &d, &in) != BASE_OK;
  }
  base_buf_free(&code);
  base_buf_free(&md);
  base_buf_free(&doc);
  base_buf_free(&listing);
  free(png);
  free(caption);
  base_arena_free(&arena);
  mb_free(s);
  if (rc) return fail_model(&d, m);
  print_warnings(&d);
  mdl_free(m);
  return 0;
}

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  const char* cmd = argv[1];
  if (!strcmp(cmd, "--version")) {
    printf("kanefmu %s\ntemplates: %s\n", KANEFMU_VERSION, fmu_templates_dir(NULL));
    return 0;
  }
  if (!strcmp(cmd, "--help") || !strcmp(cmd, "-h") || !strcmp(cmd, "help")) {
    usage(stdout);
    return 0;
  }
  if (!strcmp(cmd, "chart") || !strcmp(cmd, "simplify")) return run_python_tool(argc, argv);
  args a;
  if (!strcmp(cmd, "stats") || !strcmp(cmd, "eqs") || !strcmp(cmd, "build")) {
    if (parse_args(argc, argv, &a)) return 2;
    if (!strcmp(cmd, "stats")) return cmd_stats(&a);
    if (!strcmp(cmd, "eqs")) return cmd_eqs(&a);
    return cmd_build(&a);
  }
  fprintf(stderr, "kanefmu: error: unknown command '%s'\n", cmd);
  usage(stderr);
  return 2;
}
