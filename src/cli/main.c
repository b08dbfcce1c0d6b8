/* kanefmu: the command line */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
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

/* exit codes (docs/cli.md): 0 done, 1 the model or the build failed, 2 the command line is wrong */
enum { EXIT_MODEL = 1, EXIT_USAGE = 2 };

static void usage(FILE* f) {
  fprintf(f,
          "usage: kanefmu <command> MODEL [options]\n"
          "\n"
          "commands:\n"
          "  build MODEL -o NAME.fmu   an FMI 2.0 FMU (Model Exchange and Co-Simulation);\n"
          "        [--chart | --chart=PNG]  with a work-precision chart in its documentation\n"
          "                            (made for the model's experiment, or one from kanefmu chart)\n"
          "        [--cflags 'FLAGS']  extra compiler flags, e.g. '-march=native -ffp-contract=fast'\n"
          "  eqs MODEL [-o DIR]        the generated C (DIR/model.c) and a listing of the\n"
          "                            equations (DIR/equations.txt); DIR defaults to .\n"
          "  stats MODEL               one line of JSON: sizes, operation counts, timing\n"
          "  chart MODEL [options]     error against CPU time of CS runs (kanefmu chart -h)\n"
          "  simplify MODEL [options]  propose <small> variables for a scene\n"
          "  --version                 the version\n"
          "\n"
          "MODEL is a kanefmu model file (.xml) or a URDF robot (root element <robot>).\n"
          "kanefmu COMMAND --help lists the options of a command. Exit status: 0 done,\n"
          "1 the model or the build failed, 2 the command line is wrong.\n");
}

/* options every command takes, and those of URDF files */
static const char common_help[] =
    "  -v                    print each stage (derive, generate, compile, zip) and its time\n"
    "  -q                    no warnings (errors are still printed)\n"
    "  --pose-outputs        every body's origin, mass center and axes as outputs\n"
    "                        (for scripts/view.py)\n"
    "  -h, --help            this help\n"
    "URDF files (docs/urdf.md):\n"
    "  --floating-base       the root link moves freely (6 DOF); default: fixed to N\n"
    "  --gravity X,Y,Z       gravity in m/s2 (default 0,0,-9.81)\n"
    "  --snap EPS            rpy angles within EPS rad of a multiple of pi/2 are taken as\n"
    "                        that multiple (default 5e-5; 0: never)\n"
    "  --friction-speed V    Coulomb friction f*u/sqrt(u^2+V^2) (default 0.01)\n"
    "  --pose LINK           the pose of LINK as outputs (repeatable)\n";

