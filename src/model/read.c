#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>
#include <sys/stat.h>

#include <libxml/parser.h>
#include <libxml/tree.h>
#include <libxml/xmlerror.h>
#include <libxml/xmlschemas.h>

#include "model/internal.h"

static const char* attr_str(mdl_xreader* rd, xmlNode* el, const char* name, const char* def) {
  xmlChar* v = xmlGetProp(el, BAD_CAST name);
  if (!v) return def;
  const char* s = base_arena_strdup(mdl_xr_arena(rd), (const char*)v);
  xmlFree(v);
  return s ? s : def;
}

static int attr_double(mdl_xreader* rd, xmlNode* el, const char* name, double* out) {
  xmlChar* v = xmlGetProp(el, BAD_CAST name);
  if (!v) return 0;
  char* end;
  double x = strtod((const char*)v, &end);
  while (mdl_is_ws(*end)) end++;
  int ok = *end == 0 && end != (char*)v;
  xmlFree(v);
  if (!ok || !isfinite(x)) {
    mdl_err(&rd->r, BASE_ERR_INPUT, mdl_attr_loc(rd, el, name),
            "%s of <%s> must be a finite number", name, (const char*)el->name);
    return -1;
  }
  *out = x;
  return 1;
}

/* space-separated words of a span: start offsets and lengths */
static int split_words(const mdl_span* sp, int* start, int* len, int max) {
  int n = 0;
  for (int i = 0; i < sp->n;) {
    while (i < sp->n && mdl_is_ws(sp->s[i])) i++;
    if (i >= sp->n) break;
    int s = i;
    while (i < sp->n && !mdl_is_ws(sp->s[i])) i++;
    if (n < max) {
      start[n] = s;
      len[n] = i - s;
    }
    n++;
  }
  return n;
}

static char* word_dup(mdl_xreader* rd, const mdl_span* sp, int s, int n) {
  char* w = base_arena_alloc(mdl_xr_arena(rd), (size_t)n + 1);
  if (w) memcpy(w, sp->s + s, (size_t)n);
  return w;
}

static char* str_printf(mdl_xreader* rd, const char* fmt, const char* a) {
  size_t n = strlen(fmt) + strlen(a) + 1;
  char* s = base_arena_alloc(mdl_xr_arena(rd), n);
  if (s) snprintf(s, n, fmt, a);
  return s;
}

/* ---- building the model ---- */
static int is(const xmlNode* el, const char* name) {
  return el->type == XML_ELEMENT_NODE && strcmp((const char*)el->name, name) == 0;
}

static void* alloc_array(mdl_xreader* rd, int n, size_t size) {
  return n > 0 ? base_arena_alloc(mdl_xr_arena(rd), (size_t)n * size) : NULL;
}

static mdl_ast* num_node(mdl_xreader* rd, double v, base_loc loc) {
  mdl_ast* e = base_arena_alloc(mdl_xr_arena(rd), sizeof *e);
  if (!e) return NULL;
  e->kind = MDL_NUM;
  e->type = MDL_SCALAR;
  e->num = v;
  e->loc = loc;
  e->index = e->axis = -1;
  return e;
}

static const char* const reserved[] = {"N", "t", "length", "length_rate"};

static void declare(mdl_xreader* rd, const char* name, mdl_name_kind kind, int index, base_loc loc,
                    const char* dof) {
  for (size_t i = 0; i < sizeof reserved / sizeof *reserved; i++)
    if (strcmp(name, reserved[i]) == 0) {
      mdl_err(&rd->r, BASE_ERR_NAME, loc,
              "the name '%s' is reserved (N is the inertial frame, t the time, length and "
              "length_rate belong to lineforces)",
              name);
      return;
    }
  if (!name) return;
  const mdl_name* old = mdl_names_add(&rd->r.names, name, kind, index, loc);
  if (!old) return;
  if (dof)
    mdl_err(&rd->r, BASE_ERR_NAME, loc, "dof '%s' makes %s '%s', but '%s' is already %s (line %d)",
            dof, kind == MDL_NK_COORD ? "coordinate" : "speed", name, name,
            mdl_name_kind_what(old->kind), old->loc.line);
  else
    mdl_err(&rd->r, BASE_ERR_NAME, loc, "duplicate name '%s': already %s (line %d)", name,
            mdl_name_kind_what(old->kind), old->loc.line);
}

static void add_dof(mdl_xreader* rd, int body, int is_rot, int slot, const char* name, base_loc loc,
                    int* out) {
  mdl_model* m = rd->r.m;
  int i = m->ndofs++;
  if (i == MDL_MAX_DOFS)
    mdl_err(&rd->r, BASE_ERR_LIMIT, loc, "too many dofs: '%s' is dof %d, the limit is %d", name,
            i + 1, MDL_MAX_DOFS);
  mdl_dof* f = &m->dofs[i];
  f->name = name;
  f->body = body;
  f->is_rotation = is_rot;
  f->slot = slot;
  f->loc = loc;
  *out = i;
  if (m->coords && m->dof_coord) {
    mdl_coord* q = &m->coords[m->ncoords];
    q->name = str_printf(rd, "q_%s", name);
    q->dof = i;
    q->euler = -1;
    m->dof_coord[i] = m->ncoords++;
  }
  declare(rd, str_printf(rd, "q_%s", name), MDL_NK_COORD, i, loc, name);
  declare(rd, str_printf(rd, "u_%s", name), MDL_NK_SPEED, i, loc, name);
}

static int count_words_attr(mdl_xreader* rd, xmlNode* el, const char* name) {
  mdl_span sp;
  int s[1], l[1];
  if (!mdl_get_attr(rd, el, name, &sp)) return 0;
  return split_words(&sp, s, l, 0);
}

