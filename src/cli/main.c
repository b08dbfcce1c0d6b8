/* kanefmu: the command line */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "emit/cgen.h"
#include "emit/docs.h"
#include "emit/modeldesc.h"
#include "fmu/build.h"
#include "mb/mb.h"
#include "model/model.h"

static void usage(FILE* f) {
  fprintf(f,
          "usage: kanefmu <command> MODEL [options]\n"
          "\n"
          "commands:\n"
          "  build MODEL -o NAME.fmu   an FMI 2.0 FMU (Model Exchange and Co-Simulation)\n"
          "        [--cflags 'FLAGS']  extra compiler flags, e.g. '-march=native -ffp-contract=fast'\n"
          "  eqs MODEL [-o DIR]        the generated C (DIR/model.c) and a listing of the\n"
          "                            equations (DIR/equations.txt); DIR defaults to .\n"
          "  stats MODEL               one line of JSON: sizes, operation counts, timing\n"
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
  const char* cflags; /* build --cflags: extra compiler arguments, split at blanks */
} args;

static int parse_args(int argc, char** argv, args* a) {
  memset(a, 0, sizeof *a);
  for (int i = 2; i < argc; i++) {
    if (!strcmp(argv[i], "-o") && i + 1 < argc) {
      a->out = argv[++i];
    } else if (!strcmp(argv[i], "--cflags") && i + 1 < argc && !strcmp(argv[1], "build")) {
      a->cflags = argv[++i];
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
  printf("\"generation_ms\": %.3f}\n", ms);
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
  if (!rc) {
    mb_listing(&listing, s);
    emit_docs_write(&doc, &t, listing.data);
    fmu_input in;
    memset(&in, 0, sizeof in);
    in.model_identifier = t.model_identifier;
    in.model_c = code.data;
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
    if (!rc) rc = fmu_build(a->out, &d, &in) != BASE_OK;
    free(words);
  }
  base_buf_free(&code);
  base_buf_free(&md);
  base_buf_free(&doc);
  base_buf_free(&listing);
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
