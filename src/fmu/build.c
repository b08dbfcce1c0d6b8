#define _XOPEN_SOURCE 700
#include "fmu/build.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "fmu/zip.h"

static const base_loc nowhere = {0};

/* ---- small helpers ---- */
static char* str_printf(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
static char* str_printf(const char* fmt, ...) {
  base_buf b = {0};
  va_list ap;
  va_start(ap, fmt);
  base_buf_vprintf(&b, fmt, ap);
  va_end(ap);
  return b.data; /* malloc'd by the buffer */
}

static int file_exists(const char* path) {
  struct stat st;
  return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

static int is_c_identifier(const char* s) {
  if (!s || !(isalpha((unsigned char)*s) || *s == '_')) return 0;
  for (; *s; s++)
    if (!(isalnum((unsigned char)*s) || *s == '_')) return 0;
  return 1;
}

/* kanefmu at <prefix>/bin (installed) or <build>/src (the build tree, where CMake links
 * <build>/share/kanefmu to the sources) finds <exe>/../share/kanefmu/templates: one rule, and no
 * path of the source tree is built into the tool */
static const char* installed_templates(void) {
  static char dir[4096];
  static int done;
  if (done) return dir[0] ? dir : NULL;
  done = 1;
  char exe[2048];
  ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n <= 0) return NULL;
  exe[n] = 0;
  char* slash = strrchr(exe, '/');
  if (!slash) return NULL;
  *slash = 0;
  snprintf(dir, sizeof dir, "%s/../share/kanefmu/templates", exe);
  char probe[4200];
  snprintf(probe, sizeof probe, "%s/build-recipe.txt", dir);
  if (access(probe, R_OK) != 0) dir[0] = 0;
  return dir[0] ? dir : NULL;
}

const char* fmu_templates_dir(const fmu_input* in) {
  if (in && in->templates_dir) return in->templates_dir;
  const char* e = getenv("KANEFMU_TEMPLATES");
  if (e && *e) return e;
  return installed_templates();
}

/* first directory d of the list for which d/probe exists; env overrides */
static const char* find_dir(const char* env, const char* const* dirs, const char* probe) {
  const char* e = getenv(env);
  if (e && *e) return e;
  for (int i = 0; dirs[i]; i++) {
    char* p = str_printf("%s/%s", dirs[i], probe);
    int ok = p && file_exists(p);
    free(p);
    if (ok) return dirs[i];
  }
  return NULL;
}

/* ---- the recipe ---- */
void fmu_recipe_free(char** args, int n) {
  for (int i = 0; i < n; i++) free(args[i]);
  free(args);
}

typedef struct {
  char** v;
  int n, cap;
} argv_list;

static int argv_push(argv_list* a, char* s) {
  if (!s) return 0;
  if (a->n + 2 > a->cap) {
    int cap = a->cap ? 2 * a->cap : 32;
    char** v = realloc(a->v, (size_t)cap * sizeof *v);
    if (!v) {
      free(s);
      return 0;
    }
    a->v = v;
    a->cap = cap;
  }
  a->v[a->n++] = s;
  a->v[a->n] = NULL;
  return 1;
}

static const char* lookup(const char* const* vals, const char* name, size_t n) {
  for (int i = 0; vals[i] && vals[i + 1]; i += 2)
    if (strlen(vals[i]) == n && memcmp(vals[i], name, n) == 0) return vals[i + 1];
  return NULL;
}

/* the one line that is neither blank nor a comment */
static base_code recipe_line(const char** line, size_t* len, base_diags* diags, const char* text) {
  *line = NULL;
  for (const char* p = text; *p;) {
    const char* e = strchr(p, '\n');
    size_t n = e ? (size_t)(e - p) : strlen(p);
    const char* q = p;
    while (q < p + n && isspace((unsigned char)*q)) q++;
    if (q < p + n && *q != '#') {
      if (*line)
        return base_error(diags, BASE_ERR_INPUT, nowhere,
                          "build recipe: more than one command line");
      *line = p;
      *len = n;
    }
    p += n + (e != NULL);
  }
  if (!*line) return base_error(diags, BASE_ERR_INPUT, nowhere, "build recipe: no command line");
  return BASE_OK;
}

int fmu_recipe_expand(char*** args, base_diags* diags, const char* recipe_text,
                      const char* const* vals, const char* const* cflags, int ncflags) {
  *args = NULL;
  const char* line;
  size_t len = 0;
  if (recipe_line(&line, &len, diags, recipe_text) != BASE_OK) return -1;
  argv_list a = {0};
  const char* end = line + len;
  for (const char* p = line; p < end;) {
    while (p < end && isspace((unsigned char)*p)) p++;
    if (p >= end) break;
    const char* w = p;
    while (p < end && !isspace((unsigned char)*p)) p++;
    size_t wn = (size_t)(p - w);
    /* whole-argument placeholders that become several arguments */
    if (wn == 8 && memcmp(w, "{cflags}", 8) == 0) {
      for (int i = 0; i < ncflags; i++)
        if (!argv_push(&a, str_printf("%s", cflags[i]))) goto oom;
      continue;
    }
    if (wn == 4 && memcmp(w, "{cc}", 4) == 0) {
      const char* cc = lookup(vals, "cc", 2);
      if (!cc || !*cc) {
        base_error(diags, BASE_ERR_INPUT, nowhere, "build recipe: no value for {cc}");
        goto fail;
      }
      for (const char* c = cc; *c;) {
        while (*c && isspace((unsigned char)*c)) c++;
        const char* s = c;
        while (*c && !isspace((unsigned char)*c)) c++;
        if (c > s && !argv_push(&a, str_printf("%.*s", (int)(c - s), s))) goto oom;
      }
      continue;
    }
    base_buf b = {0};
    for (const char* q = w; q < p;) {
      if (*q == '{') {
        const char* close = memchr(q, '}', (size_t)(p - q));
        const char* v = close ? lookup(vals, q + 1, (size_t)(close - q - 1)) : NULL;
        if (!v) {
          base_error(diags, BASE_ERR_INPUT, nowhere, "build recipe: unknown placeholder in '%.*s'",
                     (int)wn, w);
          base_buf_free(&b);
          goto fail;
        }
        base_buf_puts(&b, v);
        q = close + 1;
      } else {
        base_buf_putc(&b, *q++);
      }
    }
    if (!argv_push(&a, b.data)) goto oom;
  }
  if (a.n == 0) {
    base_error(diags, BASE_ERR_INPUT, nowhere, "build recipe: empty command");
    goto fail;
  }
  *args = a.v;
  return a.n;
oom:
  base_error(diags, BASE_ERR_MEMORY, nowhere, "out of memory");
fail:
  fmu_recipe_free(a.v, a.n);
  return -1;
}

static void sleep_ms(int ms) {
  struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
  while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
  }
}