/* the joint of one body: translations, then the rotation's dofs */
static void read_joint(mdl_xreader* rd, xmlNode* bel, int bi) {
  mdl_model* m = rd->r.m;
  mdl_body* b = &m->bodies[bi];
  for (xmlNode* c = bel->children; c; c = c->next) {
    if (!is(c, "translation")) continue;
    if (b->ntrans == 3) {
      mdl_err(&rd->r, BASE_ERR_INPUT, mdl_el_loc(rd, c),
              "body '%s' has more than 3 translations; a joint allows at most 3", b->name);
      break;
    }
    int slot = b->ntrans++;
    add_dof(rd, bi, 0, slot, attr_str(rd, c, "dof", ""), mdl_attr_loc(rd, c, "dof"),
            &b->trans_dof[slot]);
  }
  int nrotel = 0;
  for (xmlNode* c = bel->children; c; c = c->next) {
    if (!is(c, "rotation")) continue;
    if (nrotel++) {
      mdl_err(&rd->r, BASE_ERR_INPUT, mdl_el_loc(rd, c),
              "body '%s' has a second <rotation>; give all rotations of a joint in one, e.g. "
              "dofs=\"a b c\" axes=\"1 2 3\"",
              b->name);
      break;
    }
    mdl_span ds, as;
    int dst[8], dln[8], ast[8], aln[8];
    mdl_get_attr(rd, c, "dofs", &ds);
    mdl_get_attr(rd, c, "axes", &as);
    int nd = split_words(&ds, dst, dln, 8), na = split_words(&as, ast, aln, 8);
    if (nd == 2) {
      mdl_err(&rd->r, BASE_ERR_INPUT, mdl_span_dloc(&ds, dst[1]),
              "body '%s' has 2 rotations, but a joint allows 0, 1 or 3; model two rotations with "
              "a massless intermediate body: a body with the first rotation, and this body as its "
              "child with the second",
              b->name);
      continue;
    }
    if (nd > 3) {
      mdl_err(&rd->r, BASE_ERR_INPUT, mdl_span_dloc(&ds, dst[3]),
              "body '%s' has %d rotations, but a joint allows 0, 1 or 3", b->name, nd);
      continue;
    }
    if (na != nd) {
      mdl_err(&rd->r, BASE_ERR_INPUT,
              na > nd ? mdl_span_dloc(&as, ast[nd]) : mdl_attr_loc(rd, c, "axes"),
              "rotation of body '%s' has %d dof%s but %d ax%s", b->name, nd, nd == 1 ? "" : "s", na,
              na == 1 ? "is" : "es");
      continue;
    }
    int bad = 0;
    for (int k = 0; k < na; k++) {
      char w[16] = "";
      snprintf(w, sizeof w, "%.*s", aln[k], as.s + ast[k]);
      char* end;
      long v = strtol(w, &end, 10);
      if (*end || v < 1 || v > 3) {
        mdl_err(&rd->r, BASE_ERR_INPUT, mdl_span_dloc(&as, ast[k]),
                "rotation axis '%s' of body '%s' must be 1, 2 or 3", w, b->name);
        bad = 1;
        break;
      }
      if (k > 0 && v == b->rot_axes[k - 1]) {
        mdl_err(&rd->r, BASE_ERR_INPUT, mdl_span_dloc(&as, ast[k]),
                "rotation axes of body '%s' repeat axis %ld in a row; consecutive rotations need "
                "different axes (e.g. 1 2 3 or 3 1 3)",
                b->name, v);
        bad = 1;
        break;
      }
      b->rot_axes[k] = (int)v;
    }
    if (bad) continue;
    const char* coords = attr_str(rd, c, "coordinates", "angles");
    if (!strcmp(coords, "euler") && nd != 3) {
      mdl_err(&rd->r, BASE_ERR_INPUT, mdl_attr_loc(rd, c, "coordinates"),
              "rotation of body '%s' has %d dof; coordinates=\"euler\" (Euler parameters) needs a "
              "joint of 3 rotations",
              b->name, nd);
      continue;
    }
    b->nrot = nd;
    int nc0 = m->ncoords;
    for (int k = 0; k < nd; k++)
      add_dof(rd, bi, 1, k, word_dup(rd, &ds, dst[k], dln[k]), mdl_span_loc(&ds, dst[k]),
              &b->rot_dof[k]);
    if (strcmp(coords, "euler") || !m->coords || m->ncoords != nc0 + 3) continue;
    /* four Euler parameters in place of the three angles' coordinates */
    b->euler = 1;
    base_loc cl = mdl_attr_loc(rd, c, "coordinates");
    m->ncoords = nc0;
    for (int k = 0; k < 4; k++) {
      mdl_coord* q = &m->coords[nc0 + k];
      static const char* const fmt[4] = {"q_%s_e0", "q_%s_e1", "q_%s_e2", "q_%s_e3"};
      q->name = str_printf(rd, fmt[k], b->name);
      q->dof = b->rot_dof[0];
      q->euler = k;
      declare(rd, q->name, MDL_NK_EULER, nc0 + k, cl, NULL);
    }
    for (int k = 0; k < 3; k++) m->dof_coord[b->rot_dof[k]] = nc0;
    m->ncoords = nc0 + 4;
  }
}

