#define _POSIX_C_SOURCE 200809L
#include "emit/modeldesc.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <libxml/xmlwriter.h>

#include "kf_runtime_info.h"

void emit_guid(char out[39], const void* data, size_t n) {
  /* two independent 64-bit hashes make the 128 bits */
  uint64_t a = base_hash_bytes(data, n, 0x6b616e65666d7531ull);
  uint64_t b = base_hash_bytes(data, n, 0x9e3779b97f4a7c15ull);
  a = base_hash_mix(a, n);
  b = base_hash_mix(b, a);
  snprintf(out, 39, "{%08x-%04x-%04x-%04x-%012llx}", (unsigned)(a >> 32),
           (unsigned)((a >> 16) & 0xffff), (unsigned)(a & 0xffff), (unsigned)(b >> 48),
           (unsigned long long)(b & 0xffffffffffffull));
}

void emit_generation_time(char out[21]) {
  time_t now = time(NULL);
  const char* sde = getenv("SOURCE_DATE_EPOCH");
  if (sde && *sde) {
    char* end;
    errno = 0;
    long long v = strtoll(sde, &end, 10);
    if (!*end && errno == 0 && v >= 0) now = (time_t)v;
  }
  struct tm tm;
  gmtime_r(&now, &tm);
  strftime(out, 21, "%Y-%m-%dT%H:%M:%SZ", &tm);
}

/* ---- writing ---- */
typedef struct {
  xmlTextWriterPtr w;
  int rc; /* first negative libxml2 return, 0 while all is well */
} md_writer;

static void md_check(md_writer* m, int rc) {
  if (rc < 0 && m->rc == 0) m->rc = rc;
}

static void md_start(md_writer* m, const char* name) {
  md_check(m, xmlTextWriterStartElement(m->w, BAD_CAST name));
}

static void md_end(md_writer* m) { md_check(m, xmlTextWriterEndElement(m->w)); }

static void md_attr(md_writer* m, const char* name, const char* value) {
  md_check(m, xmlTextWriterWriteAttribute(m->w, BAD_CAST name, BAD_CAST value));
}

static void md_attr_int(md_writer* m, const char* name, long long v) {
  char s[32];
  snprintf(s, sizeof s, "%lld", v);
  md_attr(m, name, s);
}

static void md_attr_double(md_writer* m, const char* name, double v) {
  base_buf b = {0};
  base_buf_double(&b, v);
  md_attr(m, name, b.data);
  base_buf_free(&b);
}

static int is_state(const emit_vartable* t, int j) {
  for (int i = 0; i < t->nvars; i++)
    if (t->vars[i].derivative_of == j) return 1;
  return 0;
}

/* 1-based ModelVariables indices of the dependencies the given section accepts as knowns */
static void md_deps(md_writer* m, const emit_vartable* t, const emit_var* v, int initial) {
  if (!v->has_deps) return; /* unknown: the attribute's absence means "all knowns" */
  base_buf b = {0};
  for (int k = 0; k < v->ndeps; k++) {
    const emit_var* d = &t->vars[v->deps[k]];
    int ok;
    if (initial)
      ok = d->causality == EMIT_CAUS_INPUT || d->causality == EMIT_CAUS_INDEPENDENT ||
           d->initial == EMIT_INIT_EXACT;
    else
      ok = d->causality == EMIT_CAUS_INPUT || d->causality == EMIT_CAUS_INDEPENDENT ||
           is_state(t, v->deps[k]);
    if (!ok) continue; /* parameters are no knowns of Continuous-Time Mode */
    base_buf_printf(&b, "%s%d", b.len ? " " : "", v->deps[k] + 1);
  }
  md_attr(m, "dependencies", b.data ? b.data : "");
  base_buf_free(&b);
}

/* a model whose states have margins to singular attitudes (kf_margins) needs
 * fmi2CompletedIntegratorStep: that is where Model Exchange checks them */
static void md_capabilities(md_writer* m, int cs, int needs_completed_step) {
#define KF_MD_ATTR_(name, value)                                                     \
  md_attr(m, name,                                                                   \
          needs_completed_step && !strcmp(name, "completedIntegratorStepNotNeeded") \
              ? "false"                                                              \
              : value);
  if (cs) {
    KF_CS_CAPABILITIES(KF_MD_ATTR_)
  } else {
    KF_ME_CAPABILITIES(KF_MD_ATTR_)
  }
#undef KF_MD_ATTR_
}

