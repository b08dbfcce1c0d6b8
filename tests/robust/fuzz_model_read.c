/* fuzz_model_read.c -- libFuzzer target of the model reader (src/model) and, for what it accepts,
 * the formalism (src/mb) and the emitter of the generated C (src/emit/cgen.c). Any input must end
 * in a model or in error records, never in a crash, a sanitizer report, a leak or a hang; a
 * refusal must carry a place. The memory limit keeps one input's generation small.
 *
 * Run (the sanitizer tree of scripts/test.sh, configured with clang):
 *   build-asan/tests/robust/fuzz_model_read -max_len=4096 OUT/ tests/robust/seeds/model
 *       tests/cli/corpus */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "emit/cgen.h"
#include "emit/vartable.h"
#include "mb/mb.h"
#include "model/model.h"

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 1 << 16) return 0;
  base_set_memory_limit((size_t)64 << 20);
  char* text = malloc(size + 1);
  if (!text) return 0;
  memcpy(text, data, size);
  text[size] = 0;
  base_diags d = {0};
  mdl_model* m = mdl_read_string(text, "fuzz.xml", &d);
  if (!m) {
    /* every error names at least the file */
    for (int i = 0; i < d.n; i++)
      if (!d.items[i].is_warning && !d.items[i].loc.file) abort();
  } else {
    mb_system* s = mb_formulate(m, &d);
    if (s) {
      base_arena arena;
      base_arena_init(&arena);
      emit_vartable t;
      emit_vartable_for_model(&t, &arena, s, "fuzz");
      base_buf code = {0};
      char guid[39];
      emit_cgen_stats st;
      if (emit_model_c(&code, &d, s, &t, guid, &st) == BASE_OK && (code.failed || !code.data))
        abort(); /* success with no code would be a silent truncation */
      base_buf_free(&code);
      base_arena_free(&arena);
      mb_free(s);
    }
    mdl_free(m);
  }
  base_diags_free(&d);
  free(text);
  return 0;
}