/* pass 1: every declared name, in document order */
static void declare_all(mdl_xreader* rd) {
  mdl_model* m = rd->r.m;
  int ndof = 0, nsmall = 0, nrotel = 0;
  for (xmlNode* c = rd->root->children; c; c = c->next) {
    if (is(c, "parameter"))
      m->nparams++;
    else if (is(c, "input"))
      m->ninputs++;
    else if (is(c, "point"))
      rd->nuser_points++;
    else if (is(c, "force") || is(c, "lineforce") || is(c, "moment"))
      m->nloads++;
    else if (is(c, "output"))
      m->noutputs++;
    else if (is(c, "initial"))
      rd->ninitial_el++;
    else if (is(c, "nominal"))
      rd->nnominal_el++;
    else if (is(c, "small")) {
      rd->nsmall_el++;
      nsmall += count_words_attr(rd, c, "names");
    } else if (is(c, "body")) {
      m->nbodies++;
      for (xmlNode* j = c->children; j; j = j->next) {
        if (is(j, "translation")) ndof++;
        if (is(j, "rotation")) ndof += 3, nrotel++;
      }
      if (m->nbodies == MDL_MAX_BODIES + 1)
        mdl_err(&rd->r, BASE_ERR_LIMIT, mdl_el_loc(rd, c),
                "too many bodies: this is body %d, the limit is %d", m->nbodies, MDL_MAX_BODIES);
    }
    int nitems = m->nparams + m->ninputs + rd->nuser_points + m->nloads + m->noutputs +
                 rd->ninitial_el + rd->nsmall_el;
    if (nitems == MDL_MAX_ITEMS + 1)
      mdl_err(&rd->r, BASE_ERR_LIMIT, mdl_el_loc(rd, c),
              "too many elements: this is element %d besides the bodies, the limit is %d", nitems,
              MDL_MAX_ITEMS);
  }
  m->npoints = 1 + 2 * m->nbodies + rd->nuser_points;
  m->params = alloc_array(rd, m->nparams, sizeof *m->params);
  m->inputs = alloc_array(rd, m->ninputs, sizeof *m->inputs);
  m->bodies = alloc_array(rd, m->nbodies, sizeof *m->bodies);
  m->dofs = alloc_array(rd, ndof, sizeof *m->dofs);
  m->points = alloc_array(rd, m->npoints, sizeof *m->points);
  m->loads = alloc_array(rd, m->nloads, sizeof *m->loads);
  m->outputs = alloc_array(rd, m->noutputs, sizeof *m->outputs);
  m->small = alloc_array(rd, nsmall, sizeof *m->small);
  m->small_is_speed = alloc_array(rd, nsmall, sizeof *m->small_is_speed);
  /* at most one more coordinate than dofs per rotation (Euler parameters) */
  m->coords = alloc_array(rd, ndof + nrotel, sizeof *m->coords);
  m->dof_coord = alloc_array(rd, ndof, sizeof *m->dof_coord);
  m->q_start = alloc_array(rd, ndof, sizeof *m->q_start);
  m->u_start = alloc_array(rd, ndof, sizeof *m->u_start);
  for (int i = 0; i < ndof && m->q_start && m->u_start; i++) m->q_start[i] = m->u_start[i] = 0;
  m->q_nominal = alloc_array(rd, ndof, sizeof *m->q_nominal);
  m->u_nominal = alloc_array(rd, ndof, sizeof *m->u_nominal);
  for (int i = 0; i < ndof && m->q_nominal && m->u_nominal; i++)
    m->q_nominal[i] = m->u_nominal[i] = 0;
  rd->param_el = alloc_array(rd, m->nparams, sizeof *rd->param_el);
  rd->body_el = alloc_array(rd, m->nbodies, sizeof *rd->body_el);
  rd->point_el = alloc_array(rd, rd->nuser_points, sizeof *rd->point_el);
  rd->load_el = alloc_array(rd, m->nloads, sizeof *rd->load_el);
  rd->output_el = alloc_array(rd, m->noutputs, sizeof *rd->output_el);
  rd->small_el = alloc_array(rd, rd->nsmall_el, sizeof *rd->small_el);
  rd->initial_el = alloc_array(rd, rd->ninitial_el, sizeof *rd->initial_el);
  rd->nominal_el = alloc_array(rd, rd->nnominal_el, sizeof *rd->nominal_el);

  /* N's origin, then each body's origin and mass center, then the points of the file */
  base_loc rloc = mdl_el_loc(rd, rd->root);
  mdl_point* n0 = &m->points[0];
  n0->name = "N.origin";
  n0->body = -1;
  n0->loc = rloc;
  for (int k = 0; k < 3; k++) n0->at[k] = num_node(rd, 0, rloc);

  int ip = 0, ii = 0, ib = 0, ipt = 0, il = 0, io = 0, is_ = 0, iin = 0, inom = 0;
  m->ndofs = 0;
  m->ncoords = 0;
  for (xmlNode* c = rd->root->children; c; c = c->next) {
    if (c->type != XML_ELEMENT_NODE) continue;
    base_loc nloc = mdl_attr_loc(rd, c, "name");
    if (is(c, "parameter")) {
      mdl_param* p = &m->params[ip];
      p->name = attr_str(rd, c, "name", "");
      p->unit = attr_str(rd, c, "unit", "");
      p->description = attr_str(rd, c, "description", "");
      p->loc = nloc;
      rd->param_el[ip] = c;
      declare(rd, p->name, MDL_NK_PARAM, ip++, nloc, NULL);
    } else if (is(c, "input")) {
      mdl_input* in = &m->inputs[ii];
      in->name = attr_str(rd, c, "name", "");
      in->unit = attr_str(rd, c, "unit", "");
      in->description = attr_str(rd, c, "description", "");
      in->loc = nloc;
      attr_double(rd, c, "start", &in->start);
      declare(rd, in->name, MDL_NK_INPUT, ii++, nloc, NULL);
    } else if (is(c, "body")) {
      mdl_body* b = &m->bodies[ib];
      b->name = attr_str(rd, c, "name", "");
      b->loc = nloc;
      b->parent = -1;
      b->origin_point = 1 + 2 * ib;
      b->cm_point = 2 + 2 * ib;
      mdl_point* o = &m->points[b->origin_point];
      o->name = str_printf(rd, "%s.origin", b->name);
      o->body = ib;
      o->loc = nloc;
      for (int k = 0; k < 3; k++) o->at[k] = num_node(rd, 0, nloc);
      mdl_point* cm = &m->points[b->cm_point];
      cm->name = str_printf(rd, "%s.cm", b->name);
      cm->body = ib;
      cm->is_cm = 1;
      cm->loc = nloc;
      rd->body_el[ib] = c;
      declare(rd, b->name, MDL_NK_BODY, ib, nloc, NULL);
      read_joint(rd, c, ib);
      ib++;
    } else if (is(c, "point")) {
      int pi = 1 + 2 * m->nbodies + ipt;
      mdl_point* p = &m->points[pi];
      p->name = attr_str(rd, c, "name", "");
      p->loc = nloc;
      rd->point_el[ipt++] = c;
      declare(rd, p->name, MDL_NK_POINT, pi, nloc, NULL);
    } else if (is(c, "force") || is(c, "lineforce") || is(c, "moment")) {
      mdl_load* l = &m->loads[il];
      l->kind = is(c, "force") ? MDL_FORCE : is(c, "moment") ? MDL_MOMENT : MDL_LINEFORCE;
      l->name = attr_str(rd, c, "name", "");
      l->loc = nloc;
      l->body = -1;
      l->point = l->point2 = -1;
      l->reaction = -2;
      rd->load_el[il] = c;
      declare(rd, l->name, MDL_NK_LOAD, il++, nloc, NULL);
    } else if (is(c, "output")) {
      mdl_output* o = &m->outputs[io];
      o->name = attr_str(rd, c, "name", "");
      o->unit = attr_str(rd, c, "unit", "");
      o->description = attr_str(rd, c, "description", "");
      o->loc = nloc;
      rd->output_el[io] = c;
      declare(rd, o->name, MDL_NK_OUTPUT, io++, nloc, NULL);
    } else if (is(c, "gravity") || is(c, "experiment")) {
      xmlNode** slot = is(c, "gravity") ? &rd->gravity_el : &rd->experiment_el;
      if (*slot)
        mdl_err(&rd->r, BASE_ERR_INPUT, mdl_el_loc(rd, c), "<%s> is given twice (first at line %d)",
                (const char*)c->name, mdl_el_loc(rd, *slot).line);
      else
        *slot = c;
    } else if (is(c, "small")) {
      rd->small_el[is_++] = c;
    } else if (is(c, "initial")) {
      rd->initial_el[iin++] = c;
    } else if (is(c, "nominal")) {
      rd->nominal_el[inom++] = c;
    }
  }
}

/* parses `attr` into exactly `count` expressions; 0 when absent, -1 on error */
static int parse_attr(mdl_xreader* rd, xmlNode* el, const char* attr, int count, const char* what,
                      mdl_ast** out, base_loc* starts) {
  mdl_span sp;
  if (!mdl_get_attr(rd, el, attr, &sp)) return 0;
  mdl_ast* tmp[16];
  base_loc st[16];
  int n = mdl_parse_list(tmp, st, 16, mdl_xr_arena(rd), &sp, rd->r.d);
  if (n < 0) return -1;
  if (n != count) {
    if (count == 1)
      mdl_err(&rd->r, BASE_ERR_INPUT, st[1], "%s must be one expression, but has %d values", what,
              n);
    else
      mdl_err(&rd->r, BASE_ERR_INPUT, n > count ? st[count] : mdl_attr_loc(rd, el, attr),
              "%s needs %d comma-separated values, but has %d", what, count, n);
    return -1;
  }
  for (int i = 0; i < n; i++) {
    out[i] = tmp[i];
    starts[i] = st[i];
  }
  return 1;
}

/* one typed expression attribute; -1 on error, 0 absent, 1 read */
static int expr_attr(mdl_xreader* rd, xmlNode* el, const char* attr, int count, mdl_type want,
                     const mdl_cx* cx, mdl_ast** out, base_loc* starts) {
  int rc = parse_attr(rd, el, attr, count, cx->what, out, starts);
  if (rc <= 0) return rc;
  for (int i = 0; i < count; i++)
    if (mdl_check_expr(&rd->r, out[i], starts[i], want, cx) < 0) return -1;
  return 1;
}

static const char* whatf(mdl_xreader* rd, const char* fmt, const char* name) {
  return str_printf(rd, fmt, name);
}

static mdl_cx cx_make(const char* what, int allow) {
  mdl_cx cx = {what, allow, -1, -2, -2};
  return cx;
}

/* a body name (or N) in an attribute: the index, -1 for N; -3 after an error */
static int body_ref(mdl_xreader* rd, xmlNode* el, const char* attr, const char* role) {
  const char* v = attr_str(rd, el, attr, NULL);
  base_loc l = mdl_attr_loc(rd, el, attr);
  if (!v) return -3;
  if (strcmp(v, "N") == 0) return -1;
  const mdl_name* nm = mdl_names_find(&rd->r.names, v);
  if (nm && nm->kind == MDL_NK_BODY) return nm->index;
  if (nm) {
    mdl_err(&rd->r, BASE_ERR_NAME, l, "%s '%s' is %s, not a body", role, v,
            mdl_name_kind_what(nm->kind));
  } else {
    const char* s = mdl_names_suggest(&rd->r.names, v, 1u << MDL_NK_BODY);
    if (s)
      mdl_err(&rd->r, BASE_ERR_NAME, l, "unknown body '%s' (%s); did you mean '%s'?", v, role, s);
    else
      mdl_err(&rd->r, BASE_ERR_NAME, l, "unknown body '%s' (%s)", v, role);
  }
  return -3;
}