static void md_unit(md_writer* m, const emit_unit* u) {
  md_start(m, "Unit");
  md_attr(m, "name", u->name);
  if (u->has_base) {
    md_start(m, "BaseUnit");
    const emit_base_unit* b = &u->base;
    const struct {
      const char* n;
      int e;
    } ex[] = {{"kg", b->kg}, {"m", b->m},     {"s", b->s},   {"A", b->A},
              {"K", b->K},   {"mol", b->mol}, {"cd", b->cd}, {"rad", b->rad}};
    for (size_t i = 0; i < sizeof ex / sizeof ex[0]; i++)
      if (ex[i].e) md_attr_int(m, ex[i].n, ex[i].e);
    if (b->factor != 1.0) md_attr_double(m, "factor", b->factor);
    if (b->offset != 0.0) md_attr_double(m, "offset", b->offset);
    md_end(m);
  }
  md_end(m);
}

static void md_variable(md_writer* m, const emit_var* v) {
  md_start(m, "ScalarVariable");
  md_attr(m, "name", v->name);
  md_attr_int(m, "valueReference", v->vr);
  if (v->description) md_attr(m, "description", v->description);
  md_attr(m, "causality", emit_causality_name(v->causality));
  md_attr(m, "variability", emit_variability_name(v->variability));
  if (v->initial != EMIT_INIT_NONE) md_attr(m, "initial", emit_initial_name(v->initial));
  if (v->type == EMIT_REAL) {
    md_start(m, "Real");
    if (v->unit) md_attr(m, "unit", v->unit);
    if (v->has_min) md_attr_double(m, "min", v->min);
    if (v->has_max) md_attr_double(m, "max", v->max);
    if (v->has_nominal) md_attr_double(m, "nominal", v->nominal);
    if (v->has_start) md_attr_double(m, "start", v->start);
    if (v->derivative_of >= 0) md_attr_int(m, "derivative", v->derivative_of + 1);
  } else {
    md_start(m, "Integer");
    if (v->has_min) md_attr_int(m, "min", (long long)v->min);
    if (v->has_max) md_attr_int(m, "max", (long long)v->max);
    if (v->has_start) md_attr_int(m, "start", (long long)v->start);
  }
  md_end(m);
  md_end(m);
}

static void md_model_structure(md_writer* m, const emit_vartable* t) {
  md_start(m, "ModelStructure");
  int nout = 0, nder = 0, ninit = 0;
  for (int i = 0; i < t->nvars; i++) {
    const emit_var* v = &t->vars[i];
    nout += v->causality == EMIT_CAUS_OUTPUT;
    nder += v->derivative_of >= 0;
  }
  if (nout) {
    md_start(m, "Outputs");
    for (int i = 0; i < t->nvars; i++) {
      if (t->vars[i].causality != EMIT_CAUS_OUTPUT) continue;
      md_start(m, "Unknown");
      md_attr_int(m, "index", i + 1);
      md_deps(m, t, &t->vars[i], 0);
      md_end(m);
    }
    md_end(m);
  }
  if (nder) {
    md_start(m, "Derivatives");
    for (int i = 0; i < t->nvars; i++) {
      if (t->vars[i].derivative_of < 0) continue;
      md_start(m, "Unknown");
      md_attr_int(m, "index", i + 1);
      md_deps(m, t, &t->vars[i], 0);
      md_end(m);
    }
    md_end(m);
  }
  /* outputs, states and derivatives that are not exact at start, and calculated parameters,
   * in ModelVariables order and each once */
  for (int pass = 0; pass < 2; pass++) {
    for (int i = 0; i < t->nvars; i++) {
      const emit_var* v = &t->vars[i];
      int open = v->initial == EMIT_INIT_APPROX || v->initial == EMIT_INIT_CALCULATED;
      int unknown =
          v->causality == EMIT_CAUS_CALCULATED_PARAMETER ||
          (open && (v->causality == EMIT_CAUS_OUTPUT || v->derivative_of >= 0 || is_state(t, i)));
      if (!unknown) continue;
      if (pass == 0) {
        ninit++;
        continue;
      }
      md_start(m, "Unknown");
      md_attr_int(m, "index", i + 1);
      md_deps(m, t, v, 1);
      md_end(m);
    }
    if (pass == 0) {
      if (!ninit) break;
      md_start(m, "InitialUnknowns");
    } else {
      md_end(m);
    }
  }
  md_end(m);
}

/* <SourceFiles> of an interface: the C files in sources/ that build the binary */
static void md_source_files(md_writer* m, const char* const* files, int n) {
  if (n <= 0) return;
  md_start(m, "SourceFiles");
  for (int i = 0; i < n; i++) {
    md_start(m, "File");
    md_attr(m, "name", files[i]);
    md_end(m);
  }
  md_end(m);
}

