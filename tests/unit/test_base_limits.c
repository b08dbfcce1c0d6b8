/* the generator's one out-of-memory policy (src/base/base.c, issue 10): a memory limit that
 * arenas and text buffers respect, failures that are kept and reported, never an abort.
 * (Kept apart from a test_base_base.c of the rest of base.c.) */
#include <string.h>

#include "base/base.h"
#include "check.h"

static void test_arena_limit(void) {
  base_set_memory_limit((size_t)8 << 20);
  CHECK(base_memory_limit() == (size_t)8 << 20);
  CHECK(!base_memory_exhausted());
  size_t in_use0 = base_memory_in_use();
  base_arena a;
  base_arena_init(&a);
  int got = 0;
  for (int k = 0; k < 100; k++)
    if (base_arena_alloc(&a, (size_t)1 << 20)) got++;
  /* 1 MiB blocks of the 8 MiB: at most 8, and the one past the limit is refused, not aborted */
  CHECK(got >= 6 && got <= 8);
  CHECK(base_memory_exhausted());
  CHECK(base_memory_in_use() <= (size_t)8 << 20);
  CHECK(strcmp(base_oom_message(),
               "memory limit of 8 MiB reached (KANEFMU_MEMORY_LIMIT sets it)") == 0);
  /* a request of more than the limit at once, and one whose size overflows */
  CHECK(base_arena_alloc(&a, (size_t)64 << 20) == NULL);
  CHECK(base_arena_alloc(&a, SIZE_MAX - 3) == NULL);
  base_arena_free(&a);
  CHECK(base_memory_in_use() == in_use0);
  /* freed memory is there again */
  base_set_memory_limit((size_t)8 << 20);
  base_arena_init(&a);
  CHECK(base_arena_alloc(&a, (size_t)4 << 20) != NULL);
  CHECK(!base_memory_exhausted());
  base_arena_free(&a);
}

static void test_buffer_limit(void) {
  base_set_memory_limit((size_t)1 << 20);
  base_buf b = {0};
  char chunk[1001];
  memset(chunk, 'x', 1000);
  chunk[1000] = 0;
  for (int k = 0; k < 2000; k++) base_buf_puts(&b, chunk); /* 2 MB into a 1 MiB budget */
  CHECK(b.failed);
  CHECK(b.len < (size_t)1 << 20 && b.len % 1000 == 0); /* whole writes kept, none cut */
  size_t len = b.len;
  base_buf_putc(&b, 'y');
  base_buf_printf(&b, "%d", 42);
  CHECK(b.len == len); /* later writes ignored */
  CHECK(b.data[len] == 0);
  base_buf_free(&b);
  CHECK(!b.failed && !b.data);
  CHECK(base_memory_in_use() == 0);
  /* within the budget nothing fails */
  base_set_memory_limit((size_t)1 << 20);
  base_buf_printf(&b, "%s-%d", "ok", 7);
  CHECK(!b.failed && strcmp(b.data, "ok-7") == 0);
  base_buf_free(&b);
}

static void test_default_limit(void) {
  base_set_memory_limit(0);
  CHECK(base_memory_limit() == (size_t)KANEFMU_DEFAULT_MEMORY_MIB << 20 ||
        getenv("KANEFMU_MEMORY_LIMIT") != NULL);
}

int main(void) {
  test_arena_limit();
  test_buffer_limit();
  test_default_limit();
  CHECK_DONE();
}