/* ---- signals: a build stopped by SIGINT/SIGTERM/SIGHUP cleans up first ---- */
static volatile sig_atomic_t stop_signal;
static void on_stop_signal(int sig) { stop_signal = sig; }

/* ---- running the compiler ---- */
/* one child process: argv in its own process group, stdout and stderr into out */
typedef struct {
  char* const* argv;
  base_buf* out;
  pid_t pid;
  int fd;     /* the read end of its output pipe, -1 once at end of file */
  int status; /* exit status; -1 if it did not run */
  int done;
} job;

static int job_start(job* j, const char* dir) {
  int fd[2];
  j->pid = -1;
  j->fd = -1;
  if (pipe(fd) != 0) return -1;
  pid_t pid = fork();
  if (pid < 0) {
    close(fd[0]);
    close(fd[1]);
    return -1;
  }
  if (pid == 0) {
    setpgid(0, 0);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    signal(SIGHUP, SIG_DFL);
    dup2(fd[1], 1);
    dup2(fd[1], 2);
    close(fd[0]);
    close(fd[1]);
    if (chdir(dir) != 0) {
      fprintf(stderr, "cannot enter %s: %s\n", dir, strerror(errno));
      _exit(127);
    }
    /* the compiler's own temporary files go into dir/cc-tmp, which the build empties and
     * removes whatever happens (a compiler killed by a stop signal cannot remove them) */
    setenv("TMPDIR", "cc-tmp", 1);
    execvp(j->argv[0], j->argv);
    fprintf(stderr, "cannot run %s: %s\n", j->argv[0], strerror(errno));
    _exit(127);
  }
  setpgid(pid, pid); /* also here: no window in which a signal finds the child in our group */
  close(fd[1]);
  j->pid = pid;
  j->fd = fd[0];
  return 0;
}

/* SIGTERM first, so that the compiler removes its own temporary files; what is left of the
 * group after 2 s is killed */
static void job_kill(job* j) {
  int status;
  if (j->fd >= 0) close(j->fd);
  j->fd = -1;
  if (j->pid <= 0 || j->done) return;
  kill(-j->pid, SIGTERM);
  for (int i = 0; i < 200 && waitpid(j->pid, &status, WNOHANG) == 0; i++) sleep_ms(10);
  kill(-j->pid, SIGKILL);
  while (waitpid(j->pid, &status, 0) < 0 && errno == EINTR) {
  }
  for (int i = 0; i < 200 && kill(-j->pid, 0) == 0; i++) sleep_ms(10); /* the rest of the group */
  j->done = 1;
}