base_code emit_modeldesc_write(base_buf* out, base_diags* diags, const emit_vartable* t,
                               const char* guid, const char* date_time) {
  return emit_modeldesc_write_sources(out, diags, t, guid, date_time, NULL, 0);
}

base_code emit_modeldesc_write_sources(base_buf* out, base_diags* diags, const emit_vartable* t,
                                       const char* guid, const char* date_time,
                                       const char* const* source_files, int nsource_files) {
  base_loc nowhere = {0};
  base_code rc = emit_vartable_check(diags, t);
  if (rc != BASE_OK) return rc;
  char now[21];
  if (!date_time) {
    emit_generation_time(now);
    date_time = now;
  }
  emit_vartable units = *t; /* the unit list lives in the arena; the caller's table stays const */
  emit_vartable_collect_units(&units);
  if (units.error) return base_error(diags, BASE_ERR_MEMORY, nowhere, "out of memory");

  xmlBufferPtr xb = xmlBufferCreate();
  xmlTextWriterPtr w = xb ? xmlNewTextWriterMemory(xb, 0) : NULL;
  if (!w) {
    if (xb) xmlBufferFree(xb);
    return base_error(diags, BASE_ERR_MEMORY, nowhere, "out of memory creating the XML writer");
  }
  md_writer m = {w, 0};
  md_check(&m, xmlTextWriterSetIndent(w, 1));
  md_check(&m, xmlTextWriterSetIndentString(w, BAD_CAST "  "));
  md_check(&m, xmlTextWriterStartDocument(w, "1.0", "UTF-8", NULL));

  md_start(&m, "fmiModelDescription");
  md_attr(&m, "fmiVersion", "2.0");
  md_attr(&m, "modelName", t->model_name);
  md_attr(&m, "guid", guid);
  if (t->description) md_attr(&m, "description", t->description);
  md_attr(&m, "generationTool", t->generation_tool);
  md_attr(&m, "generationDateAndTime", date_time);
  md_attr(&m, "variableNamingConvention", "structured");
  md_attr_int(&m, "numberOfEventIndicators", t->n_event_indicators);

  md_start(&m, "ModelExchange");
  md_attr(&m, "modelIdentifier", t->model_identifier);
  md_capabilities(&m, 0, t->needs_completed_step);
  md_source_files(&m, source_files, nsource_files);
  md_end(&m);
  md_start(&m, "CoSimulation");
  md_attr(&m, "modelIdentifier", t->model_identifier);
  md_capabilities(&m, 1, 0);
  md_source_files(&m, source_files, nsource_files);
  md_end(&m);

  if (units.nunits) {
    md_start(&m, "UnitDefinitions");
    for (int i = 0; i < units.nunits; i++) md_unit(&m, &units.units[i]);
    md_end(&m);
  }

  md_start(&m, "LogCategories");
  for (int i = 0; i < KF_NLOG; i++) {
    md_start(&m, "Category");
    md_attr(&m, "name", kf_log_category_name(i));
    md_attr(&m, "description", kf_log_category_description(i));
    md_end(&m);
  }
  md_end(&m);

  if (t->has_experiment) {
    md_start(&m, "DefaultExperiment");
    md_attr_double(&m, "startTime", t->start_time);
    md_attr_double(&m, "stopTime", t->stop_time);
    if (t->tolerance > 0) md_attr_double(&m, "tolerance", t->tolerance);
    if (t->step_size > 0) md_attr_double(&m, "stepSize", t->step_size);
    md_end(&m);
  }

  md_start(&m, "ModelVariables");
  for (int i = 0; i < t->nvars; i++) md_variable(&m, &t->vars[i]);
  md_end(&m);

  md_model_structure(&m, t);
  md_end(&m); /* fmiModelDescription */
  md_check(&m, xmlTextWriterEndDocument(w));
  xmlFreeTextWriter(w); /* flushes into xb */

  if (m.rc < 0) {
    xmlBufferFree(xb);
    return base_error(diags, BASE_ERR_IO, nowhere, "libxml2 failed writing modelDescription.xml");
  }
  base_buf_puts(out, (const char*)xmlBufferContent(xb));
  xmlBufferFree(xb);
  if (out->failed)
    return base_error(diags, BASE_ERR_MEMORY, nowhere, "modelDescription.xml: %s",
                      base_oom_message());
  return BASE_OK;
}
