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

/* where an element's start tag is in the raw text: '<' and one past '>' */
typedef struct {
  size_t start, end;
} elpos;

typedef struct {
  mdl_reader r;
  xmlDoc* doc;
  int xml_failed;
  xmlNode **param_el, **body_el, **point_el, **load_el, **output_el;
  xmlNode *gravity_el, *experiment_el, *root;
  xmlNode** small_el;
  xmlNode** initial_el;
  xmlNode** nominal_el;
  int nnominal_el;
  int nsmall_el, ninitial_el, nuser_points;
  const xmlNode* last_node; /* schema errors: one per element and attribute */
  char last_attr[128];
} reader;

static base_arena* arena(reader* rd) { return &rd->r.m->arena; }

static int is_ws(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

/* ---- positions of start tags in the raw text ---- */
static size_t skip_past(const char* t, size_t n, size_t i, const char* marker) {
  size_t k = strlen(marker);
  for (; i + k <= n; i++)
    if (memcmp(t + i, marker, k) == 0) return i + k;
  return n;
}

/* finds the next start tag from *cursor; it must be `qname` (start tags come in document order) */
int mdl_xml_find_start_tag(const char* t, size_t n, size_t* cursor, const char* qname, mdl_elpos* out) {
  size_t i = *cursor;
  while (i < n) {
    if (t[i] != '<') {
      i++;
      continue;
    }
    if (i + 4 <= n && memcmp(t + i, "<!--", 4) == 0) {
      i = skip_past(t, n, i + 4, "-->");
    } else if (i + 9 <= n && memcmp(t + i, "<![CDATA[", 9) == 0) {
      i = skip_past(t, n, i + 9, "]]>");
    } else if (i + 2 <= n && t[i + 1] == '?') {
      i = skip_past(t, n, i + 2, "?>");
    } else if (i + 2 <= n && t[i + 1] == '!') {
      /* DOCTYPE, maybe with an internal subset in [] */
      int depth = 0;
      for (i += 2; i < n; i++) {
        if (t[i] == '[') depth++;
        if (t[i] == ']') depth--;
        if (t[i] == '>' && depth <= 0) break;
      }
      i++;
    } else if (i + 2 <= n && t[i + 1] == '/') {
      i = skip_past(t, n, i + 2, ">");
    } else {
      size_t k = strlen(qname);
      if (i + 1 + k > n || memcmp(t + i + 1, qname, k) != 0 ||
          !(i + 1 + k == n || is_ws(t[i + 1 + k]) || t[i + 1 + k] == '>' || t[i + 1 + k] == '/'))
        return 0;
      char q = 0;
      size_t j = i + 1;
      for (; j < n; j++) {
        if (q) {
          if (t[j] == q) q = 0;
        } else if (t[j] == '"' || t[j] == '\'') {
          q = t[j];
        } else if (t[j] == '>') {
          break;
        }
      }
      out->start = i;
      out->end = j < n ? j + 1 : n;
      *cursor = out->end;
      return 1;
    }
  }
  return 0;
}

static void index_elements(reader* rd, xmlNode* node, size_t* cursor) {
  for (xmlNode* c = node; c; c = c->next) {
    if (c->type != XML_ELEMENT_NODE) continue;
    char qname[256];
    if (c->ns && c->ns->prefix)
      snprintf(qname, sizeof qname, "%s:%s", (const char*)c->ns->prefix, (const char*)c->name);
    else
      snprintf(qname, sizeof qname, "%s", (const char*)c->name);
    mdl_elpos p;
    c->_private = NULL;
    if (mdl_xml_find_start_tag(rd->r.text.text, rd->r.text.len, cursor, qname, &p)) {
      mdl_elpos* q = base_arena_alloc(arena(rd), sizeof *q);
      if (q) *q = p;
      c->_private = q;
    }
    index_elements(rd, c->children, cursor);
  }
}

/* the value of attribute `name` in a start tag: [*vs, *ve) */
int mdl_xml_find_attr(const char* t, const mdl_elpos* p, const char* name, size_t* vs, size_t* ve,
                     size_t* name_start) {
  size_t i = p->start + 1, end = p->end, k = strlen(name);
  while (i < end && !is_ws(t[i]) && t[i] != '>' && t[i] != '/') i++;
  for (;;) {
    while (i < end && is_ws(t[i])) i++;
    if (i >= end || t[i] == '>' || t[i] == '/') return 0;
    size_t ns = i;
    while (i < end && !is_ws(t[i]) && t[i] != '=' && t[i] != '>' && t[i] != '/') i++;
    size_t ne = i;
    while (i < end && is_ws(t[i])) i++;
    if (i >= end || t[i] != '=') return 0;
    i++;
    while (i < end && is_ws(t[i])) i++;
    if (i >= end || (t[i] != '"' && t[i] != '\'')) return 0;
    char q = t[i++];
    size_t s = i;
    while (i < end && t[i] != q) i++;
    if (i >= end) return 0;
    if (ne - ns == k && memcmp(t + ns, name, k) == 0) {
      if (name_start) *name_start = ns;
      *vs = s;
      *ve = i;
      return 1;
    }
    i++;
  }
}

static int put_utf8(char* s, unsigned long cp) {
  if (cp < 0x80) {
    s[0] = (char)cp;
    return 1;
  }
  if (cp < 0x800) {
    s[0] = (char)(0xC0 | (cp >> 6));
    s[1] = (char)(0x80 | (cp & 0x3F));
    return 2;
  }
  if (cp < 0x10000) {
    s[0] = (char)(0xE0 | (cp >> 12));
    s[1] = (char)(0x80 | ((cp >> 6) & 0x3F));
    s[2] = (char)(0x80 | (cp & 0x3F));
    return 3;
  }
  s[0] = (char)(0xF0 | (cp >> 18));
  s[1] = (char)(0x80 | ((cp >> 12) & 0x3F));
  s[2] = (char)(0x80 | ((cp >> 6) & 0x3F));
  s[3] = (char)(0x80 | (cp & 0x3F));
  return 4;
}

/* decodes a raw attribute value as XML does (references, whitespace normalisation), keeping for
 * every decoded byte the file offset it came from */
static int decode_attr(reader* rd, size_t vs, size_t ve, mdl_span* sp) {
  const char* t = rd->r.text.text;
  size_t cap = ve - vs + 4;
  char* s = base_arena_alloc(arena(rd), cap + 1);
  size_t* raw = base_arena_alloc(arena(rd), (cap + 1) * sizeof *raw);
  if (!s || !raw) return -1;
  size_t k = 0;
  for (size_t i = vs; i < ve;) {
    char c = t[i];
    if (c == '&') {
      size_t j = i + 1;
      while (j < ve && j < i + 12 && t[j] != ';') j++;
      if (j >= ve || t[j] != ';') return -1;
      const char* e = t + i + 1;
      size_t en = j - i - 1;
      char buf[4];
      int nb = 0;
      if (en == 2 && memcmp(e, "lt", 2) == 0)
        buf[nb++] = '<';
      else if (en == 2 && memcmp(e, "gt", 2) == 0)
        buf[nb++] = '>';
      else if (en == 3 && memcmp(e, "amp", 3) == 0)
        buf[nb++] = '&';
      else if (en == 4 && memcmp(e, "quot", 4) == 0)
        buf[nb++] = '"';
      else if (en == 4 && memcmp(e, "apos", 4) == 0)
        buf[nb++] = '\'';
      else if (en >= 2 && e[0] == '#') {
        char num[12];
        memcpy(num, e + 1, en - 1);
        num[en - 1] = 0;
        char* endp;
        unsigned long cp = num[0] == 'x' ? strtoul(num + 1, &endp, 16) : strtoul(num, &endp, 10);
        if (*endp || cp == 0 || cp > 0x10FFFF) return -1;
        nb = put_utf8(buf, cp);
      } else {
        return -1; /* a DTD entity: fall back to libxml2's value */
      }
      if (k + (size_t)nb > cap) return -1;
      for (int b = 0; b < nb; b++) {
        raw[k] = i;
        s[k++] = buf[b];
      }
      i = j + 1;
      continue;
    }
    if (k + 1 > cap) return -1;
    raw[k] = i;
    if (c == '\r' && i + 1 < ve && t[i + 1] == '\n') i++;
    s[k++] = (c == '\t' || c == '\n' || c == '\r') ? ' ' : c;
    i++;
  }
  raw[k] = ve;
  s[k] = 0;
  sp->s = s;
  sp->n = (int)k;
  sp->raw = raw;
  return 0;
}

static size_t el_offset(reader* rd, const xmlNode* el) {
  const mdl_elpos* p = el->_private;
  if (p) return p->start;
  long line = xmlGetLineNo(el);
  if (line > 0 && line <= rd->r.text.nlines) return rd->r.text.line_start[line - 1];
  return 0;
}

static base_loc el_loc(reader* rd, const xmlNode* el) {
  return mdl_text_loc(&rd->r.text, el_offset(rd, el), 0);
}

static int get_attr(reader* rd, xmlNode* el, const char* name, mdl_span* sp) {
  xmlChar* v = xmlGetProp(el, BAD_CAST name);
  if (!v) return 0;
  memset(sp, 0, sizeof *sp);
  sp->text = &rd->r.text;
  const mdl_elpos* p = el->_private;
  size_t vs, ve;
  if (!(p && mdl_xml_find_attr(rd->r.text.text, p, name, &vs, &ve, NULL) &&
        decode_attr(rd, vs, ve, sp) == 0 && strcmp(sp->s, (const char*)v) == 0)) {
    /* the raw text does not show the value (entities): every byte at the element start */
    sp->s = base_arena_strdup(arena(rd), (const char*)v);
    sp->n = sp->s ? (int)strlen(sp->s) : 0;
    size_t* raw = base_arena_alloc(arena(rd), ((size_t)sp->n + 1) * sizeof *raw);
    if (raw)
      for (int i = 0; i <= sp->n; i++) raw[i] = el_offset(rd, el);
    sp->raw = raw;
  }
  xmlFree(v);
  if (!sp->s || !sp->raw) return 0;
  return 1;
}

/* where an attribute's value starts (its first non-blank), or the element when absent */
static base_loc attr_loc(reader* rd, xmlNode* el, const char* name) {
  mdl_span sp;
  if (!get_attr(rd, el, name, &sp)) return el_loc(rd, el);
  int i = 0;
  while (i < sp.n && is_ws(sp.s[i])) i++;
  return mdl_span_loc(&sp, i < sp.n ? i : 0);
}

/* where an attribute's name is (for "no such attribute") */
static base_loc attr_name_loc(reader* rd, xmlNode* el, const char* name) {
  const mdl_elpos* p = el->_private;
  size_t vs, ve, ns;
  if (p && mdl_xml_find_attr(rd->r.text.text, p, name, &vs, &ve, &ns))
    return mdl_text_loc(&rd->r.text, ns, 0);
  return el_loc(rd, el);
}

static const char* attr_str(reader* rd, xmlNode* el, const char* name, const char* def) {
  xmlChar* v = xmlGetProp(el, BAD_CAST name);
  if (!v) return def;
  const char* s = base_arena_strdup(arena(rd), (const char*)v);
  xmlFree(v);
  return s ? s : def;
}

static int attr_double(reader* rd, xmlNode* el, const char* name, double* out) {
  xmlChar* v = xmlGetProp(el, BAD_CAST name);
  if (!v) return 0;
  char* end;
  double x = strtod((const char*)v, &end);
  while (is_ws(*end)) end++;
  int ok = *end == 0 && end != (char*)v;
  xmlFree(v);
  if (!ok || !isfinite(x)) {
    mdl_err(&rd->r, BASE_ERR_INPUT, attr_loc(rd, el, name), "%s of <%s> must be a finite number",
            name, (const char*)el->name);
    return -1;
  }
  *out = x;
  return 1;
}

/* space-separated words of a span: start offsets and lengths */
static int split_words(const mdl_span* sp, int* start, int* len, int max) {
  int n = 0;
  for (int i = 0; i < sp->n;) {
    while (i < sp->n && is_ws(sp->s[i])) i++;
    if (i >= sp->n) break;
    int s = i;
    while (i < sp->n && !is_ws(sp->s[i])) i++;
    if (n < max) {
      start[n] = s;
      len[n] = i - s;
    }
    n++;
  }
  return n;
}

static char* word_dup(reader* rd, const mdl_span* sp, int s, int n) {
  char* w = base_arena_alloc(arena(rd), (size_t)n + 1);
  if (w) memcpy(w, sp->s + s, (size_t)n);
  return w;
}

static char* str_printf(reader* rd, const char* fmt, const char* a) {
  size_t n = strlen(fmt) + strlen(a) + 1;
  char* s = base_arena_alloc(arena(rd), n);
  if (s) snprintf(s, n, fmt, a);
  return s;
}

/* ---- libxml2 errors ---- */
static void strip_newline(char* s) {
  size_t n = strlen(s);
  while (n && (s[n - 1] == '\n' || s[n - 1] == ' ')) s[--n] = 0;
}

/* libxml2 reports where it noticed the problem, usually just past it: for the two commonest
 * mistakes, step back to the token itself and say what to do */
static void on_xml_error(void* ud, xmlErrorPtr err) {
  reader* rd = ud;
  if (!err || err->level == XML_ERR_WARNING || rd->xml_failed) return;
  rd->xml_failed = 1;
  char msg[400];
  snprintf(msg, sizeof msg, "%s", err->message ? err->message : "malformed XML");
  strip_newline(msg);
  const mdl_text* t = &rd->r.text;
  /* a place is always given: the start of the file when libxml2 has none */
  base_loc l = {t->diag_path, err->line >= 1 ? err->line : 1, err->line >= 1 ? err->int2 : 1};
  if (err->line >= 1 && err->line <= t->nlines && err->int2 >= 1) {
    size_t ls = t->line_start[err->line - 1], off = ls + (size_t)err->int2 - 1;
    if (off > t->len) off = t->len;
    char a[128], b[128];
    int la = 0;
    if (err->code == XML_ERR_TAG_NAME_MISMATCH &&
        sscanf(msg, "Opening and ending tag mismatch: %127s line %d and %127s", a, &la, b) == 3) {
      size_t i = off;
      while (i > ls && !(t->text[i] == '<' && i + 1 < t->len && t->text[i + 1] == '/')) i--;
      if (t->text[i] == '<') l = mdl_text_loc(t, i, 1);
      snprintf(msg, sizeof msg, "</%s> does not close <%s> (opened at line %d)", b, a, la);
    } else if (err->code == XML_ERR_NAME_REQUIRED && strstr(msg, "EntityRef")) {
      size_t i = off < t->len ? off : t->len - 1;
      while (i > ls && t->text[i] != '&') i--;
      if (t->text[i] == '&') l = mdl_text_loc(t, i, 1);
      snprintf(msg, sizeof msg, "a bare '&': write '&' as &amp; and '<' as &lt;");
    } else if (err->code == XML_ERR_ATTRIBUTE_REDEFINED && err->str1) {
      /* libxml2 stops at the end of the tag: point at the second `name=` instead */
      const char* nm = (const char*)err->str1;
      size_t k = strlen(nm), first = 0, at = 0, i = off < t->len ? off : t->len;
      while (i > ls && t->text[i] != '<') i--;
      for (size_t j = i; j + k < off && j + k < t->len; j++)
        if (memcmp(t->text + j, nm, k) == 0 && (t->text[j + k] == '=' || t->text[j + k] == ' ') &&
            j > 0 && (t->text[j - 1] == ' ' || t->text[j - 1] == '\n' || t->text[j - 1] == '\t')) {
          if (!first) first = j + 1;
          else at = j;
        }
      if (at) l = mdl_text_loc(t, at, 1);
      snprintf(msg, sizeof msg, "attribute '%s' is given twice", nm);
    } else if (err->code == XML_ERR_ENTITY_LOOP) {
      size_t i = off < t->len ? off : t->len - 1;
      while (i > ls && t->text[i] != '&') i--;
      if (t->text[i] == '&') l = mdl_text_loc(t, i, 1);
      snprintf(msg, sizeof msg,
               "an entity that expands without bound (entities are not supported: write out "
               "the text)");
    } else if (err->code == XML_ERR_LT_IN_ATTRIBUTE) {
      snprintf(msg, sizeof msg, "'<' in an attribute value: write it as &lt;");
    }
  }
  mdl_err(&rd->r, BASE_ERR_INPUT, l, "XML: %s", msg);
}

/* copies the text between the quote after `key` and the next quote: Element 'body' -> body */
static const char* quoted_after(const char* s, const char* key, char* out, size_t n) {
  const char* p = strstr(s, key);
  if (!p) return NULL;
  p += strlen(key);
  const char* q = strchr(p, '\'');
  if (!q) return NULL;
  size_t k = (size_t)(q - p);
  if (k >= n) k = n - 1;
  memcpy(out, p, k);
  out[k] = 0;
  return q + 1;
}

/* turns libxml2's schema messages into short ones naming the element and attribute */
static void rewrite_schema_msg(char* out, size_t n, const char* el, const char* attr,
                               const char* rest, const xmlNode* node) {
  char a[200], b[200];
  if (strstr(rest, "This element is not expected")) {
    const char* exp = strstr(rest, "Expected is");
    const char* parent = node && node->parent && node->parent->type == XML_ELEMENT_NODE
                             ? (const char*)node->parent->name
                             : "the document";
    if (exp) {
      const char* l = strchr(exp, '(');
      const char* r = l ? strrchr(l, ')') : NULL;
      if (l && r && r > l + 1) {
        size_t k = (size_t)(r - l - 1);
        if (k >= sizeof a) k = sizeof a - 1;
        memcpy(a, l + 1, k);
        a[k] = 0;
        char* s = a;
        while (*s == ' ') s++;
        strip_newline(s);
        snprintf(out, n, "<%s> is not allowed in <%s>; expected one of: %s", el, parent, s);
        return;
      }
    }
    snprintf(out, n, "<%s> is not allowed in <%s>", el, parent);
    return;
  }
  if (strstr(rest, "is required but missing") && quoted_after(rest, "attribute '", a, sizeof a)) {
    snprintf(out, n, "<%s> needs the attribute '%s'", el, a);
    return;
  }
  if (strstr(rest, "is not allowed") && attr) {
    snprintf(out, n, "<%s> has no attribute '%s'", el, attr);
    return;
  }
  if (strstr(rest, "No matching global declaration")) {
    snprintf(out, n, "the root element must be <model>, not <%s>", el);
    return;
  }
  if (strstr(rest, "Character content") || strstr(rest, "content type is empty")) {
    snprintf(out, n, "<%s> must not contain text or elements", el);
    return;
  }
  if (attr && quoted_after(rest, "'", a, sizeof a) &&
      (strstr(rest, "atomic type") || strstr(rest, "pattern"))) {
    /* the value is the first quoted text after the facet or at the start */
    const char* v = strstr(rest, "The value '");
    if (v) quoted_after(v, "The value '", a, sizeof a);
    if (strstr(rest, "xs:double"))
      snprintf(out, n, "%s of <%s>: '%s' is not a number", attr, el, a);
    else if (strstr(rest, "xs:integer"))
      snprintf(out, n, "%s of <%s>: '%s' is not an integer", attr, el, a);
    else if (strstr(rest, "pattern") && strstr(rest, "\\."))
      snprintf(out, n, "%s of <%s>: '%s' is not a name (like P, B.origin or B.cm)", attr, el, a);
    else
      snprintf(out, n,
               "%s of <%s>: '%s' is not a name (letters, digits and '_', not starting with a "
               "digit)",
               attr, el, a);
    return;
  }
  snprintf(b, sizeof b, "%s", rest);
  strip_newline(b);
  if (attr)
    snprintf(out, n, "%s of <%s>: %s", attr, el, b);
  else
    snprintf(out, n, "<%s>: %s", el, b);
}

static void on_schema_error(void* ud, xmlErrorPtr err) {
  reader* rd = ud;
  if (!err) return;
  const char* msg = err->message ? err->message : "invalid";
  char el[128] = "", attr[128] = "";
  const char* rest = msg;
  xmlNode* node = err->node;
  if (node && node->type == XML_ATTRIBUTE_NODE) {
    snprintf(attr, sizeof attr, "%s", (const char*)node->name);
    node = node->parent;
  }
  if (strncmp(msg, "Element '", 9) == 0) {
    const char* p = quoted_after(msg, "Element '", el, sizeof el);
    if (p && strncmp(p, ", attribute '", 13) == 0)
      p = quoted_after(p, ", attribute '", attr, sizeof attr);
    if (p && p[0] == ':') p++;
    while (p && *p == ' ') p++;
    if (p) rest = p;
  }
  if (!el[0] && node) snprintf(el, sizeof el, "%s", (const char*)node->name);
  /* libxml2 reports a bad value twice (facet, then type): keep the first */
  if (node && node == rd->last_node && attr[0] && strcmp(attr, rd->last_attr) == 0) return;
  rd->last_node = node;
  snprintf(rd->last_attr, sizeof rd->last_attr, "%s", attr);
  char out[480];
  rewrite_schema_msg(out, sizeof out, el, attr[0] ? attr : NULL, rest, node);
  base_loc l;
  if (node && node->type == XML_ELEMENT_NODE)
    l = !attr[0]                          ? el_loc(rd, node)
        : strstr(out, "has no attribute") ? attr_name_loc(rd, node, attr)
                                          : attr_loc(rd, node, attr);
  else
    l = (base_loc){rd->r.text.ast_path, err->line, 0};
  mdl_err(&rd->r, BASE_ERR_INPUT, l, "%s", out);
}

static int validate(reader* rd) {
  /* the copy built into the library is the only schema: the tool never reads its sources */
  char* xsd = mdl_schema_text();
  if (!xsd) {
    mdl_err(&rd->r, BASE_ERR_MEMORY, (base_loc){NULL, 0, 0}, "out of memory loading the schema");
    return -1;
  }
  xmlSchemaParserCtxtPtr pc = xmlSchemaNewMemParserCtxt(xsd, (int)strlen(xsd));
  xmlSchemaPtr schema = pc ? xmlSchemaParse(pc) : NULL;
  if (pc) xmlSchemaFreeParserCtxt(pc);
  free(xsd);
  if (!schema) {
    mdl_err(&rd->r, BASE_ERR_INPUT, (base_loc){NULL, 0, 0}, "the model schema itself is invalid");
    return -1;
  }
  xmlSchemaValidCtxtPtr vc = xmlSchemaNewValidCtxt(schema);
  int rc = -1;
  if (vc) {
    int before = rd->r.d ? rd->r.d->nerrors : 0;
    xmlSchemaSetValidStructuredErrors(vc, on_schema_error, rd);
    rc = xmlSchemaValidateDoc(vc, rd->doc);
    xmlSchemaFreeValidCtxt(vc);
    if (rc != 0 && rd->r.d && rd->r.d->nerrors == before)
      mdl_err(&rd->r, BASE_ERR_INPUT, el_loc(rd, rd->root), "the model does not match the schema");
  }
  xmlSchemaFree(schema);
  return rc == 0 ? 0 : -1;
}

/* ---- building the model ---- */
static int is(const xmlNode* el, const char* name) {
  return el->type == XML_ELEMENT_NODE && strcmp((const char*)el->name, name) == 0;
}

static void* alloc_array(reader* rd, int n, size_t size) {
  return n > 0 ? base_arena_alloc(arena(rd), (size_t)n * size) : NULL;
}

static mdl_ast* num_node(reader* rd, double v, base_loc loc) {
  mdl_ast* e = base_arena_alloc(arena(rd), sizeof *e);
  if (!e) return NULL;
  e->kind = MDL_NUM;
  e->type = MDL_SCALAR;
  e->num = v;
  e->loc = loc;
  e->index = e->axis = -1;
  return e;
}

static const char* const reserved[] = {"N", "t", "length", "length_rate"};

static void declare(reader* rd, const char* name, mdl_name_kind kind, int index, base_loc loc,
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

static void add_dof(reader* rd, int body, int is_rot, int slot, const char* name, base_loc loc,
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
  declare(rd, str_printf(rd, "q_%s", name), MDL_NK_COORD, i, loc, name);
  declare(rd, str_printf(rd, "u_%s", name), MDL_NK_SPEED, i, loc, name);
}

static int count_words_attr(reader* rd, xmlNode* el, const char* name) {
  mdl_span sp;
  int s[1], l[1];
  if (!get_attr(rd, el, name, &sp)) return 0;
  return split_words(&sp, s, l, 0);
}

/* the joint of one body: translations, then the rotation's dofs */
static void read_joint(reader* rd, xmlNode* bel, int bi) {
  mdl_model* m = rd->r.m;
  mdl_body* b = &m->bodies[bi];
  for (xmlNode* c = bel->children; c; c = c->next) {
    if (!is(c, "translation")) continue;
    if (b->ntrans == 3) {
      mdl_err(&rd->r, BASE_ERR_INPUT, el_loc(rd, c),
              "body '%s' has more than 3 translations; a joint allows at most 3", b->name);
      break;
    }
    int slot = b->ntrans++;
    add_dof(rd, bi, 0, slot, attr_str(rd, c, "dof", ""), attr_loc(rd, c, "dof"),
            &b->trans_dof[slot]);
  }
  int nrotel = 0;
  for (xmlNode* c = bel->children; c; c = c->next) {
    if (!is(c, "rotation")) continue;
    if (nrotel++) {
      mdl_err(&rd->r, BASE_ERR_INPUT, el_loc(rd, c),
              "body '%s' has a second <rotation>; give all rotations of a joint in one, e.g. "
              "dofs=\"a b c\" axes=\"1 2 3\"",
              b->name);
      break;
    }
    mdl_span ds, as;
    int dst[8], dln[8], ast[8], aln[8];
    get_attr(rd, c, "dofs", &ds);
    get_attr(rd, c, "axes", &as);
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
              na > nd ? mdl_span_dloc(&as, ast[nd]) : attr_loc(rd, c, "axes"),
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
    b->nrot = nd;
    for (int k = 0; k < nd; k++)
      add_dof(rd, bi, 1, k, word_dup(rd, &ds, dst[k], dln[k]), mdl_span_loc(&ds, dst[k]),
              &b->rot_dof[k]);
  }
}

/* pass 1: every declared name, in document order */
static void declare_all(reader* rd) {
  mdl_model* m = rd->r.m;
  int ndof = 0, nsmall = 0;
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
        if (is(j, "rotation")) ndof += 3;
      }
      if (m->nbodies == MDL_MAX_BODIES + 1)
        mdl_err(&rd->r, BASE_ERR_LIMIT, el_loc(rd, c),
                "too many bodies: this is body %d, the limit is %d", m->nbodies, MDL_MAX_BODIES);
    }
    int nitems = m->nparams + m->ninputs + rd->nuser_points + m->nloads + m->noutputs +
                 rd->ninitial_el + rd->nsmall_el;
    if (nitems == MDL_MAX_ITEMS + 1)
      mdl_err(&rd->r, BASE_ERR_LIMIT, el_loc(rd, c),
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
  base_loc rloc = el_loc(rd, rd->root);
  mdl_point* n0 = &m->points[0];
  n0->name = "N.origin";
  n0->body = -1;
  n0->loc = rloc;
  for (int k = 0; k < 3; k++) n0->at[k] = num_node(rd, 0, rloc);

  int ip = 0, ii = 0, ib = 0, ipt = 0, il = 0, io = 0, is_ = 0, iin = 0, inom = 0;
  m->ndofs = 0;
  for (xmlNode* c = rd->root->children; c; c = c->next) {
    if (c->type != XML_ELEMENT_NODE) continue;
    base_loc nloc = attr_loc(rd, c, "name");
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
        mdl_err(&rd->r, BASE_ERR_INPUT, el_loc(rd, c), "<%s> is given twice (first at line %d)",
                (const char*)c->name, el_loc(rd, *slot).line);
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
static int parse_attr(reader* rd, xmlNode* el, const char* attr, int count, const char* what,
                      mdl_ast** out, base_loc* starts) {
  mdl_span sp;
  if (!get_attr(rd, el, attr, &sp)) return 0;
  mdl_ast* tmp[16];
  base_loc st[16];
  int n = mdl_parse_list(tmp, st, 16, arena(rd), &sp, rd->r.d);
  if (n < 0) return -1;
  if (n != count) {
    if (count == 1)
      mdl_err(&rd->r, BASE_ERR_INPUT, st[1], "%s must be one expression, but has %d values", what,
              n);
    else
      mdl_err(&rd->r, BASE_ERR_INPUT, n > count ? st[count] : attr_loc(rd, el, attr),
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
static int expr_attr(reader* rd, xmlNode* el, const char* attr, int count, mdl_type want,
                     const mdl_cx* cx, mdl_ast** out, base_loc* starts) {
  int rc = parse_attr(rd, el, attr, count, cx->what, out, starts);
  if (rc <= 0) return rc;
  for (int i = 0; i < count; i++)
    if (mdl_check_expr(&rd->r, out[i], starts[i], want, cx) < 0) return -1;
  return 1;
}

static const char* whatf(reader* rd, const char* fmt, const char* name) {
  return str_printf(rd, fmt, name);
}

static mdl_cx cx_make(const char* what, int allow) {
  mdl_cx cx = {what, allow, -1, -2, -2};
  return cx;
}

/* a body name (or N) in an attribute: the index, -1 for N; -3 after an error */
static int body_ref(reader* rd, xmlNode* el, const char* attr, const char* role) {
  const char* v = attr_str(rd, el, attr, NULL);
  base_loc l = attr_loc(rd, el, attr);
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
static int point_ref(reader* rd, xmlNode* el, const char* attr, const char* role) {
  const char* v = attr_str(rd, el, attr, NULL);
  base_loc l = attr_loc(rd, el, attr);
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
static void resolve_parents(reader* rd) {
  mdl_model* m = rd->r.m;
  int* raw = alloc_array(rd, m->nbodies, sizeof *raw);
  int nerr = rd->r.d->nerrors;
  for (int i = 0; i < m->nbodies; i++) raw[i] = body_ref(rd, rd->body_el[i], "parent", "parent");
  for (int i = 0; i < m->nbodies; i++) {
    mdl_body* b = &m->bodies[i];
    base_loc l = attr_loc(rd, rd->body_el[i], "parent");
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

static void read_params(reader* rd) {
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

static void check_inertia(reader* rd, const mdl_body* b, base_loc l) {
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

static void read_body(reader* rd, int bi) {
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
  if (rc > 0) check_inertia(rd, b, attr_loc(rd, el, "inertia"));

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

static void read_points(reader* rd) {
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

static void read_loads(reader* rd) {
  mdl_model* m = rd->r.m;
  for (int i = 0; i < m->nloads; i++) {
    mdl_load* l = &m->loads[i];
    xmlNode* el = rd->load_el[i];
    base_loc st;
    if (l->kind == MDL_LINEFORCE) {
      l->point = point_ref(rd, el, "point1", "point1");
      l->point2 = point_ref(rd, el, "point2", "point2");
      if (l->point >= 0 && l->point == l->point2)
        mdl_err(&rd->r, BASE_ERR_INPUT, attr_loc(rd, el, "point2"),
                "lineforce '%s' joins point '%s' to itself", l->name, m->points[l->point].name);
      else if (l->point >= 0 && l->point2 >= 0 &&
               m->points[l->point].body == m->points[l->point2].body)
        mdl_warn(&rd->r, attr_loc(rd, el, "point2"),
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
        mdl_err(&rd->r, BASE_ERR_INPUT, attr_loc(rd, el, "point"),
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
        mdl_err(&rd->r, BASE_ERR_INPUT, attr_loc(rd, el, "reaction"),
                "%s '%s' has its reaction on the body it acts on", kind, l->name);
    }
    mdl_cx cx = cx_make(NULL, MDL_ALLOW_UNITS | MDL_ALLOW_VARYING);
    cx.what = str_printf(
        rd, l->kind == MDL_FORCE ? "vector of force '%s'" : "vector of moment '%s'", l->name);
    expr_attr(rd, el, "vector", 1, MDL_VECTOR, &cx, &l->expr, &st);
    /* on N alone it moves nothing: said, since it is most likely a body name left out */
    if (b == -1 && l->reaction == -2)
      mdl_warn(&rd->r, attr_loc(rd, el, "body"),
               "%s '%s' acts on N and has no reaction body: it has no effect on the model", kind,
               l->name);
  }
}

/* a coordinate q_<dof> or speed u_<dof> named in <small> or <initial>; NULL after an error */
static const mdl_name* state_ref(reader* rd, const char* name, base_loc l, const char* el,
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
static void read_state_values(reader* rd, xmlNode** els, int nels, const char* el_name,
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
    const mdl_name* nm = state_ref(rd, name, attr_loc(rd, el, "name"), el_name,
                                   nominal ? "have nominals" : "have initial values");
    if (!nm || !first_q || !first_u || !q_dst || !u_dst) continue;
    int speed = nm->kind == MDL_NK_SPEED;
    xmlNode** first = speed ? &first_u[nm->index] : &first_q[nm->index];
    if (*first) {
      mdl_err(&rd->r, BASE_ERR_INPUT, attr_loc(rd, el, "name"),
              "%s: '%s' is given twice (first at line %d)", el_name, name,
              el_loc(rd, *first).line);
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

static void read_rest(reader* rd) {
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
    if (!get_attr(rd, rd->small_el[k], "names", &sp)) continue;
    int ws[64], wl[64];
    int n = split_words(&sp, ws, wl, 64);
    for (int w = 0; w < n && w < 64; w++) {
      char* name = word_dup(rd, &sp, ws[w], wl[w]);
      base_loc l = mdl_span_loc(&sp, ws[w]);
      const mdl_name* nm = state_ref(rd, name, l, "small", "can be small");
      if (!nm) continue;
      int speed = nm->kind == MDL_NK_SPEED, dup = 0;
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
      mdl_err(&rd->r, BASE_ERR_INPUT, attr_loc(rd, el, "stop"),
              "experiment stop (%g) must be after start (%g)", m->stop_time, m->start_time);
    if (!(m->step_size > 0))
      mdl_err(&rd->r, BASE_ERR_INPUT, attr_loc(rd, el, "step"), "experiment step must be positive");
    if (!(m->tolerance > 0))
      mdl_err(&rd->r, BASE_ERR_INPUT, attr_loc(rd, el, "tolerance"),
              "experiment tolerance must be positive");
  }
}

/* entities declared in a DOCTYPE are not expanded (the schema validator cannot see through
 * them, and the places of what they hold would be lost): the first reference to one is an error
 * at the reference itself */
static int refuse_entities(reader* rd) {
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
static mdl_model* read_urdf(reader* rd, const char* path, const mdl_read_options* o) {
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
  reader rd;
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
  xmlSetStructuredErrorFunc(&rd, on_xml_error);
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
  index_elements(&rd, rd.root, &cursor);
  if (!xmlStrcmp(rd.root->name, BAD_CAST "robot") && !rd.root->ns) {
    m = read_urdf(&rd, path, o);
    if (!m && diags->nerrors == nerr0)
      base_error(diags, BASE_ERR_INPUT, (base_loc){path, 0, 0}, "cannot read the URDF file");
    if (diags == &local) base_diags_free(&local);
    return m;
  }
  if (validate(&rd) < 0) goto fail;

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
