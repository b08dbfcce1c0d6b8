/* mb/listing: the equations as text, in the paper's notation where it fits */
#include <stdio.h>
#include <stdlib.h>

#include "mb/mb.h"

static const char* trans_name[] = {"nonrecursive", "fixed", "recursive"};
static const char* rot_name[] = {"nonrecursive", "rotor", "recursive", "none (0 DOF)"};

/* intermediate and constant symbols reachable from e, collected once each */
static void collect(sym_expr* e, char* seen, sym_expr** out, int* n) {
  if (e->kind == SYM_NUM) return;
  if (seen[e->id]) return;
  seen[e->id] = 1;
  if (e->kind == SYM_SYMBOL) {
    if (e->def) {
      collect(e->def, seen, out, n);
      out[(*n)++] = e;
    }
    return;
  }
  for (uint32_t i = 0; i < e->n; i++) collect(e->args[i], seen, out, n);
}

static void line(base_buf* b, const char* lhs, sym_expr* e) {
  base_buf_printf(b, "  %s = ", lhs);
  sym_print(b, e);
  base_buf_putc(b, '\n');
}

void mb_listing(base_buf* b, const mb_system* s) {
  const mdl_model* m = s->model;
  char lhs[200];
  base_buf_printf(b, "model %s: %d bodies, %d degrees of freedom\n\n", m->name, m->nbodies, s->n);
  base_buf_puts(b, "bodies (Step 1, Tables 5 and 6)\n");
  for (int i = 0; i < s->nbodies; i++) {
    const mb_body_info* bi = &s->bodies[i];
    base_buf_printf(b, "  %s: parent %s, translation %s, rotation %s", bi->name,
                    bi->parent < 0 ? "N" : s->bodies[bi->parent].name, trans_name[bi->trans_cat],
                    rot_name[bi->rot_cat]);
    if (bi->fixed_into >= 0) base_buf_printf(b, ", mass lumped into %s", s->bodies[bi->fixed_into].name);
    base_buf_puts(b, "\n    composite mass ");
    sym_print(b, bi->composite_mass);
    base_buf_puts(b, ", composite mass center (");
    for (int k = 0; k < 3; k++) {
      if (k) base_buf_puts(b, ", ");
      sym_print(b, bi->composite_cm[k]);
    }
    base_buf_puts(b, ")\n");
  }
  base_buf_puts(b, "\nkinematical equations (Step 2)\n");
  for (int i = 0; i < s->nq; i++) {
    snprintf(lhs, sizeof lhs, "%s'", s->q[i]->name);
    line(b, lhs, s->qdot[i]);
  }
  base_buf_puts(b, "\ndynamical equations (Step 3)\n");
  for (int f = 0; f < MB_NFORMS; f++) {
    if (!s->formed[f]) {
      if (f != MB_FORM_MIXED)
        base_buf_printf(b, "  %s: not formed (more than %d speeds)\n", mb_formulation_names[f],
                        MB_KANE_MAX_DOF);
      continue;
    }
    const sym_opcount* c = &s->ops[f];
    base_buf_printf(b, "  %s: %ld adds, %ld multiplies + divides + functions (q' and u')%s\n",
                    mb_formulation_names[f], c->adds, c->muls + c->divs + c->funs,
                    s->formulation == (mb_formulation)f ? ", chosen" : "");
  }
  if (s->formulation == MB_FORM_MIXED) {
    base_buf_puts(b, "  u' of each subtree under N by the formulation named at its first body:");
    for (int i = 0; i < s->nbodies; i++)
      if (s->bodies[i].parent < 0)
        base_buf_printf(b, " %s %s", s->bodies[i].name, mb_formulation_names[s->subtree_form[i]]);
    base_buf_puts(b, "\n");
  } else {
    base_buf_puts(b, s->formulation == MB_FORM_RECURSIVE
                         ? "  u' by the articulated-body algorithm (recursive.c)\n"
                         : "  u' from Kane's mass matrix and force array by LDL^T\n");
  }
  for (int i = 0; i < s->n; i++) {
    snprintf(lhs, sizeof lhs, "%s'", s->u[i]->name);
    line(b, lhs, s->udot[i]);
  }
  if (!s->formed[MB_FORM_KANE]) {
    if (m->noutputs) base_buf_puts(b, "\noutputs\n");
    for (int k = 0; k < m->noutputs; k++) line(b, m->outputs[k].name, s->outputs[k]);
  } else {
  base_buf_puts(b, "\nmass matrix M (Eqs. 43, 44), nonzero entries of the upper triangle\n");
  for (int i = 0; i < s->n; i++)
    for (int j = i; j < s->n; j++) {
      if (sym_is_zero(s->M[i * s->n + j])) continue;
      snprintf(lhs, sizeof lhs, "M[%d][%d]", i + 1, j + 1);
      line(b, lhs, s->M[i * s->n + j]);
    }
  base_buf_printf(b, "  (%d of %d entries are zero; elimination order", s->nzeros, s->n * s->n);
  for (int i = 0; i < s->n; i++) base_buf_printf(b, " %d", s->order[i] + 1);
  base_buf_printf(b, ", fill %d)\n", s->fill);
  /* the solve's choice of speeds (formulate.c, combine_speeds), in the order made */
  for (int c = 0; c < s->ncomb; c++) {
    int i = s->comb[3 * c], j = s->comb[3 * c + 1], sg = s->comb[3 * c + 2];
    const char *ui = s->u[i]->name, *uj = s->u[j]->name, *op = sg > 0 ? "plus" : "less";
    base_buf_printf(b,
                    "  %s speeds: v_%s = %s %c %s in place of %s; the matrix factored is M with row and "
                    "column %d %s those of %d, and f[%d] %s f[%d]\n",
                    c ? "then with" : "solved with", m->dofs[j].name, uj, sg > 0 ? '-' : '+', ui, uj,
                    i + 1, op, j + 1, i + 1, op, j + 1);
  }
  base_buf_puts(b, "\nforce array f (Eq. 46)\n");
  for (int i = 0; i < s->n; i++) {
    snprintf(lhs, sizeof lhs, "f[%d]", i + 1);
    line(b, lhs, s->f[i]);
  }
  if (m->noutputs) base_buf_puts(b, "\noutputs\n");
  for (int k = 0; k < m->noutputs; k++) line(b, m->outputs[k].name, s->outputs[k]);
  }
  /* the intermediate variables and constants the above refer to, defined before use */
  uint32_t cap = sym_node_count(s->ctx);
  char* seen = calloc(cap + 1, 1);
  sym_expr** syms = malloc((cap + 1) * sizeof *syms);
  int ns = 0;
  for (int i = 0; i < s->nq; i++) collect(s->qdot[i], seen, syms, &ns);
  for (int i = 0; i < s->n; i++) collect(s->udot[i], seen, syms, &ns);
  if (s->formed[MB_FORM_KANE]) {
    for (int i = 0; i < s->n * s->n; i++) collect(s->M[i], seen, syms, &ns);
    for (int i = 0; i < s->n; i++) collect(s->f[i], seen, syms, &ns);
  }
  for (int k = 0; k < m->noutputs; k++) collect(s->outputs[k], seen, syms, &ns);
  base_buf_puts(b, "\nintermediate variables (Z) and parameter constants (P), in order of use\n");
  for (int k = 0; k < ns; k++) line(b, syms[k]->name, syms[k]->def);
  free(seen);
  free(syms);
}