static void command_help(const char* cmd) {
  if (!strcmp(cmd, "build"))
    printf("usage: kanefmu build MODEL -o NAME.fmu [options]\n\n"
           "Builds an FMI 2.0 FMU (Model Exchange and Co-Simulation) from MODEL.\n\n"
           "  -o NAME.fmu           the FMU to write (required; never the model itself)\n"
           "  --cflags 'FLAGS'      extra compiler flags after the portable defaults, e.g.\n"
           "                        '-march=native -ffp-contract=fast'\n"
           "  --chart               a work-precision chart of the model's experiment in\n"
           "                        documentation/index.html (kanefmu chart, needs Python)\n"
           "  --chart=PNG           that chart from a PNG made before with kanefmu chart\n");
  else if (!strcmp(cmd, "eqs"))
    printf("usage: kanefmu eqs MODEL [-o DIR] [options]\n\n"
           "Writes the generated C (DIR/model.c) and a listing of the equations\n"
           "(DIR/equations.txt).\n\n"
           "  -o DIR                the directory (default .; created if missing)\n");
  else
    printf("usage: kanefmu stats MODEL [options]\n\n"
           "Prints one line of JSON: sizes, operation counts, generation time.\n\n");
  printf("%s", common_help);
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

typedef struct {
  const char* model_path;
  const char* out;
  int verbose, quiet, pose_outputs;
  mdl_urdf_options urdf;
  const char* pose[64];
  const char* chart; /* build --chart=PNG: embed this chart; --chart: make one (chart_run) */
  int chart_run;
  const char* cflags; /* build --cflags: extra compiler arguments, split at blanks */
} args;

static const args* g_args; /* the command's options, for printing (-v, -q) */

/* prints diagnostics (warnings only without -q) and frees them */
static void print_diags(base_diags* d) {
  int quiet = g_args && g_args->quiet;
  for (int i = 0; i < d->n; i++) {
    if (quiet && d->items[i].is_warning) continue;
    base_diags one = {&d->items[i], 1, 1, !d->items[i].is_warning};
    base_diags_print(&one, stderr);
  }
  base_diags_free(d);
}

static int fail(base_diags* d) {
  print_diags(d);
  return EXIT_MODEL;
}

/* -v: one line per stage */
static void stage(const char* name, double ms) {
  if (g_args && g_args->verbose) fprintf(stderr, "kanefmu: %-8s %9.1f ms\n", name, ms);
}

static void on_build_progress(void* ctx, const char* what, double ms) {
  (void)ctx;
  if (ms >= 0)
    stage(what, ms);
  else if (g_args && (g_args->verbose || (!strcmp(what, "slow") && !g_args->quiet)))
    fprintf(stderr, "kanefmu: %s\n",
            !strcmp(what, "slow") ? "still compiling the generated C (large models take minutes)"
                                  : what);
}

static int usage_error(const char* fmt, const char* what) {
  fprintf(stderr, "kanefmu: error: ");
  fprintf(stderr, fmt, what);
  fprintf(stderr, "\n(kanefmu --help lists the commands; kanefmu COMMAND --help the options)\n");
  return EXIT_USAGE;
}

static int parse_number(const char* s, double* v) {
  char* end;
  *v = strtod(s, &end);
  return end != s && *end == 0 && isfinite(*v);
}

/* 0 to go on, -1 after --help, else the exit status of a usage error */
static int parse_args(const char* cmd, int argc, char** argv, args* a) {
  memset(a, 0, sizeof *a);
  a->urdf.pose_links = a->pose;
  for (int i = 2; i < argc; i++) {
    const char* o = argv[i];
    int has_value = i + 1 < argc;
    if (!strcmp(o, "-h") || !strcmp(o, "--help")) {
      command_help(cmd);
      return -1;
    } else if (!strcmp(o, "-v")) {
      a->verbose = 1;
    } else if (!strcmp(o, "-q")) {
      a->quiet = 1;
    } else if (!strcmp(o, "--chart") || !strncmp(o, "--chart=", 8)) {
      if (strcmp(cmd, "build")) return usage_error("--chart is an option of build, not %s", cmd);
      a->chart_run = o[7] == 0;
      a->chart = a->chart_run ? NULL : o + 8;
    } else if (!strcmp(o, "--pose-outputs")) {
      a->pose_outputs = 1;
    } else if (!strcmp(o, "--floating-base")) {
      a->urdf.floating_base = 1;
    } else if (!strcmp(o, "-o") || !strcmp(o, "--gravity") || !strcmp(o, "--snap") ||
               !strcmp(o, "--friction-speed") || !strcmp(o, "--pose") || !strcmp(o, "--cflags")) {
      if (!has_value || !argv[i + 1][0])
        return usage_error("option '%s' needs a value", o);
      const char* v = argv[++i];
      double x;
      if (!strcmp(o, "-o")) {
        if (!strcmp(cmd, "stats")) return usage_error("%s takes no -o", cmd);
        a->out = v;
      } else if (!strcmp(o, "--cflags")) {
        if (strcmp(cmd, "build")) return usage_error("--cflags is an option of build, not %s", cmd);
        a->cflags = v;
      } else if (!strcmp(o, "--gravity")) {
        char tail;
        if (sscanf(v, "%lf,%lf,%lf%c", &a->urdf.gravity[0], &a->urdf.gravity[1],
                   &a->urdf.gravity[2], &tail) != 3)
          return usage_error("--gravity needs three numbers X,Y,Z, not '%s'", v);
        a->urdf.gravity_set = 1;
      } else if (!strcmp(o, "--snap")) {
        if (!parse_number(v, &x) || x < 0 || x > 0.1)
          return usage_error("--snap needs an angle from 0 to 0.1 rad, not '%s'", v);
        a->urdf.snap = x;
        a->urdf.snap_set = 1;
      } else if (!strcmp(o, "--friction-speed")) {
        if (!parse_number(v, &x) || !(x > 0))
          return usage_error("--friction-speed needs a positive speed, not '%s'", v);
        a->urdf.friction_speed = x;
      } else {
        if (a->urdf.npose_links == (int)(sizeof a->pose / sizeof *a->pose))
          return usage_error("too many --pose options (%s)", v);
        a->pose[a->urdf.npose_links++] = v;
      }
    } else if (o[0] == '-' && o[1]) {
      return usage_error("unknown option '%s'", o);
    } else if (!a->model_path) {
      a->model_path = o;
    } else {
      return usage_error("more than one model given ('%s')", o);
    }
  }
  if (!a->model_path) return usage_error("%s: no model file given", cmd);
  return 0;
}

/* the same file (an output must never replace the model it is made from) */
static int same_file(const char* a, const char* b) {
  struct stat sa, sb;
  return stat(a, &sa) == 0 && stat(b, &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

/* the model and its equations; NULL with the errors in d. The model is kept even then: the
 * diagnostics point into it (file names), so it is freed after they are printed */
static mb_system* formulate(const args* a, mdl_model** model, base_diags* d, base_buf* converted) {
  double t0 = base_now_ms();
  mdl_read_options ro = {&a->urdf, converted};
  *model = mdl_read_file_opts(a->model_path, &ro, d);
  if (!*model) return NULL;
  if (a->pose_outputs && mdl_add_pose_outputs(*model, d) != BASE_OK) return NULL;
  mb_system* s = mb_formulate(*model, d);
  if (s) stage("derive", base_now_ms() - t0);
  return s;
}

static int fail_model(base_diags* d, mdl_model* m) {
  int rc = fail(d);
  mdl_free(m);
  return rc;
}

static void print_warnings(base_diags* d) { print_diags(d); }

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
  mb_system* s = formulate(a, &m, &d, NULL);
  if (!s) return fail_model(&d, m);
  sym_opcount c = emit_count_derivatives(s);
  double ms = base_now_ms() - t0;
  printf("{\"model\": \"%s\", \"bodies\": %d, \"dof\": %d, \"adds\": %ld, \"multiplies\": %ld, "
         "\"divides\": %ld, \"functions\": %ld, \"assignments\": %ld, "
         "\"muls_divs_funs\": %ld, \"mass_matrix_zeros\": %d, \"fill\": %d, "
         "\"formulation\": \"%s\", ",
         m->name, m->nbodies, s->n, c.adds, c.muls, c.divs, c.funs, c.assigns,
         c.muls + c.divs + c.funs, s->nzeros, s->fill, mb_formulation_names[s->formulation]);
  /* the counts of both formulations (null: not formed), whichever was chosen */
  for (int f = 0; f < 2; f++) {
    const sym_opcount* o = &s->ops[f];
    if (s->formed[f])
      printf("\"%s\": {\"adds\": %ld, \"muls_divs_funs\": %ld}, ", mb_formulation_names[f],
             o->adds, o->muls + o->divs + o->funs);
    else
      printf("\"%s\": null, ", mb_formulation_names[f]);
  }
  printf("\"generation_ms\": %.3f", ms);
  print_lumped(s);
  mb_free(s);
  print_warnings(&d);
  mdl_free(m);
  return 0;
}

static int cmd_eqs(const args* a) {
  base_diags d = {0};
  mdl_model* m;
  base_buf converted = {0}; /* a URDF file's model, written as DIR/model.xml */
  mb_system* s = formulate(a, &m, &d, &converted);
  if (!s) {
    base_buf_free(&converted);
    return fail_model(&d, m);
  }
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
  /* the output paths outlive the diagnostics that name them */
  size_t n = strlen(dir) + 32;
  char* p1 = malloc(n);
  char* p2 = malloc(n);
  char* p3 = malloc(n);
  if (!p1 || !p2 || !p3) {
    free(p1), free(p2), free(p3);
    base_error(&d, BASE_ERR_MEMORY, (base_loc){dir, 0, 0}, "%s", base_oom_message());
    base_buf_free(&converted);
    base_arena_free(&arena);
    mb_free(s);
    return fail_model(&d, m);
  }
  snprintf(p1, n, "%s/model.c", dir);
  snprintf(p2, n, "%s/equations.txt", dir);
  snprintf(p3, n, "%s/model.xml", dir);
  int rc = 0;
  if (same_file(p1, a->model_path) || same_file(p2, a->model_path) ||
      (converted.len && same_file(p3, a->model_path)))
    rc = base_error(&d, BASE_ERR_IO, (base_loc){a->model_path, 0, 0},
                    "the output would overwrite the model; choose another -o") != BASE_OK;
  double t0 = base_now_ms();
  if (!rc) rc = emit_model_c(&code, &d, s, &t, guid, &st) != BASE_OK;
  if (!rc) {
    stage("generate", base_now_ms() - t0);
    mb_listing(&listing, s);
    base_buf_printf(&listing,
                    "\noperation counts of kf_derivatives: %ld adds, %ld multiplies, %ld divides, "
                    "%ld function calls, %ld assignments\n",
                    st.derivatives.adds, st.derivatives.muls, st.derivatives.divs,
                    st.derivatives.funs, st.derivatives.assigns);
    if (listing.failed || converted.failed)
      rc = base_error(&d, BASE_ERR_MEMORY, (base_loc){a->model_path, 0, 0},
                      "writing the listing of the equations: %s", base_oom_message()) != BASE_OK;
    if (!rc)
      rc = write_atomic(p1, code.data, code.len, &d) || write_atomic(p2, listing.data, listing.len, &d);
    if (!rc && converted.len) rc = write_atomic(p3, converted.data, converted.len, &d);
    if (rc) {
      unlink(p1);
      unlink(p2);
    }
  }
  base_buf_free(&converted);
  base_buf_free(&code);
  base_buf_free(&listing);
  base_arena_free(&arena);
  mb_free(s);
  if (rc) rc = fail_model(&d, m);
  else {
    print_warnings(&d);
    mdl_free(m);
  }
  free(p1);
  free(p2);
  free(p3);
  return rc;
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
  if (!a->out) return usage_error("%s needs -o NAME.fmu", "build");
  if (same_file(a->out, a->model_path)) {
    base_error(&d, BASE_ERR_IO, (base_loc){a->out, 0, 0},
               "the output would overwrite the model %s; choose another -o", a->model_path);
    return fail(&d);
  }
  mdl_model* m;
  mb_system* s = formulate(a, &m, &d, NULL);
  if (!s) return fail_model(&d, m);
  base_arena arena;
  base_arena_init(&arena);
  emit_vartable t;
  emit_vartable_for_model(&t, &arena, s, KANEFMU_VERSION);
  base_buf code = {0}, md = {0}, doc = {0}, listing = {0};
  char guid[39];
  emit_cgen_stats st;
  double t0 = base_now_ms();
  int rc = emit_model_c(&code, &d, s, &t, guid, &st) != BASE_OK;
  char** sources = NULL; /* <SourceFiles>: what sources/ rebuilds the binary from */
  int nsources = rc ? -1 : fmu_source_files(&sources, &d, NULL);
  if (nsources < 0) rc = 1;
  if (!rc)
    rc = emit_modeldesc_write_sources(&md, &d, &t, guid, NULL, (const char* const*)sources,
                                      nsources) != BASE_OK;
  fmu_recipe_free(sources, nsources > 0 ? nsources : 0);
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
    stage("generate", base_now_ms() - t0);
    fmu_input in;
    memset(&in, 0, sizeof in);
    in.model_identifier = t.model_identifier;
    in.model_c = code.data;
    in.model_parts = st.nparts;
    in.model_description = md.data;
    in.documentation = doc.data;
    /* --cflags: words separated by blanks, after the recipe's own flags (so -O3 overrides) */
    char* words = a->cflags ? strdup(a->cflags) : NULL;
    const char* flags[64];
    int nflags = 0;
    for (char* w = words ? strtok(words, " \t") : NULL; w && !rc; w = strtok(NULL, " \t")) {
      if (nflags == 64)
        rc = base_error(&d, BASE_ERR_INPUT, (base_loc){"--cflags", 0, 0},
                        "more than 64 compiler flags") != BASE_OK;
      else
        flags[nflags++] = w;
    }
    in.cflags = flags;
    in.ncflags = nflags;
    in.progress = on_build_progress;
    if (!rc) rc = fmu_build(a->out, &d, &in) != BASE_OK;
    free(words);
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
    return EXIT_USAGE;
  }
  const char* cmd = argv[1];
  if (!strcmp(cmd, "--version")) {
    const char* templates = fmu_templates_dir(NULL);
    printf("kanefmu %s\ntemplates: %s\n", KANEFMU_VERSION, templates ? templates : "(not found)");
    return 0;
  }
  if (!strcmp(cmd, "--help") || !strcmp(cmd, "-h") || !strcmp(cmd, "help")) {
    usage(stdout);
    return 0;
  }
  if (!strcmp(cmd, "chart") || !strcmp(cmd, "simplify")) return run_python_tool(argc, argv);
  args a;
  if (!strcmp(cmd, "stats") || !strcmp(cmd, "eqs") || !strcmp(cmd, "build")) {
    int pr = parse_args(cmd, argc, argv, &a);
    if (pr) return pr < 0 ? 0 : pr;
    g_args = &a;
    if (!strcmp(cmd, "stats")) return cmd_stats(&a);
    if (!strcmp(cmd, "eqs")) return cmd_eqs(&a);
    return cmd_build(&a);
  }
  fprintf(stderr, "kanefmu: error: unknown command '%s'\n", cmd);
  usage(stderr);
  return EXIT_USAGE;
}
