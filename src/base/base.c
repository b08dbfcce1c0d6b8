#define _POSIX_C_SOURCE 200809L
#include "base/base.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* ---- memory budget ---- */
static size_t mem_in_use, mem_limit;
static int mem_refused;
static char mem_msg[120];

void base_set_memory_limit(size_t bytes) {
  mem_limit = bytes;
  mem_refused = 0;
}

size_t base_memory_limit(void) {
  if (!mem_limit) {
    const char* e = getenv("KANEFMU_MEMORY_LIMIT");
    char* end = NULL;
    double mib = e ? strtod(e, &end) : 0.0;
    if (!(e && end != e && *end == 0 && mib >= 1.0 && mib < 1e12)) mib = KANEFMU_DEFAULT_MEMORY_MIB;
    mem_limit = (size_t)(mib * 1048576.0);
  }
  return mem_limit;
}

size_t base_memory_in_use(void) { return mem_in_use; }
int base_memory_exhausted(void) { return mem_refused; }

const char* base_oom_message(void) {
  if (mem_refused == 2)
    snprintf(mem_msg, sizeof mem_msg, "memory limit of %zu MiB reached (KANEFMU_MEMORY_LIMIT sets it)",
             base_memory_limit() / 1048576);
  else
    snprintf(mem_msg, sizeof mem_msg, "out of memory");
  return mem_msg;
}

/* malloc/realloc within the budget: `old` bytes become `size` */
static void* mem_realloc(void* p, size_t old, size_t size) {
  if (size > old && (size - old > base_memory_limit() || mem_in_use + (size - old) > base_memory_limit())) {
    mem_refused = 2;
    return NULL;
  }
  void* q = realloc(p, size);
  if (!q) {
    if (!mem_refused) mem_refused = 1;
    return NULL;
  }
  mem_in_use = mem_in_use - old + size;
  return q;
}

static void mem_free(void* p, size_t size) {
  if (!p) return;
  free(p);
  mem_in_use -= size < mem_in_use ? size : mem_in_use;
}

static size_t counted_bytes(size_t n, size_t size) {
  size_t b = n * size;
  return b > 0 ? b : 1;
}

void* base_calloc_counted(size_t n, size_t size) {
  if (size && n > SIZE_MAX / size) return NULL;
  void* p = mem_realloc(NULL, 0, counted_bytes(n, size));
  if (p) memset(p, 0, counted_bytes(n, size));
  return p;
}

void base_free_counted(void* p, size_t n, size_t size) { mem_free(p, counted_bytes(n, size)); }

/* ---- arena ---- */
struct base_arena_block {
  base_arena_block* next;
  size_t size, used;
  _Alignas(16) unsigned char data[];
};

void base_arena_init(base_arena* a) { memset(a, 0, sizeof *a); }

void base_arena_free(base_arena* a) {
  base_arena_block* b = a->head;
  while (b) {
    base_arena_block* n = b->next;
    mem_free(b, sizeof *b + b->size);
    b = n;
  }
  memset(a, 0, sizeof *a);
}

void* base_arena_alloc(base_arena* a, size_t size) {
  if (size > SIZE_MAX - 15) return NULL;
  size = (size + 15) & ~(size_t)15;
  base_arena_block* b = a->head;
  if (!b || b->size - b->used < size) {
    size_t bs = 1 << 20;
    if (size > bs / 4) bs = size;
    if (bs > SIZE_MAX - sizeof *b) return NULL;
    b = mem_realloc(NULL, 0, sizeof *b + bs);
    if (!b) return NULL;
    b->size = bs;
    b->used = 0;
    /* a big block goes behind the current one so the current one keeps filling */
    if (a->head && bs == size) {
      b->next = a->head->next;
      a->head->next = b;
    } else {
      b->next = a->head;
      a->head = b;
    }
    a->reserved_bytes += bs;
  }
  void* p = b->data + b->used;
  b->used += size;
  a->used_bytes += size;
  memset(p, 0, size);
  return p;
}

char* base_arena_strdup(base_arena* a, const char* s) {
  size_t n = strlen(s) + 1;
  char* p = base_arena_alloc(a, n);
  if (p) memcpy(p, s, n);
  return p;
}

