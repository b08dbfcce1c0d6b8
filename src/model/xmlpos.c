/* model/xmlpos: places in the raw XML text. libxml2 keeps only line numbers, so each element's
 * start tag and each attribute value is found again in the text, for line:col diagnostics */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model/internal.h"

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
          !(i + 1 + k == n || mdl_is_ws(t[i + 1 + k]) || t[i + 1 + k] == '>' ||
            t[i + 1 + k] == '/'))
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

void mdl_xml_index(mdl_xreader* rd, xmlNode* node, size_t* cursor) {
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
      mdl_elpos* q = base_arena_alloc(mdl_xr_arena(rd), sizeof *q);
      if (q) *q = p;
      c->_private = q;
    }
    mdl_xml_index(rd, c->children, cursor);
  }
}

/* the value of attribute `name` in a start tag: [*vs, *ve) */
int mdl_xml_find_attr(const char* t, const mdl_elpos* p, const char* name, size_t* vs, size_t* ve,
                     size_t* name_start) {
  size_t i = p->start + 1, end = p->end, k = strlen(name);
  while (i < end && !mdl_is_ws(t[i]) && t[i] != '>' && t[i] != '/') i++;
  for (;;) {
    while (i < end && mdl_is_ws(t[i])) i++;
    if (i >= end || t[i] == '>' || t[i] == '/') return 0;
    size_t ns = i;
    while (i < end && !mdl_is_ws(t[i]) && t[i] != '=' && t[i] != '>' && t[i] != '/') i++;
    size_t ne = i;
    while (i < end && mdl_is_ws(t[i])) i++;
    if (i >= end || t[i] != '=') return 0;
    i++;
    while (i < end && mdl_is_ws(t[i])) i++;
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
static int decode_attr(mdl_xreader* rd, size_t vs, size_t ve, mdl_span* sp) {
  const char* t = rd->r.text.text;
  size_t cap = ve - vs + 4;
  char* s = base_arena_alloc(mdl_xr_arena(rd), cap + 1);
  size_t* raw = base_arena_alloc(mdl_xr_arena(rd), (cap + 1) * sizeof *raw);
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

static size_t el_offset(mdl_xreader* rd, const xmlNode* el) {
  const mdl_elpos* p = el->_private;
  if (p) return p->start;
  long line = xmlGetLineNo(el);
  if (line > 0 && line <= rd->r.text.nlines) return rd->r.text.line_start[line - 1];
  return 0;
}

base_loc mdl_el_loc(mdl_xreader* rd, const xmlNode* el) {
  return mdl_text_loc(&rd->r.text, el_offset(rd, el), 0);
}

int mdl_get_attr(mdl_xreader* rd, xmlNode* el, const char* name, mdl_span* sp) {
  xmlChar* v = xmlGetProp(el, BAD_CAST name);
  if (!v) return 0;
  memset(sp, 0, sizeof *sp);
  sp->text = &rd->r.text;
  const mdl_elpos* p = el->_private;
  size_t vs, ve;
  if (!(p && mdl_xml_find_attr(rd->r.text.text, p, name, &vs, &ve, NULL) &&
        decode_attr(rd, vs, ve, sp) == 0 && strcmp(sp->s, (const char*)v) == 0)) {
    /* the raw text does not show the value (entities): every byte at the element start */
    sp->s = base_arena_strdup(mdl_xr_arena(rd), (const char*)v);
    sp->n = sp->s ? (int)strlen(sp->s) : 0;
    size_t* raw = base_arena_alloc(mdl_xr_arena(rd), ((size_t)sp->n + 1) * sizeof *raw);
    if (raw)
      for (int i = 0; i <= sp->n; i++) raw[i] = el_offset(rd, el);
    sp->raw = raw;
  }
  xmlFree(v);
  if (!sp->s || !sp->raw) return 0;
  return 1;
}

base_loc mdl_attr_loc(mdl_xreader* rd, xmlNode* el, const char* name) {
  mdl_span sp;
  if (!mdl_get_attr(rd, el, name, &sp)) return mdl_el_loc(rd, el);
  int i = 0;
  while (i < sp.n && mdl_is_ws(sp.s[i])) i++;
  return mdl_span_loc(&sp, i < sp.n ? i : 0);
}

base_loc mdl_attr_name_loc(mdl_xreader* rd, xmlNode* el, const char* name) {
  const mdl_elpos* p = el->_private;
  size_t vs, ve, ns;
  if (p && mdl_xml_find_attr(rd->r.text.text, p, name, &vs, &ve, &ns))
    return mdl_text_loc(&rd->r.text, ns, 0);
  return mdl_el_loc(rd, el);
}
