/* sym/tape_print: C text of a tape: operator precedence, literals, statements, split
 * printing with scratch slots */
#include "sym/tape_internal.h"

#include <math.h>
#include <stdlib.h>

static int ct_prec(const sym_tape* t, uint32_t c) {
  const ctnode* d = &t->ct[c];
  switch (d->type) {
    case CT_LIT: return (d->lit < 0 || signbit(d->lit)) ? 3 : 4;
    case CT_NEG: return 3;
    case CT_ADD: return 1;
    case CT_MUL: return 2;
    default: return 4;
  }
}

typedef struct {
  base_buf* b;
  const sym_tape* t;
  sym_name_fn name;
  void* ud;
  const int* tstart; /* split printing: statement defining each temporary, else NULL */
  const int* slot;
  const char* scratch;
  int s0;            /* first statement of the range being printed */
  sym_note_fn note;  /* a comment after a temporary's statement, or NULL */
  void* nud;
} printer;

static void put_lit(base_buf* b, double v) {
  if (isnan(v))
    base_buf_puts(b, "NAN");
  else if (isinf(v))
    base_buf_puts(b, v < 0 ? "-INFINITY" : "INFINITY");
  else
    base_buf_double(b, v);
}

static const char* call_name(int aux) { return aux == FN_POW ? "pow" : sym_fn_table[aux].c_name; }

static void ct_print(const printer* p, uint32_t c, int minprec) {
  const sym_tape* t = p->t;
  const ctnode* d = &t->ct[c];
  base_buf* b = p->b;
  int paren = ct_prec(t, c) < minprec;
  if (paren) base_buf_putc(b, '(');
  const uint32_t* k = t->kid ? t->kid + d->kid : NULL;
  switch (d->type) {
    case CT_LIT: put_lit(b, d->lit); break;
    case CT_SYM:
      if (p->name)
        p->name(p->ud, b, d->sym);
      else
        base_buf_puts(b, d->sym->name ? d->sym->name : "?");
      break;
    case CT_TEMP:
      if (p->tstart && p->tstart[d->kid] < p->s0)
        base_buf_printf(b, "%s[%d]", p->scratch, p->slot[d->kid]);
      else
        base_buf_printf(b, "z%u", d->kid);
      break;
    case CT_NEG:
      base_buf_putc(b, '-');
      ct_print(p, k[0], 4);
      break;
    case CT_ADD:
      ct_print(p, k[0], 1);
      for (uint32_t i = 1; i < d->n; i++) {
        base_buf_puts(b, t->kop[d->kid + i] == '-' ? " - " : " + ");
        ct_print(p, k[i], 2);
      }
      break;
    case CT_MUL:
      ct_print(p, k[0], 2);
      for (uint32_t i = 1; i < d->n; i++) {
        base_buf_putc(b, t->kop[d->kid + i]);
        ct_print(p, k[i], 4);
      }
      break;
    case CT_CALL:
      base_buf_puts(b, call_name(d->aux));
      base_buf_putc(b, '(');
      for (uint32_t i = 0; i < d->n; i++) {
        if (i) base_buf_puts(b, ", ");
        ct_print(p, k[i], 0);
      }
      base_buf_putc(b, ')');
      break;
    case CT_COND:
      base_buf_putc(b, '(');
      ct_print(p, k[0], 1);
      if (d->aux & COND_FLIP)
        base_buf_puts(b, (d->aux & 1) == SYM_REL_GE ? " <= 0.0 ? " : " < 0.0 ? ");
      else
        base_buf_puts(b, (d->aux & 1) == SYM_REL_GE ? " >= 0.0 ? " : " > 0.0 ? ");
      ct_print(p, k[1], 1);
      base_buf_puts(b, " : ");
      ct_print(p, k[2], 1);
      base_buf_putc(b, ')');
      break;
  }
  if (paren) base_buf_putc(b, ')');
}

/* the temporaries a ctree reads, reported through last[] as used by statement s */
static void ct_temps(const sym_tape* t, uint32_t c, int s, int* last) {
  const ctnode* d = &t->ct[c];
  if (d->type == CT_TEMP) {
    last[d->kid] = s;
    return;
  }
  if (d->type == CT_LIT || d->type == CT_SYM) return;
  for (uint32_t i = 0; i < d->n; i++) ct_temps(t, t->kid[d->kid + i], s, last);
}

