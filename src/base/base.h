/* base: arena allocation, error records, growable text buffer. Everything above uses these. */
#ifndef KF_BASE_H
#define KF_BASE_H

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

/* ---- memory: one policy for the whole generator ----
 * Nothing aborts and nothing is cut short in silence. Every arena block and every text buffer
 * counts against one process-wide limit (default KANEFMU_DEFAULT_MEMORY_MIB, or the environment
 * variable KANEFMU_MEMORY_LIMIT in MiB). An allocation over the limit, or one the system refuses,
 * gives NULL (arena) or marks the buffer failed (base_buf.failed); the object that hit it keeps the
 * failure (sym_ctx, vec_sys: their error text) and the stage that owns it reports one error
 * through base_diags at its boundary, with base_oom_message() naming the limit. The generator is
 * single-threaded; these counters are not meant for the FMU runtime (templates/ has its own). */
#define KANEFMU_DEFAULT_MEMORY_MIB 4096
/* bytes; 0 restores the default (or the environment's) */
void base_set_memory_limit(size_t bytes);
size_t base_memory_limit(void);
size_t base_memory_in_use(void);
/* whether an allocation has been refused since the last base_set_memory_limit */
int base_memory_exhausted(void);
/* "memory limit of 4096 MiB reached (KANEFMU_MEMORY_LIMIT sets it)" or "out of memory" */
const char* base_oom_message(void);
/* zeroed n x size bytes counted against the limit (the large tables of sym and mb); NULL when
 * refused. Freed with the same n and size. */
void* base_calloc_counted(size_t n, size_t size);
void base_free_counted(void* p, size_t n, size_t size);

/* ---- arena: bump allocation, freed all at once ---- */
typedef struct base_arena_block base_arena_block;
typedef struct {
  base_arena_block* head;
  size_t used_bytes; /* total handed out, for benchmarks */
  size_t reserved_bytes;
} base_arena;

void base_arena_init(base_arena* a);
void base_arena_free(base_arena* a);
/* zeroed, 16-byte aligned; NULL when the memory limit is reached or the system is out of memory */
void* base_arena_alloc(base_arena* a, size_t size);
char* base_arena_strdup(base_arena* a, const char* s);

/* ---- source locations and error records ---- */
typedef struct {
  const char* file; /* NULL when the error has no place (e.g. an internal limit) */
  int line, col;    /* 1-based; 0 when unknown */
} base_loc;

typedef enum { BASE_OK = 0, BASE_ERR_INPUT, BASE_ERR_MATH, BASE_ERR_NAME, BASE_ERR_TYPE,
               BASE_ERR_IO, BASE_ERR_LIMIT, BASE_ERR_MEMORY } base_code;

/* a list of diagnostics: errors stop a stage, warnings do not */
typedef struct {
  base_code code;
  int is_warning;
  base_loc loc;
  char msg[512];
} base_diag;

typedef struct {
  base_diag* items;
  int n, cap;
  int nerrors;
} base_diags;

void base_diags_free(base_diags* d);
/* records an error (or warning) and returns the code, so callers can `return base_error(...)` */
base_code base_error(base_diags* d, base_code code, base_loc loc, const char* fmt, ...)
    __attribute__((format(printf, 4, 5)));
void base_warning(base_diags* d, base_loc loc, const char* fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* prints `file:line:col: error: msg` lines, as compilers do */
void base_diags_print(const base_diags* d, void* file /* FILE* */);

/* ---- growable text buffer ---- */
/* after a failed allocation the buffer keeps what it had, ignores every later write and has
 * failed set: the writer checks it once, at its stage's boundary */
typedef struct {
  char* data;
  size_t len, cap;
  int failed;
} base_buf;

void base_buf_free(base_buf* b);
void base_buf_puts(base_buf* b, const char* s);
void base_buf_putc(base_buf* b, char c);
void base_buf_printf(base_buf* b, const char* fmt, ...) __attribute__((format(printf, 2, 3)));
void base_buf_vprintf(base_buf* b, const char* fmt, va_list ap);
/* shortest text that reads back as the same double ("%.17g" trimmed) */
void base_buf_double(base_buf* b, double v);

/* ---- hashing ---- */
uint64_t base_hash_bytes(const void* data, size_t n, uint64_t seed);
static inline uint64_t base_hash_mix(uint64_t h, uint64_t v) {
  h ^= v + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
  return h;
}

/* ---- time, for generation_ms ---- */
double base_now_ms(void);

#endif
