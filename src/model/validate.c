/* model/validate: libxml2 parse errors and validation against the embedded schema, reported at
 * the place in the text with a hint where the message allows */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <libxml/parser.h>
#include <libxml/xmlerror.h>
#include <libxml/xmlschemas.h>

#include "model/internal.h"

/* ---- libxml2 errors ---- */
static void strip_newline(char* s) {
  size_t n = strlen(s);
  while (n && (s[n - 1] == '\n' || s[n - 1] == ' ')) s[--n] = 0;
}

void mdl_on_xml_error(void* ud, xmlErrorPtr err) {
  mdl_xreader* rd = ud;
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

/* the first child of el that is text other than blanks, NULL if none */
static const xmlNode* text_child(const xmlNode* el) {
  if (!el || el->type != XML_ELEMENT_NODE) return NULL;
  for (const xmlNode* c = el->children; c; c = c->next) {
    if (c->type != XML_TEXT_NODE || !c->content) continue;
    const char* s = (const char*)c->content;
    if (s[strspn(s, " \t\r\n")]) return c;
  }
  return NULL;
}

/* where that text starts: its first non-blank characters searched from the line libxml2 gives
 * the node (the line it ends on, for text over several lines), back to the element's line */
static base_loc text_loc(mdl_xreader* rd, const xmlNode* c) {
  const mdl_text* t = &rd->r.text;
  const char* s = (const char*)c->content;
  s += strspn(s, " \t\r\n");
  size_t k = strcspn(s, " \t\r\n<&");
  int line = c->line > 0 && c->line <= t->nlines ? c->line : 1;
  int stop = c->parent && c->parent->line > 0 ? c->parent->line : 1;
  for (int ln = line; k > 0 && ln >= stop; ln--) {
    size_t a = t->line_start[ln - 1], b = ln < t->nlines ? t->line_start[ln] : t->len;
    for (size_t i = a; i + k <= b; i++)
      if (memcmp(t->text + i, s, k) == 0) return mdl_text_loc(t, i, 1);
  }
  return mdl_el_loc(rd, c->parent);
}

static void on_schema_error(void* ud, xmlErrorPtr err) {
  mdl_xreader* rd = ud;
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
  const xmlNode* text = strstr(out, "must not contain text") ? text_child(node) : NULL;
  if (text)
    l = text_loc(rd, text);
  else if (node && node->type == XML_ELEMENT_NODE)
    l = !attr[0]                          ? mdl_el_loc(rd, node)
        : strstr(out, "has no attribute") ? mdl_attr_name_loc(rd, node, attr)
                                          : mdl_attr_loc(rd, node, attr);
  else
    l = (base_loc){rd->r.text.ast_path, err->line, 0};
  mdl_err(&rd->r, BASE_ERR_INPUT, l, "%s", out);
}

int mdl_validate(mdl_xreader* rd) {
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
      mdl_err(&rd->r, BASE_ERR_INPUT, mdl_el_loc(rd, rd->root),
              "the model does not match the schema");
  }
  xmlSchemaFree(schema);
  return rc == 0 ? 0 : -1;
}

