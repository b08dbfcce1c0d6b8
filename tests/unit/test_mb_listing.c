/* mb/listing: equations.txt of the spacecraft: its sections in the order of the paper's steps,
 * one kinematical equation per coordinate, the mass matrix's upper triangle with the zero count
 * and the elimination order the factorisation used, and every intermediate and constant that an
 * equation names defined in the listing */
#define _POSIX_C_SOURCE 200809L
#include <ctype.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "mb/mb.h"
#include "model/model.h"

static int count(const char* text, const char* what) {
  int n = 0;
  for (const char* p = strstr(text, what); p; p = strstr(p + 1, what)) n++;
  return n;
}

int main(void) {
  base_diags d = {0};
  mdl_model* m = mdl_read_file("models/satellite/satellite.xml", &d);
  mb_system* s = m ? mb_formulate(m, &d) : NULL;
  CHECK(s != NULL);
  if (!s) {
    base_diags_free(&d);
    mdl_free(m);
    CHECK_DONE();
  }
  base_buf b = {0};
  mb_listing(&b, s);
  const char* t = b.data ? b.data : "";
  const char* sections[] = {"bodies (Step 1", "kinematical equations (Step 2)", "mass matrix M",
                            "force array f", "outputs", "intermediate variables"};
  const char* last = t;
  for (size_t i = 0; i < sizeof sections / sizeof *sections; i++) {
    const char* at = strstr(t, sections[i]);
    CHECK(at != NULL && at >= last);
    if (at) last = at;
  }
  CHECK(strstr(t, "bus: parent N, translation nonrecursive, rotation nonrecursive") != NULL);
  CHECK(strstr(t, "clock: parent bus, translation fixed, rotation rotor, mass lumped into bus"));
  /* one q' per coordinate */
  char line[64];
  for (int i = 0; i < s->n; i++) {
    snprintf(line, sizeof line, "\n  %s' = ", s->q[i]->name);
    CHECK(count(t, line) == 1);
  }
  /* the zero count and the order, as the system has them */
  base_buf want = {0};
  base_buf_printf(&want, "(%d of %d entries are zero; elimination order", s->nzeros, s->n * s->n);
  for (int i = 0; i < s->n; i++) base_buf_printf(&want, " %d", s->order[i] + 1);
  base_buf_printf(&want, ", fill %d)", s->fill);
  CHECK(strstr(t, want.data) != NULL);
  base_buf_free(&want);
  /* every Zk and Pk used is defined once ("  Zk = ...") */
  int undefined = 0;
  for (const char* p = t; *p; p++) {
    if ((*p != 'Z' && *p != 'P') || !isdigit((unsigned char)p[1]) ||
        (p > t && (isalnum((unsigned char)p[-1]) || p[-1] == '_')))
      continue;
    int k = 0;
    while (isdigit((unsigned char)p[1 + k])) k++;
    snprintf(line, sizeof line, "\n  %c%.*s = ", *p, k, p + 1);
    if (count(t, line) != 1) undefined++;
  }
  CHECK(undefined == 0);
  base_buf_free(&b);
  mb_free(s);
  mdl_free(m);
  base_diags_free(&d);
  CHECK_DONE();
}