static void job_reap(job* j) {
  int status;
  close(j->fd);
  j->fd = -1;
  pid_t r;
  while ((r = waitpid(j->pid, &status, 0)) < 0 && errno == EINTR) {
  }
  j->done = 1;
  if (r < 0)
    j->status = -1;
  else if (WIFEXITED(status))
    j->status = WEXITSTATUS(status);
  else
    j->status = 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

/* the number of compilers run at once: KANEFMU_JOBS, else the processors online */
static int build_jobs(void) {
  const char* e = getenv("KANEFMU_JOBS");
  if (e && *e) {
    char* end;
    long v = strtol(e, &end, 10);
    if (*end == 0 && v >= 1 && v <= 256) return (int)v;
  }
  long n = sysconf(_SC_NPROCESSORS_ONLN);
  return n >= 1 ? (n > 64 ? 64 : (int)n) : 1;
}

/* runs the n jobs, at most maxpar at a time, in the order given, collecting each one's output;
 * their statuses are in js[i].status. Returns 0, -1 when one did not start (the others are
 * stopped), or -2 when a stop signal came (all are killed). */
static int run_jobs(job* js, int n, int maxpar, const char* dir, const fmu_input* in) {
  int next = 0, running = 0, rc = 0;
  double t0 = base_now_ms();
  int slow_said = 0;
  char chunk[4096];
  for (int i = 0; i < n; i++) {
    js[i].pid = -1;
    js[i].fd = -1;
    js[i].status = -1;
    js[i].done = 0;
  }
  while (next < n || running > 0) {
    if (stop_signal) {
      rc = -2;
      break;
    }
    while (next < n && running < maxpar) {
      if (job_start(&js[next], dir) != 0) {
        js[next].done = 1;
        rc = -1;
        break;
      }
      next++;
      running++;
    }
    if (rc) break;
    struct pollfd pf[64];
    int who[64], np = 0;
    for (int i = 0; i < next && np < 64; i++)
      if (js[i].fd >= 0) {
        pf[np].fd = js[i].fd;
        pf[np].events = POLLIN;
        pf[np].revents = 0;
        who[np++] = i;
      }
    int pr = poll(pf, (nfds_t)np, 250);
    if (pr < 0 && errno != EINTR) {
      rc = -1;
      break;
    }
    if (!slow_said && in->progress && base_now_ms() - t0 > 10000) {
      slow_said = 1;
      in->progress(in->progress_ctx, "slow", -1);
    }
    for (int k = 0; pr > 0 && k < np; k++) {
      if (!pf[k].revents) continue;
      job* j = &js[who[k]];
      ssize_t got = read(j->fd, chunk, sizeof chunk);
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0) {
        job_reap(j);
        running--;
        continue;
      }
      for (ssize_t i = 0; i < got; i++) base_buf_putc(j->out, chunk[i]);
    }
  }
  if (rc)
    for (int i = 0; i < next; i++) job_kill(&js[i]);
  return rc;
}

/* runs one command (as run_jobs); returns its exit status, -1 if it did not run, -2 when a stop
 * signal came */
static int run(base_buf* output, const char* dir, char* const* argv, const fmu_input* in) {
  job j = {argv, output, -1, -1, -1, 0};
  int rc = run_jobs(&j, 1, 1, dir, in);
  return rc ? rc : j.status;
}

/* compiler messages with the temporary directory taken out of the paths, error lines first */
static char* compiler_messages(const char* out, const char* tmpdir) {
  base_buf clean = {0}, errs = {0}, rest = {0};
  size_t tn = strlen(tmpdir);
  for (const char* p = out ? out : ""; *p;) {
    if (strncmp(p, tmpdir, tn) == 0 && p[tn] == '/') {
      p += tn + 1;
      continue;
    }
    base_buf_putc(&clean, *p++);
  }
  for (const char* p = clean.data ? clean.data : ""; *p;) {
    const char* e = strchr(p, '\n');
    size_t n = e ? (size_t)(e - p) : strlen(p);
    int is_err = 0;
    for (size_t i = 0; i + 6 <= n && !is_err; i++) is_err = memcmp(p + i, "error:", 6) == 0;
    base_buf_printf(is_err ? &errs : &rest, "%.*s\n", (int)n, p);
    p += n + (e != NULL);
  }
  base_buf_puts(&errs, rest.data ? rest.data : "");
  base_buf_free(&clean);
  base_buf_free(&rest);
  return errs.data;
}

/* ---- files in the temporary directory, removed in reverse order at the end ---- */
typedef struct {
  char** paths;
  int n, cap;
} made_list;

static void made_add(made_list* m, char* path) {
  if (!path) return;
  if (m->n == m->cap) {
    int cap = m->cap ? 2 * m->cap : 16;
    char** p = realloc(m->paths, (size_t)cap * sizeof *p);
    if (!p) {
      free(path);
      return;
    }
    m->paths = p;
    m->cap = cap;
  }
  m->paths[m->n++] = path;
}

static void made_remove_all(made_list* m) {
  for (int i = m->n - 1; i >= 0; i--) {
    if (remove(m->paths[i]) != 0 && errno != ENOENT) {
      /* nothing better to do: the caller's error, if any, is the one that matters */
    }
    free(m->paths[i]);
  }
  free(m->paths);
  memset(m, 0, sizeof *m);
}

/* removes the files a directory holds (one level: the compiler's temporaries) */
static void empty_dir(const char* path) {
  DIR* d = opendir(path);
  if (!d) return;
  for (struct dirent* e; (e = readdir(d)) != NULL;) {
    if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
    char* f = str_printf("%s/%s", path, e->d_name);
    if (f) unlink(f);
    free(f);
  }
  closedir(d);
}

static base_code make_dir(made_list* m, base_diags* diags, const char* path) {
  if (mkdir(path, 0755) != 0)
    return base_error(diags, BASE_ERR_IO, nowhere, "%s: cannot create: %s", path, strerror(errno));
  made_add(m, str_printf("%s", path));
  return BASE_OK;
}