/* a point name in an attribute (P, B.origin, B.cm, N.origin): index into points, -1 on error */
static int point_ref(mdl_xreader* rd, xmlNode* el, const char* attr, const char* role) {
  const char* v = attr_str(rd, el, attr, NULL);
  base_loc l = mdl_attr_loc(rd, el, attr);
  if (!v) return -1;
  mdl_model* m = rd->r.m;
  const char* dot = strchr(v, '.');
  if (dot) {
    char prefix[256];
    snprintf(prefix, sizeof prefix, "%.*s", (int)(dot - v), v);
    int b = -2;
    if (strcmp(prefix, "N") == 0) {
      b = -1;
    } else {
      const mdl_name* nm = mdl_names_find(&rd->r.names, prefix);
      if (nm && nm->kind == MDL_NK_BODY) b = nm->index;
    }
    if (b == -1 && strcmp(dot, ".origin") == 0) return 0;
    if (b >= 0 && strcmp(dot, ".origin") == 0) return m->bodies[b].origin_point;
    if (b >= 0 && strcmp(dot, ".cm") == 0) return m->bodies[b].cm_point;
    mdl_err(&rd->r, BASE_ERR_NAME, l, "%s '%s' is not a point (a point is P, B.origin or B.cm)",
            role, v);
    return -1;
  }
  const mdl_name* nm = mdl_names_find(&rd->r.names, v);
  if (nm && nm->kind == MDL_NK_POINT) return nm->index;
  if (nm && nm->kind == MDL_NK_BODY) {
    mdl_err(&rd->r, BASE_ERR_NAME, l, "%s '%s' is a body; use %s.origin or %s.cm", role, v, v, v);
  } else if (nm) {
    mdl_err(&rd->r, BASE_ERR_NAME, l, "%s '%s' is %s, not a point", role, v,
            mdl_name_kind_what(nm->kind));
  } else {
    const char* s = mdl_names_suggest(&rd->r.names, v, 1u << MDL_NK_POINT);
    if (s)
      mdl_err(&rd->r, BASE_ERR_NAME, l, "unknown point '%s' (%s); did you mean '%s'?", v, role, s);
    else
      mdl_err(&rd->r, BASE_ERR_NAME, l, "unknown point '%s' (%s)", v, role);
  }
  return -1;
}

/* parents: defined earlier, no cycles */
static void resolve_parents(mdl_xreader* rd) {
  mdl_model* m = rd->r.m;
  int* raw = alloc_array(rd, m->nbodies, sizeof *raw);
  int nerr = rd->r.d->nerrors;
  for (int i = 0; i < m->nbodies; i++) raw[i] = body_ref(rd, rd->body_el[i], "parent", "parent");
  for (int i = 0; i < m->nbodies; i++) {
    mdl_body* b = &m->bodies[i];
    base_loc l = mdl_attr_loc(rd, rd->body_el[i], "parent");
    b->parent = raw[i] < -1 ? -1 : raw[i];
    if (raw[i] < i) continue;
    if (raw[i] == i) {
      mdl_err(&rd->r, BASE_ERR_INPUT, l, "body '%s' cannot be its own parent", b->name);
      continue;
    }
    /* a later parent: a cycle if the chain comes back here, else just out of order */
    char chain[400];
    int len = snprintf(chain, sizeof chain, "%s", b->name);
    int k = raw[i], steps = 0, cycle = 0;
    while (k >= 0 && steps++ <= m->nbodies) {
      if (len < (int)sizeof chain)
        len += snprintf(chain + len, sizeof chain - (size_t)len, " -> %s", m->bodies[k].name);
      if (k == i) {
        cycle = 1;
        break;
      }
      k = raw[k];
    }
    if (cycle)
      mdl_err(&rd->r, BASE_ERR_INPUT, l, "bodies form a parent cycle: %s", chain);
    else
      mdl_err(&rd->r, BASE_ERR_INPUT, l,
              "body '%s' comes before its parent '%s' (line %d); a body must follow its parent",
              b->name, m->bodies[raw[i]].name, m->bodies[raw[i]].loc.line);
  }
  rd->r.tree_ok = rd->r.d->nerrors == nerr;
}

static void read_params(mdl_xreader* rd) {
  mdl_model* m = rd->r.m;
  for (int i = 0; i < m->nparams; i++) {
    mdl_param* p = &m->params[i];
    mdl_cx cx = cx_make(whatf(rd, "value of parameter '%s'", p->name), 0);
    cx.param_limit = i;
    base_loc st;
    if (expr_attr(rd, rd->param_el[i], "value", 1, MDL_SCALAR, &cx, &p->expr, &st) <= 0) {
      p->value = NAN;
      continue;
    }
    p->value = mdl_eval_const(m, p->expr);
    if (!isfinite(p->value))
      mdl_err(&rd->r, BASE_ERR_MATH, st, "value of parameter '%s' is not a finite number (%g)",
              p->name, p->value);
  }
}

