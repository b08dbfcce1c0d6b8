/* fmu/build: from generated model code and modelDescription.xml to an .fmu file on disk.
 *
 * The shared library is compiled by running the one command line of templates/build-recipe.txt
 * (read at run time, placeholders filled in), in a private temporary directory. The archive is
 * written beside the output as <out>.tmp-XXXXXX and renamed onto it only when complete, so a
 * failed build leaves neither the output nor any temporary file behind.
 */
#ifndef KF_FMU_BUILD_H
#define KF_FMU_BUILD_H

#include "base/base.h"

typedef struct {
  const char* model_identifier;  /* a C identifier: binaries/linux64/<id>.so */
  const char* model_c;           /* the generated model.c */
  const char* model_h;           /* the generated model.h beside it, NULL if none */
  const char* model_description; /* modelDescription.xml */
  const char* documentation;     /* documentation/index.html, NULL if none */
  /* everything below may be left 0 */
  const char* templates_dir; /* NULL: $KANEFMU_TEMPLATES, else <exe>/../share/kanefmu/templates */
  const char* cc;            /* NULL: $CC, else "cc" (split at blanks, as make does) */
  const char* const* cflags; /* extra compiler arguments for the recipe's {cflags} */
  int ncflags;
  int model_parts; /* > 1: model.c is compiled in this many parts (-DKF_PART=1..n), see
                    * emit/cgen.h; 0 or 1: in one */
  /* progress (may be NULL): (ctx, "compile" | "zip", ms) when a stage is done; (ctx, "slow", -1)
   * once when the compiler has run for more than 10 s */
  void (*progress)(void* ctx, const char* stage, double ms);
  void* progress_ctx;
  long long mtime; /* time of the archive entries in s since 1970; 0 with mtime_set 0: */
  int mtime_set;   /* ...SOURCE_DATE_EPOCH if set, else now */
} fmu_input;

/* builds the FMU at out_path. Errors (with the compiler's messages) go to diags. SIGINT, SIGTERM
 * and SIGHUP during the build stop the compiler (its whole process group), remove every temporary
 * file and directory, and are then raised again with the handlers the caller had. */
base_code fmu_build(const char* out_path, base_diags* diags, const fmu_input* in);

/* the C files the recipe compiles, as named in the FMU's sources/ (the runtime's kf_rt_*.c, then
 * model.c), for <SourceFiles>; malloc'd (fmu_recipe_free), returns the count or -1 with an error */
int fmu_source_files(char*** files, base_diags* diags, const fmu_input* in);

/* where the recipe and the runtime sources are: in->templates_dir, $KANEFMU_TEMPLATES or
 * <exe>/../share/kanefmu/templates (installed, or the build tree's link); NULL if none is there */
const char* fmu_templates_dir(const fmu_input* in);

/* the recipe's command line with placeholders filled in (tests, and the README in sources/).
 * `vals` holds name=value pairs for {name}, e.g. {"cc", "gcc", "output", "x.so", NULL}.
 * args receives malloc'd strings; returns the count or -1 with an error in diags. */
int fmu_recipe_expand(char*** args, base_diags* diags, const char* recipe_text,
                      const char* const* vals, const char* const* cflags, int ncflags);
void fmu_recipe_free(char** args, int n);

#endif