static base_code write_text(made_list* m, base_diags* diags, const char* path, const char* text) {
  FILE* f = fopen(path, "wb");
  if (!f)
    return base_error(diags, BASE_ERR_IO, nowhere, "%s: cannot create: %s", path, strerror(errno));
  made_add(m, str_printf("%s", path));
  size_t n = strlen(text);
  int bad = fwrite(text, 1, n, f) != n;
  bad |= fclose(f) != 0;
  if (bad) return base_error(diags, BASE_ERR_IO, nowhere, "%s: cannot write", path);
  return BASE_OK;
}

static int is_source(const char* a) {
  size_t n = strlen(a);
  return a[0] != '-' && n > 2 && strcmp(a + n - 2, ".c") == 0;
}

/* The recipe's one command compiles every source and links them; run as it stands, the compiler
 * takes the sources one after the other. Instead: one `-c` compile per source (the command's
 * arguments before its first source, minus the link's -shared, -o and -Wl, ones, then
 * `-c SOURCE -o objs/K-NAME.o`; the generated model once per part with -DKF_PART=k when it comes
 * in parts), run side by side (build_jobs at a time), the largest first; then the command itself
 * with each source replaced by its objects. The same compiler, flags and order of inputs, so the
 * library is the one the single command makes for a model in one part, and the same whatever
 * the number of jobs. Returns as run(): 0, the
 * failing compiler's exit status, -1 when one did not run, -2 on a stop signal; the messages of
 * the compiles in the recipe's order of the sources, then the link's. */
static int compile_and_link(base_buf* out, const char* tmpdir, char** args, int nargs,
                            const char* model_c, made_list* made, const fmu_input* in) {
  /* the generated model may come in parts: one compile (and object) per part */
  int parts = in->model_parts > 1 ? in->model_parts : 1;
  int nsrc = 0, first = -1;
  for (int i = 0; i < nargs; i++)
    if (is_source(args[i])) {
      if (first < 0) first = i;
      nsrc += strcmp(args[i], model_c) ? 1 : parts;
    }
  int maxpar = build_jobs();
  if (nsrc < 2) return run(out, tmpdir, args, in);

  int status = -1;
  argv_list* cmds = calloc((size_t)nsrc, sizeof *cmds);
  base_buf* outs = calloc((size_t)nsrc, sizeof *outs);
  int* src_of = calloc((size_t)nsrc, sizeof *src_of); /* job k compiles args[src_of[k]] */
  long* size = calloc((size_t)nsrc, sizeof *size);
  int* part_of = calloc((size_t)nsrc, sizeof *part_of); /* 0, or the model's part 1..parts */
  argv_list link = {0};
  char* objdir = str_printf("%s/objs", tmpdir);
  if (!cmds || !outs || !src_of || !size || !part_of || !objdir || mkdir(objdir, 0755) != 0) goto end;
  made_add(made, objdir);
  objdir = NULL;
  for (int i = 0, k = 0; i < nargs; i++) {
    if (!is_source(args[i])) continue;
    struct stat st;
    char* path = args[i][0] == '/' ? str_printf("%s", args[i]) : str_printf("%s/%s", tmpdir, args[i]);
    long sz = path && stat(path, &st) == 0 ? (long)st.st_size : 0;
    free(path);
    int np = strcmp(args[i], model_c) ? 1 : parts;
    for (int p = 0; p < np; p++, k++) {
      src_of[k] = i;
      size[k] = sz / np; /* a part is about its share of the file */
      part_of[k] = np > 1 ? p + 1 : 0;
    }
  }
  /* the largest first (the generated model, as a rule): it bounds the wall time */
  int* order = calloc((size_t)nsrc, sizeof *order);
  if (!order) goto end;
  for (int k = 0; k < nsrc; k++) order[k] = k;
  for (int a = 1; a < nsrc; a++)
    for (int b = a; b > 0 && size[order[b]] > size[order[b - 1]]; b--) {
      int t = order[b];
      order[b] = order[b - 1];
      order[b - 1] = t;
    }
  char** obj = calloc((size_t)nsrc, sizeof *obj);
  if (!obj) {
    free(order);
    goto end;
  }
  int ok = 1;
  for (int k = 0; k < nsrc && ok; k++) {
    const char* src = args[src_of[k]];
    const char* base = strrchr(src, '/');
    base = base ? base + 1 : src;
    obj[k] = part_of[k] ? str_printf("objs/%d-%.*s.part%d.o", k, (int)(strlen(base) - 2), base,
                                     part_of[k])
                        : str_printf("objs/%d-%.*s.o", k, (int)(strlen(base) - 2), base);
    ok = obj[k] != NULL;
    if (ok) made_add(made, str_printf("%s/%s", tmpdir, obj[k]));
    for (int i = 0; i < first && ok; i++) {
      if (!strcmp(args[i], "-shared") || !strncmp(args[i], "-Wl,", 4)) continue;
      if (!strcmp(args[i], "-o")) {
        i++;
        continue;
      }
      ok = argv_push(&cmds[k], str_printf("%s", args[i]));
    }
    if (ok && part_of[k]) ok = argv_push(&cmds[k], str_printf("-DKF_PART=%d", part_of[k]));
    ok = ok && argv_push(&cmds[k], str_printf("-c")) && argv_push(&cmds[k], str_printf("%s", src)) &&
         argv_push(&cmds[k], str_printf("-o")) && argv_push(&cmds[k], str_printf("%s", obj[k]));
  }
  for (int i = 0, k = 0; i < nargs && ok; i++) {
    if (!is_source(args[i])) {
      ok = argv_push(&link, str_printf("%s", args[i]));
      continue;
    }
    do
      ok = argv_push(&link, str_printf("%s", obj[k++]));
    while (ok && k < nsrc && src_of[k] == i);
  }
  if (ok) {
    job* run_order = calloc((size_t)nsrc, sizeof *run_order);
    if (run_order) {
      for (int r = 0; r < nsrc; r++) {
        run_order[r].argv = cmds[order[r]].v;
        run_order[r].out = &outs[order[r]];
      }
      status = run_jobs(run_order, nsrc, maxpar, tmpdir, in);
      for (int r = 0; r < nsrc && status == 0; r++)
        if (run_order[r].status != 0) status = run_order[r].status;
      free(run_order);
    }
    for (int k = 0; k < nsrc; k++) base_buf_puts(out, outs[k].data ? outs[k].data : "");
    if (status == 0) status = run(out, tmpdir, link.v, in);
  }
  for (int k = 0; k < nsrc; k++) free(obj[k]);
  free(obj);
  free(order);
end:
  if (cmds)
    for (int k = 0; k < nsrc; k++) fmu_recipe_free(cmds[k].v, cmds[k].n);
  if (outs)
    for (int k = 0; k < nsrc; k++) base_buf_free(&outs[k]);
  fmu_recipe_free(link.v, link.n);
  free(cmds);
  free(outs);
  free(src_of);
  free(part_of);
  free(size);
  free(objdir);
  return status;
}