static double norm3(const double v[3]) { return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

static void cross3(double out[3], const double a[3], const double b[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

/* a constant vector fixed in one frame, as a unit 3-vector; -1 when zero, -2 when not finite */
static int unit_value(double u[3], const mdl_model* m, const mdl_ast* e) {
  if (mdl_eval_any(u, m, e) != 1) return -1;
  double n = norm3(u);
  if (!isfinite(n)) return -2;
  if (!(n > 0)) return -1;
  for (int k = 0; k < 3; k++) u[k] /= n;
  return 0;
}

static const char* const xyz[3] = {"x", "y", "z"};

static void check_inertia(mdl_xreader* rd, const mdl_body* b, base_loc l) {
  static const char* const parts[6] = {"Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz"};
  double I[6], lam[3];
  if (mdl_check_finite(&rd->r, b->inertia, 6, whatf(rd, "inertia of body '%s'", b->name), parts))
    return;
  for (int k = 0; k < 6; k++) I[k] = mdl_eval_const(rd->r.m, b->inertia[k]);
  mdl_sym3_eig(lam, I);
  double scale = fmax(fabs(lam[0]), fabs(lam[2]));
  double tol = 1e-9 * scale;
  if (lam[0] < -tol) {
    mdl_err(&rd->r, BASE_ERR_MATH, l,
            "inertia of body '%s' is not positive semi-definite: principal moments %g, %g, %g",
            b->name, lam[0], lam[1], lam[2]);
    return;
  }
  if (lam[2] > lam[0] + lam[1] + tol)
    mdl_warn(&rd->r, l,
             "inertia of body '%s' violates the triangle inequality of principal moments "
             "(%g > %g + %g): no rigid body has it; used as given",
             b->name, lam[2], lam[0], lam[1]);
}

static void read_body(mdl_xreader* rd, int bi) {
  mdl_model* m = rd->r.m;
  mdl_body* b = &m->bodies[bi];
  xmlNode* el = rd->body_el[bi];
  base_loc st[6];
  mdl_cx cx = cx_make(whatf(rd, "mass of body '%s'", b->name), 0);
  int rc = expr_attr(rd, el, "mass", 1, MDL_SCALAR, &cx, &b->mass, st);
  if (rc == 0) b->mass = num_node(rd, 0, b->loc);
  if (rc >= 0) {
    double mass = mdl_eval_const(m, b->mass);
    if (!isfinite(mass))
      mdl_err(&rd->r, BASE_ERR_MATH, st[0], "mass of body '%s' is not a finite number", b->name);
    else if (mass < 0)
      mdl_err(&rd->r, BASE_ERR_MATH, st[0], "mass of body '%s' is negative (%g)", b->name, mass);
  }
  cx.what = whatf(rd, "cm of body '%s'", b->name);
  rc = expr_attr(rd, el, "cm", 3, MDL_SCALAR, &cx, b->cm, st);
  if (rc == 0)
    for (int k = 0; k < 3; k++) b->cm[k] = num_node(rd, 0, b->loc);
  if (rc > 0) mdl_check_finite(&rd->r, b->cm, 3, cx.what, xyz);
  for (int k = 0; k < 3; k++) m->points[b->cm_point].at[k] = b->cm[k];
  cx.what = whatf(rd, "joint of body '%s'", b->name);
  rc = expr_attr(rd, el, "joint", 3, MDL_SCALAR, &cx, b->joint, st);
  if (rc == 0)
    for (int k = 0; k < 3; k++) b->joint[k] = num_node(rd, 0, b->loc);
  if (rc > 0) mdl_check_finite(&rd->r, b->joint, 3, cx.what, xyz);
  cx.what = whatf(rd, "inertia of body '%s'", b->name);
  rc = expr_attr(rd, el, "inertia", 6, MDL_SCALAR, &cx, b->inertia, st);
  if (rc == 0)
    for (int k = 0; k < 6; k++) b->inertia[k] = num_node(rd, 0, b->loc);
  if (rc > 0) check_inertia(rd, b, mdl_attr_loc(rd, el, "inertia"));

  /* joint directions: constants fixed in the parent */
  mdl_cx dcx = cx_make(NULL, MDL_ALLOW_UNITS);
  dcx.frame = b->parent;
  dcx.self = bi;
  double dirs[3][3];
  int nt = 0, dirs_ok = 1;
  for (xmlNode* c = el->children; c && nt < b->ntrans; c = c->next) {
    if (!is(c, "translation")) continue;
    const char* dof = m->dofs[b->trans_dof[nt]].name;
    dcx.what = whatf(rd, "direction of translation '%s'", dof);
    if (expr_attr(rd, c, "direction", 1, MDL_VECTOR, &dcx, &b->trans_dir[nt], st) <= 0) {
      dirs_ok = 0;
      nt++;
      continue;
    }
    int uv = unit_value(dirs[nt], m, b->trans_dir[nt]);
    if (uv < 0) {
      mdl_err(&rd->r, BASE_ERR_MATH, st[0], "direction of translation '%s' is %s", dof,
              uv == -2 ? "not finite" : "zero");
      dirs_ok = 0;
    } else if (dirs_ok && nt == 1) {
      double x[3];
      cross3(x, dirs[0], dirs[1]);
      if (norm3(x) < 1e-9)
        mdl_err(&rd->r, BASE_ERR_MATH, st[0],
                "directions of translations '%s' and '%s' are parallel",
                m->dofs[b->trans_dof[0]].name, dof);
    } else if (dirs_ok && nt == 2) {
      double x[3];
      cross3(x, dirs[0], dirs[1]);
      double det = x[0] * dirs[2][0] + x[1] * dirs[2][1] + x[2] * dirs[2][2];
      if (fabs(det) < 1e-9)
        mdl_err(&rd->r, BASE_ERR_MATH, st[0],
                "directions of translations '%s', '%s' and '%s' lie in one plane",
                m->dofs[b->trans_dof[0]].name, m->dofs[b->trans_dof[1]].name, dof);
    }
    nt++;
  }
  if (b->nrot == 0) return;
  xmlNode* rel = NULL;
  for (xmlNode* c = el->children; c && !rel; c = c->next)
    if (is(c, "rotation")) rel = c;
  if (!rel) return;
  double rot[3] = {0, 0, 0}, ref[3] = {0, 0, 0};
  int i1 = b->rot_axes[0];
  rot[i1 - 1] = 1;
  ref[i1 % 3] = 1;
  base_loc rst, fst;
  dcx.what = whatf(rd, "rot of body '%s'", b->name);
  int hr = expr_attr(rd, rel, "rot", 1, MDL_VECTOR, &dcx, &b->d_rot, &rst);
  dcx.what = whatf(rd, "ref of body '%s'", b->name);
  int hf = expr_attr(rd, rel, "ref", 1, MDL_VECTOR, &dcx, &b->d_ref, &fst);
  if (hr < 0 || hf < 0) return;
  int uv = hr > 0 ? unit_value(rot, m, b->d_rot) : 0;
  if (uv < 0) {
    mdl_err(&rd->r, BASE_ERR_MATH, rst, "rot of body '%s' is %s", b->name,
            uv == -2 ? "not finite" : "zero");
    return;
  }
  uv = hf > 0 ? unit_value(ref, m, b->d_ref) : 0;
  if (uv < 0) {
    mdl_err(&rd->r, BASE_ERR_MATH, fst, "ref of body '%s' is %s", b->name,
            uv == -2 ? "not finite" : "zero");
    return;
  }
  double x[3];
  cross3(x, rot, ref);
  if (norm3(x) < 1e-9) {
    if (hf > 0)
      mdl_err(&rd->r, BASE_ERR_MATH, fst,
              "ref of body '%s' is parallel to rot, so the two cannot fix the body's axes",
              b->name);
    else
      mdl_err(&rd->r, BASE_ERR_MATH, rst,
              "rot of body '%s' is parallel to the default ref (parent axis %d); give ref too",
              b->name, i1 % 3 + 1);
  }
}

static void read_points(mdl_xreader* rd) {
  mdl_model* m = rd->r.m;
  for (int k = 0; k < rd->nuser_points; k++) {
    mdl_point* p = &m->points[1 + 2 * m->nbodies + k];
    xmlNode* el = rd->point_el[k];
    int b = body_ref(rd, el, "body", "body of a point");
    p->body = b < -1 ? -1 : b;
    mdl_cx cx = cx_make(whatf(rd, "position of point '%s'", p->name), 0);
    base_loc st[3];
    if (expr_attr(rd, el, "at", 3, MDL_SCALAR, &cx, p->at, st) > 0)
      mdl_check_finite(&rd->r, p->at, 3, cx.what, xyz);
  }
}

static void read_loads(mdl_xreader* rd) {
  mdl_model* m = rd->r.m;
  for (int i = 0; i < m->nloads; i++) {
    mdl_load* l = &m->loads[i];
    xmlNode* el = rd->load_el[i];
    base_loc st;
    if (l->kind == MDL_LINEFORCE) {
      l->point = point_ref(rd, el, "point1", "point1");
      l->point2 = point_ref(rd, el, "point2", "point2");
      if (l->point >= 0 && l->point == l->point2)
        mdl_err(&rd->r, BASE_ERR_INPUT, mdl_attr_loc(rd, el, "point2"),
                "lineforce '%s' joins point '%s' to itself", l->name, m->points[l->point].name);
      else if (l->point >= 0 && l->point2 >= 0 &&
               m->points[l->point].body == m->points[l->point2].body)
        mdl_warn(&rd->r, mdl_attr_loc(rd, el, "point2"),
                 "lineforce '%s' joins two points of '%s': it has no effect", l->name,
                 m->points[l->point].body < 0 ? "N" : m->bodies[m->points[l->point].body].name);
      mdl_cx cx = cx_make(whatf(rd, "magnitude of lineforce '%s'", l->name),
                          MDL_ALLOW_UNITS | MDL_ALLOW_VARYING | MDL_ALLOW_LENGTH);
      expr_attr(rd, el, "magnitude", 1, MDL_SCALAR, &cx, &l->expr, &st);
      continue;
    }
    const char* kind = l->kind == MDL_FORCE ? "force" : "moment";
    int b = body_ref(rd, el, "body", "body acted on");
    l->body = b < -1 ? -1 : b;
    if (l->kind == MDL_FORCE) {
      l->point = point_ref(rd, el, "point", "point of application");
      if (b >= -1 && l->point >= 0 && m->points[l->point].body != b)
        mdl_err(&rd->r, BASE_ERR_INPUT, mdl_attr_loc(rd, el, "point"),
                "point '%s' of force '%s' is fixed in '%s', not in '%s' (a force acts at a point "
                "of its body)",
                m->points[l->point].name, l->name,
                m->points[l->point].body < 0 ? "N" : m->bodies[m->points[l->point].body].name,
                b < 0 ? "N" : m->bodies[b].name);
    }
    xmlChar* r = xmlGetProp(el, BAD_CAST "reaction");
    if (r) {
      xmlFree(r);
      int rb = body_ref(rd, el, "reaction", "reaction body");
      l->reaction = rb < -1 ? -2 : rb;
      if (rb >= -1 && rb == b)
        mdl_err(&rd->r, BASE_ERR_INPUT, mdl_attr_loc(rd, el, "reaction"),
                "%s '%s' has its reaction on the body it acts on", kind, l->name);
    }
    mdl_cx cx = cx_make(NULL, MDL_ALLOW_UNITS | MDL_ALLOW_VARYING);
    cx.what = str_printf(
        rd, l->kind == MDL_FORCE ? "vector of force '%s'" : "vector of moment '%s'", l->name);
    expr_attr(rd, el, "vector", 1, MDL_VECTOR, &cx, &l->expr, &st);
    /* on N alone it moves nothing: said, since it is most likely a body name left out */
    if (b == -1 && l->reaction == -2)
      mdl_warn(&rd->r, mdl_attr_loc(rd, el, "body"),
               "%s '%s' acts on N and has no reaction body: it has no effect on the model", kind,
               l->name);
  }
}

/* a coordinate q_<dof> or speed u_<dof> named in <small> or <initial>; NULL after an error */
static const mdl_name* state_ref(mdl_xreader* rd, const char* name, base_loc l, const char* el,
                                 const char* role) {
  const mdl_name* nm = name ? mdl_names_find(&rd->r.names, name) : NULL;
  if (!nm) {
    char q[300];
    snprintf(q, sizeof q, "q_%s", name ? name : "");
    const char* s = mdl_names_suggest(&rd->r.names, name ? name : "",
                                      (1u << MDL_NK_COORD) | (1u << MDL_NK_SPEED));
    if (mdl_names_find(&rd->r.names, q))
      mdl_err(&rd->r, BASE_ERR_NAME, l,
              "%s: unknown name '%s'; the coordinate of dof '%s' is 'q_%s' and its speed 'u_%s'",
              el, name, name, name, name);
    else if (s)
      mdl_err(&rd->r, BASE_ERR_NAME, l, "%s: unknown name '%s'; did you mean '%s'?", el, name, s);
    else
      mdl_err(&rd->r, BASE_ERR_NAME, l, "%s: unknown name '%s'", el, name);
    return NULL;
  }
  if (nm->kind != MDL_NK_COORD && nm->kind != MDL_NK_SPEED) {
    mdl_err(&rd->r, BASE_ERR_NAME, l,
            "%s: '%s' is %s; only coordinates q_<dof> and speeds u_<dof> %s", el, name,
            mdl_name_kind_what(nm->kind), role);
    return NULL;
  }
  return nm;
}

/* start values (<initial>) or nominals (<nominal>, > 0) of states: constants, evaluated with
 * the parameters' values */
static void read_state_values(mdl_xreader* rd, xmlNode** els, int nels, const char* el_name,
                              double* q_dst, double* u_dst) {
  mdl_model* m = rd->r.m;
  const int nominal = q_dst == m->q_nominal;
  const char* what = nominal ? "nominal" : "initial value";
  xmlNode** first_q = alloc_array(rd, m->ndofs, sizeof *first_q);
  xmlNode** first_u = alloc_array(rd, m->ndofs, sizeof *first_u);
  for (int i = 0; i < m->ndofs && first_q && first_u; i++) first_q[i] = first_u[i] = NULL;
  for (int k = 0; k < nels; k++) {
    xmlNode* el = els[k];
    const char* name = attr_str(rd, el, "name", "");
    const mdl_name* nm = state_ref(rd, name, mdl_attr_loc(rd, el, "name"), el_name,
                                   nominal ? "have nominals" : "have initial values");
    if (!nm || !first_q || !first_u || !q_dst || !u_dst) continue;
    int speed = nm->kind == MDL_NK_SPEED;
    if (nominal && !speed && m->dofs[nm->index].is_rotation &&
        m->bodies[m->dofs[nm->index].body].euler) {
      mdl_err(&rd->r, BASE_ERR_INPUT, mdl_attr_loc(rd, el, "name"),
              "nominal: '%s' is an angle of body '%s', whose coordinates are Euler parameters "
              "(nominal 1); give nominals of its speeds only",
              name, m->bodies[m->dofs[nm->index].body].name);
      continue;
    }
    xmlNode** first = speed ? &first_u[nm->index] : &first_q[nm->index];
    if (*first) {
      mdl_err(&rd->r, BASE_ERR_INPUT, mdl_attr_loc(rd, el, "name"),
              "%s: '%s' is given twice (first at line %d)", el_name, name,
              mdl_el_loc(rd, *first).line);
      continue;
    }
    *first = el;
    mdl_cx cx = cx_make(whatf(rd, nominal ? "nominal of '%s'" : "initial value of '%s'", name), 0);
    mdl_ast* e;
    base_loc st;
    if (expr_attr(rd, el, "value", 1, MDL_SCALAR, &cx, &e, &st) <= 0) continue;
    double v = mdl_eval_const(m, e);
    if (!isfinite(v)) {
      mdl_err(&rd->r, BASE_ERR_MATH, st, "%s of '%s' is not a finite number (%g)", what, name, v);
      continue;
    }
    if (nominal && !(v > 0.0)) {
      mdl_err(&rd->r, BASE_ERR_MATH, st, "nominal of '%s' must be positive (it is %g)", name, v);
      continue;
    }
    (speed ? u_dst : q_dst)[nm->index] = v;
  }
}

double mdl_state_nominal(const mdl_model* m, int speed, int i) {
  const double* given = speed ? m->u_nominal : m->q_nominal;
  const double* start = speed ? m->u_start : m->q_start;
  if (given && given[i] > 0.0) return given[i];
  if (start && start[i] != 0.0) return fabs(start[i]);
  return 1.0;
}

void mdl_euler_from_angles(const int axes[3], const double q[3], double e[4]) {
  e[0] = 1, e[1] = e[2] = e[3] = 0;
  for (int k = 0; k < 3; k++) {
    /* e = e (x) (cos q/2, sin q/2 a): the Hamilton product with a rotation about axis a */
    double r[4] = {cos(0.5 * q[k]), 0, 0, 0}, p[4];
    r[axes[k]] = sin(0.5 * q[k]);
    p[0] = e[0] * r[0] - e[1] * r[1] - e[2] * r[2] - e[3] * r[3];
    p[1] = e[0] * r[1] + e[1] * r[0] + e[2] * r[3] - e[3] * r[2];
    p[2] = e[0] * r[2] - e[1] * r[3] + e[2] * r[0] + e[3] * r[1];
    p[3] = e[0] * r[3] + e[1] * r[2] - e[2] * r[1] + e[3] * r[0];
    memcpy(e, p, sizeof p);
  }
}

/* start values and nominals of the coordinates, from those of the dofs */
static void coord_values(mdl_xreader* rd) {
  mdl_model* m = rd->r.m;
  m->coord_start = alloc_array(rd, m->ncoords, sizeof *m->coord_start);
  m->coord_nominal = alloc_array(rd, m->ncoords, sizeof *m->coord_nominal);
  if (!m->coord_start || !m->coord_nominal || !m->q_start) return;
  for (int k = 0; k < m->ncoords; k++) {
    const mdl_coord* q = &m->coords[k];
    if (q->euler < 0) {
      m->coord_start[k] = m->q_start[q->dof];
      m->coord_nominal[k] = mdl_state_nominal(m, 0, q->dof);
      continue;
    }
    const mdl_body* b = &m->bodies[m->dofs[q->dof].body];
    double a[3], e[4];
    for (int j = 0; j < 3; j++) a[j] = m->q_start[b->rot_dof[j]];
    mdl_euler_from_angles(b->rot_axes, a, e);
    m->coord_start[k] = e[q->euler];
    m->coord_nominal[k] = 1.0;
  }
}

static void read_rest(mdl_xreader* rd) {
  mdl_model* m = rd->r.m;
  base_loc st;
  for (int i = 0; i < m->noutputs; i++) {
    mdl_output* o = &m->outputs[i];
    mdl_cx cx =
        cx_make(whatf(rd, "value of output '%s'", o->name), MDL_ALLOW_UNITS | MDL_ALLOW_VARYING);
    expr_attr(rd, rd->output_el[i], "value", 1, MDL_SCALAR, &cx, &o->expr, &st);
  }
  if (rd->gravity_el) {
    mdl_cx cx = cx_make("gravity", MDL_ALLOW_UNITS);
    cx.frame = -1;
    double g[3];
    if (expr_attr(rd, rd->gravity_el, "vector", 1, MDL_VECTOR, &cx, &m->gravity, &st) > 0 &&
        mdl_eval_any(g, m, m->gravity) == 1 && !(isfinite(g[0]) && isfinite(g[1]) && isfinite(g[2])))
      mdl_err(&rd->r, BASE_ERR_MATH, st, "gravity is not finite (%g, %g, %g)", g[0], g[1], g[2]);
  }
  for (int k = 0; k < rd->nsmall_el; k++) {
    mdl_span sp;
    if (!mdl_get_attr(rd, rd->small_el[k], "names", &sp)) continue;
    int ws[64], wl[64];
    int n = split_words(&sp, ws, wl, 64);
    for (int w = 0; w < n && w < 64; w++) {
      char* name = word_dup(rd, &sp, ws[w], wl[w]);
      base_loc l = mdl_span_loc(&sp, ws[w]);
      const mdl_name* nm = state_ref(rd, name, l, "small", "can be small");
      if (!nm) continue;
      int speed = nm->kind == MDL_NK_SPEED, dup = 0;
      if (!speed && m->dofs[nm->index].is_rotation && m->bodies[m->dofs[nm->index].body].euler) {
        mdl_err(&rd->r, BASE_ERR_INPUT, l,
                "small: '%s' is an angle of body '%s', whose coordinates are Euler parameters; "
                "only its speeds can be small",
                name, m->bodies[m->dofs[nm->index].body].name);
        continue;
      }
      for (int j = 0; j < m->nsmall; j++)
        if (m->small[j] == nm->index && m->small_is_speed[j] == speed) dup = 1;
      if (dup) continue;
      m->small[m->nsmall] = nm->index;
      m->small_is_speed[m->nsmall++] = speed;
    }
  }
  m->start_time = 0;
  m->stop_time = 1;
  m->step_size = 1e-3;
  m->tolerance = 1e-6;
  if (rd->experiment_el) {
    xmlNode* el = rd->experiment_el;
    m->has_experiment = 1;
    attr_double(rd, el, "start", &m->start_time);
    int has_stop = attr_double(rd, el, "stop", &m->stop_time);
    if (has_stop <= 0) m->stop_time = m->start_time + 1;
    attr_double(rd, el, "step", &m->step_size);
    attr_double(rd, el, "tolerance", &m->tolerance);
    if (!(m->stop_time > m->start_time))
      mdl_err(&rd->r, BASE_ERR_INPUT, mdl_attr_loc(rd, el, "stop"),
              "experiment stop (%g) must be after start (%g)", m->stop_time, m->start_time);
    if (!(m->step_size > 0))
      mdl_err(&rd->r, BASE_ERR_INPUT, mdl_attr_loc(rd, el, "step"),
              "experiment step must be positive");
    if (!(m->tolerance > 0))
      mdl_err(&rd->r, BASE_ERR_INPUT, mdl_attr_loc(rd, el, "tolerance"),
              "experiment tolerance must be positive");
  }
}

/* entities declared in a DOCTYPE are not expanded (the schema validator cannot see through
 * them, and the places of what they hold would be lost): the first reference to one is an error
 * at the reference itself */
static int refuse_entities(mdl_xreader* rd) {
  xmlDtdPtr dtd = rd->doc->intSubset;
  if (!dtd) return 0;
  const mdl_text* t = &rd->r.text;
  size_t best = (size_t)-1;
  const char* name = NULL;
  for (xmlNode* c = dtd->children; c; c = c->next) {
    if (c->type != XML_ENTITY_DECL || !c->name) continue;
    size_t k = strlen((const char*)c->name);
    for (const char* p = strchr(t->text, '&'); p; p = strchr(p + 1, '&')) {
      size_t at = (size_t)(p - t->text);
      if (strncmp(p + 1, (const char*)c->name, k) == 0 && p[k + 1] == ';' && at < best &&
          p > t->text && !(p[-1] == '!' || p[-1] == '%')) {
        /* inside the DOCTYPE itself a reference belongs to a declaration: skip those */
        const char* close = strstr(t->text, "]>");
        if (close && p < close) continue;
        best = at;
        name = (const char*)c->name;
        break;
      }
    }
  }
  if (!name) return 0;
  mdl_err(&rd->r, BASE_ERR_INPUT, mdl_text_loc(t, best, 1),
          "the entity '&%s;' is not supported: write out the text it stands for", name);
  return -1;
}

void mdl_free(mdl_model* m) {
  if (!m) return;
  base_arena_free(&m->arena);
  free(m);
}

/* a URDF document: converted into a model's text, which is read as any model file. Diagnostics of
 * that second reading would point into the converted text, so they keep only the file name. */
static mdl_model* read_urdf(mdl_xreader* rd, const char* path, const mdl_read_options* o) {
  base_diags* d = rd->r.d;
  base_buf conv = {0};
  int rc = mdl_urdf_convert(&conv, rd->root, &rd->r.text, o ? o->urdf : NULL, d);
  xmlFreeDoc(rd->doc);
  mdl_names_free(&rd->r.names);
  mdl_free(rd->r.m);
  if (rc < 0) {
    base_buf_free(&conv);
    return NULL;
  }
  if (o && o->converted) base_buf_puts(o->converted, conv.data);
  int n0 = d->n;
  mdl_model* m = mdl_read_string(conv.data, path, d);
  base_buf_free(&conv);
  for (int i = n0; i < d->n; i++) d->items[i].loc.line = d->items[i].loc.col = 0;
  return m;
}

mdl_model* mdl_read_string(const char* text, const char* path, base_diags* diags) {
  return mdl_read_string_opts(text, path, NULL, diags);
}

mdl_model* mdl_read_string_opts(const char* text, const char* path, const mdl_read_options* o,
                                base_diags* diags) {
  base_diags local;
  memset(&local, 0, sizeof local);
  if (!diags) diags = &local;
  if (!path) path = "<string>";
  int nerr0 = diags->nerrors;
  mdl_xreader rd;
  memset(&rd, 0, sizeof rd);
  mdl_model* m = calloc(1, sizeof *m);
  if (!m) {
    base_error(diags, BASE_ERR_MEMORY, (base_loc){path, 0, 0}, "out of memory");
    return NULL;
  }
  base_arena_init(&m->arena);
  rd.r.m = m;
  rd.r.d = diags;
  size_t len = strlen(text);
  char* copy = base_arena_alloc(&m->arena, len + 1);
  m->file = base_arena_strdup(&m->arena, path);
  if (!copy || !m->file || len > (size_t)0x7fffffff) {
    base_error(diags, BASE_ERR_MEMORY, (base_loc){path, 0, 0}, "model file too large");
    mdl_free(m);
    return NULL;
  }
  memcpy(copy, text, len + 1);
  mdl_text_init(&rd.r.text, &m->arena, copy, len, path, m->file);

  if (strspn(copy, " \t\r\n") == len) {
    base_error(diags, BASE_ERR_INPUT, (base_loc){path, 1, 1},
               "the model file is empty (a model is a <model> element)");
    goto fail;
  }
  xmlSetStructuredErrorFunc(&rd, mdl_on_xml_error);
  rd.doc = xmlReadMemory(copy, (int)len, path, NULL, XML_PARSE_NONET);
  xmlSetStructuredErrorFunc(NULL, NULL);
  if (!rd.doc || rd.xml_failed) {
    if (!rd.xml_failed)
      base_error(diags, BASE_ERR_INPUT, (base_loc){path, 1, 1}, "XML: cannot parse the model");
    goto fail;
  }
  if (refuse_entities(&rd) < 0) goto fail;
  rd.root = xmlDocGetRootElement(rd.doc);
  if (!rd.root) {
    base_error(diags, BASE_ERR_INPUT, (base_loc){path, 0, 0}, "XML: no root element");
    goto fail;
  }
  size_t cursor = 0;
  mdl_xml_index(&rd, rd.root, &cursor);
  if (!xmlStrcmp(rd.root->name, BAD_CAST "robot") && !rd.root->ns) {
    m = read_urdf(&rd, path, o);
    if (!m && diags->nerrors == nerr0)
      base_error(diags, BASE_ERR_INPUT, (base_loc){path, 0, 0}, "cannot read the URDF file");
    if (diags == &local) base_diags_free(&local);
    return m;
  }
  if (mdl_validate(&rd) < 0) goto fail;

  m->name = attr_str(&rd, rd.root, "name", "");
  m->description = attr_str(&rd, rd.root, "description", "");
  declare_all(&rd);
  resolve_parents(&rd);
  read_params(&rd);
  for (int i = 0; i < m->nbodies; i++) read_body(&rd, i);
  read_points(&rd);
  read_loads(&rd);
  read_rest(&rd);
  read_state_values(&rd, rd.initial_el, rd.ninitial_el, "initial", rd.r.m->q_start,
                    rd.r.m->u_start);
  read_state_values(&rd, rd.nominal_el, rd.nnominal_el, "nominal", rd.r.m->q_nominal,
                    rd.r.m->u_nominal);
  coord_values(&rd);
  if (diags->nerrors > nerr0) goto fail;
  xmlFreeDoc(rd.doc);
  mdl_names_free(&rd.r.names);
  if (diags == &local) base_diags_free(&local);
  return m;

fail:
  if (rd.doc) xmlFreeDoc(rd.doc);
  mdl_names_free(&rd.r.names);
  mdl_free(m);
  if (diags->nerrors == nerr0)
    base_error(diags, BASE_ERR_INPUT, (base_loc){path, 0, 0}, "cannot read the model");
  if (diags == &local) base_diags_free(&local);
  return NULL;
}

mdl_model* mdl_read_file(const char* path, base_diags* diags) {
  return mdl_read_file_opts(path, NULL, diags);
}

mdl_model* mdl_read_file_opts(const char* path, const mdl_read_options* o, base_diags* diags) {
  FILE* f = fopen(path, "rb");
  if (!f) {
    base_error(diags, BASE_ERR_IO, (base_loc){path, 0, 0}, "cannot open: %s", strerror(errno));
    return NULL;
  }
  const size_t limit = MDL_MAX_FILE_BYTES;
  struct stat st;
  if (fstat(fileno(f), &st) == 0 && S_ISREG(st.st_mode) && (uintmax_t)st.st_size > limit) {
    fclose(f);
    base_error(diags, BASE_ERR_LIMIT, (base_loc){path, 0, 0},
               "model file too large: %jd bytes, the limit is %zu (%zu MiB)", (intmax_t)st.st_size,
               limit, limit >> 20);
    return NULL;
  }
  /* what has no size (a pipe, a device) is read up to the limit and no further */
  char* s = NULL;
  size_t n = 0, cap = 0;
  for (;;) {
    if (n + 65536 + 1 > cap) {
      cap = cap ? 2 * cap : 131072;
      char* t = realloc(s, cap);
      if (!t) {
        free(s);
        fclose(f);
        base_error(diags, BASE_ERR_MEMORY, (base_loc){path, 0, 0}, "out of memory reading");
        return NULL;
      }
      s = t;
    }
    size_t k = fread(s + n, 1, 65536, f);
    n += k;
    if (n > limit) {
      free(s);
      fclose(f);
      base_error(diags, BASE_ERR_LIMIT, (base_loc){path, 0, 0},
                 "model file too large: more than %zu bytes (%zu MiB), the limit", limit,
                 limit >> 20);
      return NULL;
    }
    if (k < 65536) break;
  }
  int err = ferror(f);
  fclose(f);
  if (err) {
    free(s);
    base_error(diags, BASE_ERR_IO, (base_loc){path, 0, 0}, "cannot read: %s", strerror(errno));
    return NULL;
  }
  s[n] = 0;
  if (memchr(s, 0, n)) {
    size_t at = (size_t)((char*)memchr(s, 0, n) - s);
    int line = 1, col = 1;
    for (size_t i = 0; i < at; i++) {
      if (s[i] == '\n') line++, col = 1;
      else col++;
    }
    free(s);
    base_error(diags, BASE_ERR_INPUT, (base_loc){path, line, col},
               "not a text file (contains a NUL byte)");
    return NULL;
  }
  mdl_model* m = mdl_read_string_opts(s, path, o, diags);
  free(s);
  return m;
}