/* ---- diagnostics ---- */
static void diag_push(base_diags* d, base_code code, int warn, base_loc loc, const char* fmt,
                      va_list ap) {
  if (!d) return;
  if (d->n == d->cap) {
    int cap = d->cap ? 2 * d->cap : 8;
    base_diag* items = realloc(d->items, (size_t)cap * sizeof *items);
    if (!items) return;
    d->items = items;
    d->cap = cap;
  }
  base_diag* g = &d->items[d->n++];
  g->code = code;
  g->is_warning = warn;
  g->loc = loc;
  vsnprintf(g->msg, sizeof g->msg, fmt, ap);
  if (!warn) d->nerrors++;
}

void base_diags_free(base_diags* d) {
  free(d->items);
  memset(d, 0, sizeof *d);
}

base_code base_error(base_diags* d, base_code code, base_loc loc, const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  diag_push(d, code, 0, loc, fmt, ap);
  va_end(ap);
  return code;
}

void base_warning(base_diags* d, base_loc loc, const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  diag_push(d, BASE_OK, 1, loc, fmt, ap);
  va_end(ap);
}

void base_diags_print(const base_diags* d, void* file) {
  FILE* f = file;
  for (int i = 0; i < d->n; i++) {
    const base_diag* g = &d->items[i];
    const char* kind = g->is_warning ? "warning" : "error";
    if (g->loc.file && g->loc.line > 0)
      fprintf(f, "%s:%d:%d: %s: %s\n", g->loc.file, g->loc.line, g->loc.col > 0 ? g->loc.col : 1,
              kind, g->msg);
    else if (g->loc.file)
      fprintf(f, "%s: %s: %s\n", g->loc.file, kind, g->msg);
    else
      fprintf(f, "kanefmu: %s: %s\n", kind, g->msg);
  }
}

/* ---- buffer ---- */
/* room for `extra` more bytes and the NUL; 0 (and failed set) when there is none */
static int buf_reserve(base_buf* b, size_t extra) {
  if (b->failed) return 0;
  if (extra < SIZE_MAX / 4 - b->len && b->len + extra + 1 <= b->cap) return 1;
  size_t cap = b->cap ? b->cap : 256;
  while (extra < SIZE_MAX / 4 - b->len && cap < b->len + extra + 1) cap *= 2;
  char* d = extra < SIZE_MAX / 4 - b->len ? mem_realloc(b->data, b->cap, cap) : NULL;
  if (!d) {
    b->failed = 1;
    return 0;
  }
  b->data = d;
  b->cap = cap;
  return 1;
}

void base_buf_free(base_buf* b) {
  mem_free(b->data, b->cap);
  memset(b, 0, sizeof *b);
}

void base_buf_puts(base_buf* b, const char* s) {
  size_t n = strlen(s);
  if (!buf_reserve(b, n)) return;
  memcpy(b->data + b->len, s, n + 1);
  b->len += n;
}

void base_buf_putc(base_buf* b, char c) {
  if (!buf_reserve(b, 1)) return;
  b->data[b->len++] = c;
  b->data[b->len] = 0;
}

void base_buf_vprintf(base_buf* b, const char* fmt, va_list ap) {
  va_list ap2;
  va_copy(ap2, ap);
  int n = vsnprintf(NULL, 0, fmt, ap2);
  va_end(ap2);
  if (n < 0) {
    b->failed = 1;
    return;
  }
  if (!buf_reserve(b, (size_t)n)) return;
  vsnprintf(b->data + b->len, (size_t)n + 1, fmt, ap);
  b->len += (size_t)n;
}

void base_buf_printf(base_buf* b, const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  base_buf_vprintf(b, fmt, ap);
  va_end(ap);
}

void base_buf_double(base_buf* b, double v) {
  char s[40];
  if (v == floor(v) && fabs(v) < 1e15) {
    snprintf(s, sizeof s, "%.1f", v);
  } else {
    for (int prec = 15; prec <= 17; prec++) {
      snprintf(s, sizeof s, "%.*g", prec, v);
      if (strtod(s, NULL) == v) break;
    }
  }
  base_buf_puts(b, s);
}

/* ---- hashing (FNV-1a, then mixed) ---- */
uint64_t base_hash_bytes(const void* data, size_t n, uint64_t seed) {
  const unsigned char* p = data;
  uint64_t h = 1469598103934665603ull ^ seed;
  for (size_t i = 0; i < n; i++) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
  return h;
}

double base_now_ms(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec * 1e3 + (double)ts.tv_nsec * 1e-6;
}