static int cmp_str(const void* a, const void* b) {
  return strcmp(*(char* const*)a, *(char* const*)b);
}

/* the *.h files of dir, sorted; returns the count (names malloc'd) */
static int list_headers(char*** out, const char* dir) {
  *out = NULL;
  DIR* d = opendir(dir);
  if (!d) return 0;
  argv_list a = {0};
  struct dirent* e;
  while ((e = readdir(d))) {
    size_t n = strlen(e->d_name);
    if (n > 2 && strcmp(e->d_name + n - 2, ".h") == 0) argv_push(&a, str_printf("%s", e->d_name));
  }
  closedir(d);
  if (a.n) qsort(a.v, (size_t)a.n, sizeof *a.v, cmp_str);
  *out = a.v;
  return a.n;
}

/* the files of templates/ that the recipe names ({templates}/NAME), in order, each once */
static int recipe_template_files(char*** out, const char* recipe) {
  argv_list a = {0};
  const char* key = "{templates}/";
  size_t kn = strlen(key);
  for (const char* p = strstr(recipe, key); p; p = strstr(p + 1, key)) {
    const char* s = p + kn;
    size_t n = 0;
    while (s[n] && !isspace((unsigned char)s[n]) && s[n] != '{' && s[n] != ',' && s[n] != '/') n++;
    if (!n) continue;
    /* a line that is a comment does not count */
    const char* bol = p;
    while (bol > recipe && bol[-1] != '\n') bol--;
    while (*bol == ' ' || *bol == '\t') bol++;
    if (*bol == '#') continue;
    int seen = 0;
    for (int i = 0; i < a.n && !seen; i++) seen = strlen(a.v[i]) == n && memcmp(a.v[i], s, n) == 0;
    if (!seen) argv_push(&a, str_printf("%.*s", (int)n, s));
  }
  *out = a.v;
  return a.n;
}

int fmu_source_files(char*** files, base_diags* diags, const fmu_input* in) {
  *files = NULL;
  char* path = str_printf("%s/build-recipe.txt", fmu_templates_dir(in));
  char* recipe = path ? fmu_read_file(diags, path, NULL) : NULL;
  free(path);
  if (!recipe) return -1;
  char** all = NULL;
  int n = recipe_template_files(&all, recipe);
  free(recipe);
  argv_list a = {0};
  for (int i = 0; i < n; i++) {
    size_t k = strlen(all[i]);
    if (k > 2 && !strcmp(all[i] + k - 2, ".c")) argv_push(&a, str_printf("%s", all[i]));
  }
  fmu_recipe_free(all, n);
  argv_push(&a, str_printf("model.c"));
  *files = a.v;
  return a.n;
}

/* ---- the build ---- */
static base_code build(const char* out_path, base_diags* diags, const fmu_input* in);

