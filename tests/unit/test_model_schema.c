/* src/model/schema.c: the XSD built into the library is the text of kanefmu-model.xsd (after an
 * edit of the .xsd, run src/model/embed_xsd.sh), and libxml2 accepts it */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <libxml/xmlschemas.h>

#include "check.h"
#include "model/internal.h"

static char* slurp(const char* path) {
  FILE* f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char* s = malloc((size_t)n + 1);
  if (s && fread(s, 1, (size_t)n, f) != (size_t)n) {
    free(s);
    s = NULL;
  }
  if (s) s[n] = 0;
  fclose(f);
  return s;
}

int main(void) {
  char* file = slurp("src/model/kanefmu-model.xsd") /* tests run from the repo root */;
  char* embedded = mdl_schema_text();
  CHECK(file != NULL && embedded != NULL);
  if (file && embedded) {
    int same = strcmp(file, embedded) == 0;
    CHECK(same);
    if (!same) fprintf(stderr, "  schema.c is stale: run src/model/embed_xsd.sh\n");
  }
  if (embedded) {
    xmlSchemaParserCtxtPtr pc = xmlSchemaNewMemParserCtxt(embedded, (int)strlen(embedded));
    xmlSchemaPtr schema = pc ? xmlSchemaParse(pc) : NULL;
    CHECK(schema != NULL);
    if (schema) xmlSchemaFree(schema);
    if (pc) xmlSchemaFreeParserCtxt(pc);
  }
  free(file);
  free(embedded);
  CHECK_DONE();
}
