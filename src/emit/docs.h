/* emit/docs: documentation/index.html of the FMU: what the model is, its variables with units
 * and nominals, what each generated function costs, how the equations were formulated, the
 * solver settings and their defaults, the events, and (when given) a work-precision chart. */
#ifndef KF_EMIT_DOCS_H
#define KF_EMIT_DOCS_H

#include <stddef.h>

#include "base/base.h"
#include "emit/cgen.h"
#include "emit/vartable.h"
#include "mb/mb.h"

/* everything beside the variable table; any member may be NULL (its section is left out) */
typedef struct {
  const char* equations;        /* the listing of the equations, as preformatted text */
  const emit_cgen_stats* stats; /* operation counts of the generated functions */
  const mb_system* system;      /* the formulation: bodies, mass matrix, factorisation */
  const unsigned char* chart_png; /* a PNG embedded inline (base64), nothing from the network */
  size_t chart_png_len;
  const char* chart_caption; /* preformatted text under the chart (the recommendation) */
} emit_docs_info;

/* appends HTML-escaped text (& < > " ') to out */
void emit_html_escape(base_buf* out, const char* text);

/* appends the base64 encoding (RFC 4648, with padding) of n bytes */
void emit_base64(base_buf* out, const unsigned char* data, size_t n);

/* writes the page into out */
void emit_docs_write_info(base_buf* out, const emit_vartable* t, const emit_docs_info* info);

/* the page with the variables and `equations` (NULL: none) only */
void emit_docs_write(base_buf* out, const emit_vartable* t, const char* equations);

#endif