base_code fmu_build(const char* out_path, base_diags* diags, const fmu_input* in) {
  static const int sigs[3] = {SIGINT, SIGTERM, SIGHUP};
  struct sigaction sa, old[3];
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  stop_signal = 0;
  /* a signal the caller ignores stays ignored (the shell starts background jobs with SIGINT
   * ignored): the build goes on through it as the caller asked */
  for (int i = 0; i < 3; i++)
    if (sigaction(sigs[i], NULL, &old[i]) == 0 && old[i].sa_handler != SIG_IGN)
      sigaction(sigs[i], &sa, NULL);
  base_code rc = build(out_path, diags, in);
  for (int i = 0; i < 3; i++) sigaction(sigs[i], &old[i], NULL);
  int sig = stop_signal;
  stop_signal = 0;
  if (sig) raise(sig); /* everything is cleaned up: now as the caller would have had it */
  return rc;
}

static base_code build(const char* out_path, base_diags* diags, const fmu_input* in) {
  if (!in || !is_c_identifier(in->model_identifier))
    return base_error(diags, BASE_ERR_INPUT, nowhere, "model identifier '%s' is not a C identifier",
                      in && in->model_identifier ? in->model_identifier : "(none)");
  /* a text an earlier stage could not finish (the memory limit) is not packed half-written */
  if (base_memory_exhausted())
    return base_error(diags, BASE_ERR_MEMORY, nowhere, "cannot build the FMU: %s",
                      base_oom_message());
  if (!in->model_c || !in->model_description)
    return base_error(diags, BASE_ERR_INPUT, nowhere,
                      "fmu_build needs model.c and "
                      "modelDescription.xml");
  const char* id = in->model_identifier;
  const char* tdir = fmu_templates_dir(in);
  if (!tdir)
    return base_error(diags, BASE_ERR_IO, nowhere,
                      "the FMU runtime was not found: no share/kanefmu/templates beside the "
                      "kanefmu command (set KANEFMU_TEMPLATES)");
  static const char* const inc_dirs[] = {"/usr/include", "/usr/local/include", NULL};
  static const char* const lib_dirs[] = {"/usr/lib/x86_64-linux-gnu", "/usr/local/lib",
                                         "/usr/lib64", "/usr/lib", NULL};
  const char* sun_inc = find_dir("KANEFMU_SUNDIALS_INCLUDE", inc_dirs, "cvode/cvode.h");
  const char* sun_lib = find_dir("KANEFMU_SUNDIALS_LIBDIR", lib_dirs, "libsundials_cvode.a");
  if (!sun_inc || !sun_lib)
    return base_error(diags, BASE_ERR_IO, nowhere,
                      "SUNDIALS not found: %s (set KANEFMU_SUNDIALS_INCLUDE / "
                      "KANEFMU_SUNDIALS_LIBDIR)",
                      !sun_inc ? "no cvode/cvode.h" : "no static libsundials_cvode.a");

  base_code rc = BASE_OK;
  made_list made = {0};
  char* tmpdir = NULL;
  char* recipe = NULL;
  char** args = NULL;
  int nargs = 0;
  char **tfiles = NULL, **theaders = NULL, **fheaders = NULL;
  int ntfiles = 0, ntheaders = 0, nfheaders = 0;
  char* fmi_dir = NULL;
  char* tdir_abs = NULL;
  char* tmp_out = NULL;
  int tmp_out_made = 0;
  fmu_zip* z = NULL;
  base_buf cc_out = {0};

  /* absolute, since the compiler runs in the temporary directory */
  tdir_abs = realpath(tdir, NULL);
  if (!tdir_abs) {
    rc = base_error(diags, BASE_ERR_IO, nowhere, "%s: templates directory: %s", tdir,
                    strerror(errno));
    goto done;
  }
  tdir = tdir_abs;
  char* recipe_path = str_printf("%s/build-recipe.txt", tdir);
  recipe = recipe_path ? fmu_read_file(diags, recipe_path, NULL) : NULL;
  free(recipe_path);
  if (!recipe) {
    rc = BASE_ERR_IO;
    goto done;
  }
  /* fmi_headers/ beside templates/ */
  const char* fmi_env = getenv("KANEFMU_FMI_HEADERS");
  fmi_dir = fmi_env && *fmi_env ? str_printf("%s", fmi_env) : str_printf("%s/../fmi_headers", tdir);
  char* fmi_abs = realpath(fmi_dir, NULL);
  free(fmi_dir);
  fmi_dir = fmi_abs;
  if (!fmi_dir) {
    rc = base_error(diags, BASE_ERR_IO, nowhere, "FMI headers not found: %s", strerror(errno));
    goto done;
  }

  const char* tmproot = getenv("TMPDIR");
  tmpdir = str_printf("%s/kanefmu-XXXXXX", tmproot && *tmproot ? tmproot : "/tmp");
  if (!tmpdir || !mkdtemp(tmpdir)) {
    rc = base_error(diags, BASE_ERR_IO, nowhere, "cannot create a temporary directory: %s",
                    strerror(errno));
    free(tmpdir);
    tmpdir = NULL;
    goto done;
  }
  made_add(&made, str_printf("%s", tmpdir));
  char* src_dir = str_printf("%s/sources", tmpdir);
  char* bin1 = str_printf("%s/binaries", tmpdir);
  char* bin2 = str_printf("%s/binaries/linux64", tmpdir);
  char* model_c = str_printf("%s/model.c", src_dir);
  char* model_h = str_printf("%s/model.h", src_dir);
  char* so = str_printf("%s/%s.so", bin2, id);
  if ((rc = make_dir(&made, diags, src_dir)) || (rc = make_dir(&made, diags, bin1)) ||
      (rc = make_dir(&made, diags, bin2)) ||
      (rc = write_text(&made, diags, model_c, in->model_c)) ||
      (in->model_h && (rc = write_text(&made, diags, model_h, in->model_h))))
    goto done_paths;

  /* compile */
  const char* cc = in->cc;
  if (!cc) cc = getenv("CC");
  if (!cc || !*cc) cc = "cc";
  /* run inside the temporary directory with relative paths there: the library does not
   * depend on the directory's random name, and messages read "sources/model.c:3:1: ..." */
  char* so_rel = str_printf("binaries/linux64/%s.so", id);
  const char* vals[] = {"cc",
                        cc,
                        "templates",
                        tdir_abs,
                        "fmi_headers",
                        fmi_dir,
                        "model_dir",
                        "sources",
                        "model_c",
                        "sources/model.c",
                        "sundials_include",
                        sun_inc,
                        "sundials_libdir",
                        sun_lib,
                        "output",
                        so_rel,
                        NULL,
                        NULL};
  nargs = fmu_recipe_expand(&args, diags, recipe, vals, in->cflags, in->ncflags);
  free(so_rel);
  if (nargs < 0) {
    rc = BASE_ERR_INPUT;
    goto done_paths;
  }
  made_add(&made, str_printf("%s", so)); /* removed even if the compiler leaves half of it */
  char* cc_tmp = str_printf("%s/cc-tmp", tmpdir);
  if (!cc_tmp || make_dir(&made, diags, cc_tmp) != BASE_OK) {
    free(cc_tmp);
    rc = BASE_ERR_IO;
    goto done_paths;
  }
  double t_cc = base_now_ms();
  int status = stop_signal ? -2 : compile_and_link(&cc_out, tmpdir, args, nargs, "sources/model.c", &made, in);
  empty_dir(cc_tmp);
  free(cc_tmp);
  if (status == -2) {
    rc = base_error(diags, BASE_ERR_IO, nowhere, "%s: build interrupted by signal %d", out_path,
                    (int)stop_signal);
    goto done_paths;
  }
  if (status != 0 || !file_exists(so)) {
    char* msg = compiler_messages(cc_out.data, tmpdir);
    rc = base_error(diags, BASE_ERR_IO, nowhere,
                    "compiling binaries/linux64/%s.so failed (%s exit status %d):\n%s", id, args[0],
                    status, msg ? msg : "");
    free(msg);
    goto done_paths;
  }

  if (in->progress) in->progress(in->progress_ctx, "compile", base_now_ms() - t_cc);
  double t_zip = base_now_ms();

  /* the archive, beside the output so that rename() is atomic */
  tmp_out = str_printf("%s.tmp-XXXXXX", out_path);
  int fd = tmp_out ? mkstemp(tmp_out) : -1;
  if (fd < 0) {
    rc = base_error(diags, BASE_ERR_IO, nowhere, "%s: cannot create a temporary file: %s", out_path,
                    strerror(errno));
    goto done_paths;
  }
  tmp_out_made = 1;
  /* mkstemp makes the file private; an FMU is an ordinary file, readable as the umask allows */
  mode_t mask = umask(0);
  umask(mask);
  fchmod(fd, 0666 & ~mask);
  close(fd);
  z = fmu_zip_open(diags, tmp_out, in->mtime_set ? in->mtime : fmu_zip_default_mtime());
  if (!z) {
    rc = BASE_ERR_IO;
    goto done_paths;
  }
  char* so_entry = str_printf("binaries/linux64/%s.so", id);
  rc = fmu_zip_add(z, diags, "modelDescription.xml", in->model_description,
                   strlen(in->model_description));
  if (!rc) rc = fmu_zip_add_file(z, diags, so_entry, so);
  free(so_entry);
  if (!rc && in->documentation)
    rc = fmu_zip_add(z, diags, "documentation/index.html", in->documentation,
                     strlen(in->documentation));
  if (!rc) rc = fmu_zip_add(z, diags, "sources/model.c", in->model_c, strlen(in->model_c));
  if (!rc && in->model_h)
    rc = fmu_zip_add(z, diags, "sources/model.h", in->model_h, strlen(in->model_h));
  /* the runtime as the recipe uses it, its headers, the FMI headers and the recipe itself */
  ntfiles = recipe_template_files(&tfiles, recipe);
  ntheaders = list_headers(&theaders, tdir);
  nfheaders = list_headers(&fheaders, fmi_dir);
  for (int pass = 0; pass < 3 && !rc; pass++) {
    char** names = pass == 0 ? tfiles : pass == 1 ? theaders : fheaders;
    int n = pass == 0 ? ntfiles : pass == 1 ? ntheaders : nfheaders;
    for (int i = 0; i < n && !rc; i++) {
      if (pass == 1) { /* a header the recipe already named */
        int dup = 0;
        for (int k = 0; k < ntfiles && !dup; k++) dup = strcmp(tfiles[k], names[i]) == 0;
        if (dup) continue;
      }
      char* from = str_printf("%s/%s", pass == 2 ? fmi_dir : tdir, names[i]);
      char* entry = str_printf("sources/%s", names[i]);
      rc = fmu_zip_add_file(z, diags, entry, from);
      free(from);
      free(entry);
    }
  }
  if (!rc) {
    char* rp = str_printf("%s/build-recipe.txt", tdir);
    rc = fmu_zip_add_file(z, diags, "sources/build-recipe.txt", rp);
    free(rp);
  }
  if (!rc) {
    /* how to rebuild from sources/ alone: the recipe with every directory "." */
    const char* rvals[] = {"cc",
                           "cc",
                           "templates",
                           ".",
                           "fmi_headers",
                           ".",
                           "model_dir",
                           ".",
                           "model_c",
                           "model.c",
                           "sundials_include",
                           sun_inc,
                           "sundials_libdir",
                           sun_lib,
                           "output",
                           "",
                           NULL,
                           NULL};
    char** rargs = NULL;
    base_buf so_name = {0};
    base_buf_printf(&so_name, "%s.so", id);
    rvals[15] = so_name.data;
    int nr = fmu_recipe_expand(&rargs, diags, recipe, rvals, NULL, 0);
    base_buf readme = {0};
    base_buf_printf(&readme, "Sources of the FMU %s, generated by kanefmu.\n\n", id);
    base_buf_printf(&readme, "%s the generated model; ",
                    in->model_h ? "model.c and model.h are" : "model.c is");
    for (int c = 1, k = 0; c >= 0; c--) /* the .c files first, then the rest (fmi2.map) */
      for (int i = 0; i < ntfiles; i++) {
        size_t len = strlen(tfiles[i]);
        int is_c = len > 2 && !strcmp(tfiles[i] + len - 2, ".c");
        if (is_c == c) base_buf_printf(&readme, "%s%s", k++ ? ", " : "", tfiles[i]);
      }
    base_buf_puts(&readme, " are the FMI 2.0 runtime (Model Exchange and Co-Simulation with "
                           "CVODE) and its link map, with the headers ");
    for (int i = 0; i < ntheaders; i++)
      base_buf_printf(&readme, "%s%s", i ? ", " : "", theaders[i]);
    base_buf_puts(&readme, "; ");
    for (int i = 0; i < nfheaders; i++)
      base_buf_printf(&readme, "%s%s", i ? ", " : "", fheaders[i]);
    base_buf_printf(&readme,
                    " are the FMI 2.0 headers. build-recipe.txt is the command kanefmu used.\n\n"
                    "modelDescription.xml lists the C files as <SourceFiles> of both interfaces. "
                    "To rebuild\nbinaries/linux64/%s.so where SUNDIALS (with static, -fPIC "
                    "libraries) is installed, run\nin this directory:\n\n ",
                    id);
    for (int i = 0; i < nr; i++) base_buf_printf(&readme, " %s", rargs[i]);
    base_buf_puts(&readme, "\n\nadjusting the SUNDIALS include and library directories (an "
                           "importer that compiles\nthe <SourceFiles> itself must link the same "
                           "SUNDIALS libraries and -lm, as above).\n");
    fmu_recipe_free(rargs, nr > 0 ? nr : 0);
    base_buf_free(&so_name);
    if (nr < 0) rc = BASE_ERR_INPUT;
    if (!rc) rc = fmu_zip_add(z, diags, "sources/README.txt", readme.data, readme.len);
    base_buf_free(&readme);
  }
  base_code zc = fmu_zip_close(z, diags);
  z = NULL;
  if (!rc) rc = zc;
  if (!rc && stop_signal)
    rc = base_error(diags, BASE_ERR_IO, nowhere, "%s: build interrupted by signal %d", out_path,
                    (int)stop_signal);
  if (!rc && rename(tmp_out, out_path) != 0)
    rc = base_error(diags, BASE_ERR_IO, nowhere, "%s: cannot rename %s onto it: %s", out_path,
                    tmp_out, strerror(errno));
  if (!rc) tmp_out_made = 0;
  if (!rc && in->progress) in->progress(in->progress_ctx, "zip", base_now_ms() - t_zip);

done_paths:
  free(src_dir);
  free(bin1);
  free(bin2);
  free(model_c);
  free(model_h);
  free(so);
done:
  if (z) fmu_zip_close(z, NULL);
  if (tmp_out_made) remove(tmp_out);
  free(tmp_out);
  made_remove_all(&made);
  free(tmpdir);
  free(recipe);
  free(fmi_dir);
  free(tdir_abs);
  fmu_recipe_free(args, nargs > 0 ? nargs : 0);
  fmu_recipe_free(tfiles, ntfiles);
  fmu_recipe_free(theaders, ntheaders);
  fmu_recipe_free(fheaders, nfheaders);
  base_buf_free(&cc_out);
  return rc;
}
