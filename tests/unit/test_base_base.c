/* base: the arena (alignment, zeroing, blocks large and small), diagnostics (counting and the
 * compiler-style lines), the text buffer (growth, formatting) and base_buf_double, whose text
 * must read back as the same double (checked with strtod on many values) */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/base.h"
#include "check.h"

static void test_arena(void) {
  base_arena a;
  base_arena_init(&a);
  /* many small pieces and a few large ones, each aligned, zeroed and not overlapping */
  enum { N = 5000 };
  unsigned char* p[N];
  size_t sz[N];
  uint64_t r = 99;
  for (int i = 0; i < N; i++) {
    r = r * 6364136223846793005ull + 1442695040888963407ull;
    sz[i] = i % 997 == 0 ? (size_t)(600000 + r % 900000) : (size_t)(1 + (r >> 33) % 200);
    p[i] = base_arena_alloc(&a, sz[i]);
    CHECK(p[i] != NULL);
    if (!p[i]) return;
    CHECK(((uintptr_t)p[i] & 15) == 0);
    size_t nonzero = 0;
    for (size_t k = 0; k < sz[i]; k++) nonzero += p[i][k] != 0;
    CHECK(nonzero == 0);
    memset(p[i], (int)(i & 0xff) | 1, sz[i]);
  }
  /* every piece still holds its own fill: nothing was handed out twice */
  int intact = 1;
  for (int i = 0; i < N; i++)
    for (size_t k = 0; k < sz[i]; k++)
      if (p[i][k] != (unsigned char)((i & 0xff) | 1)) intact = 0;
  CHECK(intact);
  size_t want = 0;
  for (int i = 0; i < N; i++) want += (sz[i] + 15) & ~(size_t)15;
  CHECK(a.used_bytes == want);
  CHECK(a.reserved_bytes >= a.used_bytes);
  char* s = base_arena_strdup(&a, "kane");
  CHECK(s && strcmp(s, "kane") == 0);
  base_arena_free(&a);
  CHECK(a.head == NULL && a.used_bytes == 0);
  /* an arena is reusable after free */
  CHECK(base_arena_alloc(&a, 8) != NULL);
  base_arena_free(&a);
}

static void test_diags(void) {
  base_diags d = {0};
  CHECK(base_error(&d, BASE_ERR_NAME, (base_loc){"m.xml", 3, 7}, "unknown name '%s'", "q") ==
        BASE_ERR_NAME);
  base_warning(&d, (base_loc){"m.xml", 4, 0}, "odd inertia");
  base_error(&d, BASE_ERR_IO, (base_loc){"out.fmu", 0, 0}, "cannot write");
  base_error(&d, BASE_ERR_LIMIT, (base_loc){NULL, 0, 0}, "%d bodies", 40);
  for (int i = 0; i < 20; i++) base_warning(&d, (base_loc){NULL, 0, 0}, "w%d", i);
  CHECK(d.n == 24 && d.nerrors == 3);
  CHECK(d.items[0].code == BASE_ERR_NAME && !d.items[0].is_warning);
  CHECK(d.items[1].is_warning);
  CHECK(strcmp(d.items[23].msg, "w19") == 0);
  /* a message longer than the record is cut, not overrun */
  char big[2000];
  memset(big, 'x', sizeof big - 1);
  big[sizeof big - 1] = 0;
  base_error(&d, BASE_ERR_INPUT, (base_loc){NULL, 0, 0}, "%s", big);
  CHECK(strlen(d.items[24].msg) == sizeof d.items[24].msg - 1);

  char* text = NULL;
  size_t len = 0;
  FILE* f = open_memstream(&text, &len);
  CHECK(f != NULL);
  if (!f) return;
  base_diags_print(&d, f);
  fclose(f);
  CHECK(strstr(text, "m.xml:3:7: error: unknown name 'q'\n") == text);
  CHECK(strstr(text, "\nm.xml:4:1: warning: odd inertia\n") != NULL);
  CHECK(strstr(text, "\nout.fmu: error: cannot write\n") != NULL);
  CHECK(strstr(text, "\nkanefmu: error: 40 bodies\n") != NULL);
  free(text);
  base_diags_free(&d);
  CHECK(d.n == 0 && d.items == NULL);
  /* no list: nothing recorded, the code still returned */
  CHECK(base_error(NULL, BASE_ERR_MATH, (base_loc){NULL, 0, 0}, "x") == BASE_ERR_MATH);
}

static void test_buf(void) {
  base_buf b = {0};
  for (int i = 0; i < 3000; i++) base_buf_printf(&b, "%d,", i);
  base_buf_putc(&b, '!');
  base_buf_puts(&b, "end");
  /* the same text built independently */
  char* want = malloc(20000);
  size_t n = 0;
  for (int i = 0; i < 3000; i++) n += (size_t)sprintf(want + n, "%d,", i);
  n += (size_t)sprintf(want + n, "!end");
  CHECK(b.len == n && strlen(b.data) == n && memcmp(b.data, want, n) == 0);
  free(want);
  base_buf_free(&b);
  CHECK(b.data == NULL && b.len == 0);
  base_buf_putc(&b, 'a');
  CHECK(b.len == 1 && strcmp(b.data, "a") == 0);
  base_buf_free(&b);
}

/* the shortest of %.15g, %.16g, %.17g that reads back exactly; integers as "n.0" */
static void test_double(void) {
  struct {
    double v;
    const char* text;
  } fixed[] = {{0.0, "0.0"}, {1.0, "1.0"}, {-3.0, "-3.0"}, {0.1, "0.1"}, {1e-8, "1e-08"},
               {2.5e20, "2.5e+20"}, {1.0 / 3.0, "0.3333333333333333"}};
  for (size_t i = 0; i < sizeof fixed / sizeof *fixed; i++) {
    base_buf b = {0};
    base_buf_double(&b, fixed[i].v);
    if (strcmp(b.data, fixed[i].text) != 0) fprintf(stderr, "  %s != %s\n", b.data, fixed[i].text);
    CHECK(strcmp(b.data, fixed[i].text) == 0);
    base_buf_free(&b);
  }
  uint64_t r = 7;
  int exact = 1;
  for (int i = 0; i < 20000; i++) {
    r = r * 6364136223846793005ull + 1442695040888963407ull;
    uint64_t bits = r;
    double v;
    memcpy(&v, &bits, sizeof v);
    if (!isfinite(v)) continue;
    base_buf b = {0};
    base_buf_double(&b, v);
    if (strtod(b.data, NULL) != v || strlen(b.data) > 24) exact = 0;
    base_buf_free(&b);
  }
  CHECK(exact);
}

static void test_hash(void) {
  const char* s = "kanefmu";
  CHECK(base_hash_bytes(s, 7, 0) == base_hash_bytes(s, 7, 0));
  CHECK(base_hash_bytes(s, 7, 0) != base_hash_bytes(s, 7, 1));
  CHECK(base_hash_bytes(s, 7, 0) != base_hash_bytes(s, 6, 0));
  /* FNV-1a of the empty input is its offset basis */
  CHECK(base_hash_bytes("", 0, 0) == 1469598103934665603ull);
  double t0 = base_now_ms(), t1 = base_now_ms();
  CHECK(t1 >= t0 && t0 > 0);
}

int main(void) {
  test_arena();
  test_diags();
  test_buf();
  test_double();
  test_hash();
  CHECK_DONE();
}