/* statement defining each temporary */
static int* temp_starts(const sym_tape* t) {
  int* start = malloc(((size_t)t->ntemps + 1) * sizeof *start);
  if (!start) return NULL;
  int k = 0;
  for (uint32_t s = 0; s < t->nst; s++)
    if (t->st[s].out < 0) start[k++] = (int)s;
  return start;
}

int sym_tape_slots(const sym_tape* t, int nranges, const int* bounds, int* slot) {
  int nt = t->ntemps;
  int* last = malloc(((size_t)nt + 1) * sizeof *last);
  int* start = temp_starts(t);
  int* range_of = malloc(((size_t)t->nst + 1) * sizeof *range_of);
  int* free_at = malloc(((size_t)nt + 1) * sizeof *free_at); /* slot -> range after which free */
  int nslots = -1;
  if (!last || !start || !range_of || !free_at) goto done;
  for (int k = 0; k < nt; k++) last[k] = -1;
  for (uint32_t s = 0; s < t->nst; s++) ct_temps(t, t->st[s].root, (int)s, last);
  for (int r = 0; r < nranges; r++)
    for (int s = bounds[r]; s < bounds[r + 1]; s++) range_of[s] = r;
  nslots = 0;
  /* temporaries in order of definition; a slot is reused once its value's last range is past */
  for (int k = 0; k < nt; k++) {
    slot[k] = -1;
    if (last[k] < 0) continue;
    int r0 = range_of[start[k]], r1 = range_of[last[k]];
    if (r1 == r0) continue;
    int found = -1;
    for (int q = 0; q < nslots; q++)
      if (free_at[q] < r0) {
        found = q;
        break;
      }
    if (found < 0) found = nslots++;
    slot[k] = found;
    free_at[found] = r1;
  }
done:
  free(last);
  free(start);
  free(range_of);
  free(free_at);
  return nslots;
}

/* statements [s0, s1); with p->tstart, temporaries of earlier statements are read from the
 * scratch array and those with a slot are stored there too */
static void print_stmts(const printer* p, const char* const* targets, int indent, int s0, int s1) {
  const sym_tape* t = p->t;
  base_buf* b = p->b;
  int k = 0;
  for (int s = 0; s < s0; s++) k += t->st[s].out < 0;
  for (int s = s0; s < s1 && s < (int)t->nst; s++) {
    const stmt* st = &t->st[s];
    for (int i = 0; i < indent; i++) base_buf_putc(b, ' ');
    if (st->out < 0) {
      base_buf_printf(b, "const double z%d = ", k);
    } else if (targets) {
      base_buf_printf(b, "%s = ", targets[st->out]);
    } else {
      base_buf_printf(b, "out[%d] = ", (int)st->out);
    }
    ct_print(p, st->root, 0);
    base_buf_putc(b, ';');
    if (p->note && st->out < 0 && st->src) p->note(p->nud, b, st->src);
    base_buf_putc(b, '\n');
    if (st->out < 0 && p->slot && p->slot[k] >= 0) {
      for (int i = 0; i < indent; i++) base_buf_putc(b, ' ');
      base_buf_printf(b, "%s[%d] = z%d;\n", p->scratch, p->slot[k], k);
    }
    if (st->out < 0) k++;
  }
}

void sym_tape_print_c_range(base_buf* b, const sym_tape* t, const char* const* targets,
                            sym_name_fn name, void* ud, int indent, int s0, int s1,
                            const int* slot, const char* scratch, sym_note_fn note, void* nud) {
  int* start = temp_starts(t);
  if (!start) {
    b->failed = 1;
    return;
  }
  printer p = {b, t, name, ud, start, slot, scratch, s0, note, nud};
  print_stmts(&p, targets, indent, s0, s1);
  free(start);
}

void sym_tape_print_c(base_buf* b, const sym_tape* t, const char* const* targets, sym_name_fn name,
                      void* ud, int indent) {
  sym_tape_print_c_notes(b, t, targets, name, ud, indent, NULL, NULL);
}

void sym_tape_print_c_notes(base_buf* b, const sym_tape* t, const char* const* targets,
                            sym_name_fn name, void* ud, int indent, sym_note_fn note, void* nud) {
  printer p = {b, t, name, ud, NULL, NULL, NULL, 0, note, nud};
  print_stmts(&p, targets, indent, 0, (int)t->nst);
}
