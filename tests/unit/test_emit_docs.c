#include <string.h>

#include <libxml/HTMLparser.h>
#include <libxml/xpath.h>

#include "check.h"
#include "emit/docs.h"
#include "kf_runtime_info.h"

static int count(const char* hay, const char* needle) {
  int n = 0;
  for (const char* p = strstr(hay, needle); p; p = strstr(p + 1, needle)) n++;
  return n;
}

int main(void) {
  base_buf e = {0};
  emit_html_escape(&e, "a<b & \"c\" 'd'>");
  CHECK(e.data && strcmp(e.data, "a&lt;b &amp; &quot;c&quot; &#39;d&#39;&gt;") == 0);
  base_buf_free(&e);

  base_arena a;
  base_arena_init(&a);
  emit_vartable t;
  emit_vartable_init(&t, &a, "cart <1>", NULL, "0.1");
  emit_vartable_add_state(&t, "q_x", "m", "position & more", 0.25);
  emit_vartable_add_derivatives(&t);
  emit_vartable_add_parameter(&t, "k", "N/m", NULL, 3.5);
  emit_vartable_add_runtime_settings(&t);
  base_buf html = {0};
  const char* eqs = "der(u_x) = (F - k*q_x) / m;  /* if x < 0 && y > 1 */\n";
  emit_docs_write(&html, &t, eqs);
  CHECK(html.data != NULL);
  if (!html.data) return 1;
  /* nothing of the caller's text arrives unescaped */
  CHECK(!strstr(html.data, "cart <1>") && strstr(html.data, "cart &lt;1&gt;"));
  CHECK(!strstr(html.data, "x < 0") && strstr(html.data, "x &lt; 0 &amp;&amp; y &gt; 1"));
  CHECK(strstr(html.data, "position &amp; more") != NULL);

  /* parsed back, the table has a header row and one row per variable, and the
   * equations come back verbatim */
  htmlDocPtr doc = htmlReadMemory(html.data, (int)html.len, "index.html", "utf-8",
                                  HTML_PARSE_NOERROR | HTML_PARSE_NOWARNING);
  CHECK(doc != NULL);
  if (doc) {
    xmlXPathContextPtr c = xmlXPathNewContext(doc);
    xmlXPathObjectPtr rows = xmlXPathEvalExpression(BAD_CAST "count(//table[@id='variables']/tr)", c);
    CHECK(xmlXPathCastToNumber(rows) == t.nvars + 1);
    xmlXPathFreeObject(rows);
    xmlXPathObjectPtr pre = xmlXPathEvalExpression(BAD_CAST "string(//pre[@id='equations'])", c);
    CHECK(pre && strcmp((const char*)pre->stringval, eqs) == 0);
    xmlXPathFreeObject(pre);
    xmlXPathObjectPtr cell = xmlXPathEvalExpression(BAD_CAST "string(//table[@id='variables']/tr[td[1]='q_x']/td[7])", c);
    CHECK(cell && strcmp((const char*)cell->stringval, "0.25") == 0);
    xmlXPathFreeObject(cell);
    xmlXPathObjectPtr unit = xmlXPathEvalExpression(BAD_CAST "string(//table[@id='variables']/tr[td[1]='k']/td[5])", c);
    CHECK(unit && strcmp((const char*)unit->stringval, "N/m") == 0);
    xmlXPathFreeObject(unit);
    xmlXPathFreeContext(c);
  }
  /* the variables table and the solver table (the two runtime settings), nothing else */
  CHECK(count(html.data, "<tr>") == t.nvars + 1 + 3);

  /* nominal: FMI's default 1 for every Real (modelDescription.xml writes none), none for an
   * Integer; the solver table gives each runtime setting with its default and range */
  if (doc) {
    xmlXPathContextPtr c = xmlXPathNewContext(doc);
    xmlXPathObjectPtr nom =
        xmlXPathEvalExpression(BAD_CAST "string(//table[@id='variables']/tr[td[1]='k']/td[6])", c);
    CHECK(nom && strcmp((const char*)nom->stringval, "1") == 0);
    xmlXPathFreeObject(nom);
    nom = xmlXPathEvalExpression(
        BAD_CAST "string(//table[@id='variables']/tr[td[1]='solver.method']/td[6])", c);
    CHECK(nom && strcmp((const char*)nom->stringval, "") == 0);
    xmlXPathFreeObject(nom);
    xmlXPathObjectPtr mx =
        xmlXPathEvalExpression(BAD_CAST "string(//table[@id='solver']/tr[td[1]='solver.method']/td[5])", c);
    CHECK(mx && strcmp((const char*)mx->stringval, KF_SOLVER_MAX_STR) == 0);
    xmlXPathFreeObject(mx);
    xmlXPathFreeContext(c);
    xmlFreeDoc(doc);
  }

  /* no equations: no section */
  base_buf bare = {0};
  emit_docs_write(&bare, &t, NULL);
  CHECK(bare.data && !strstr(bare.data, "Equations") && strstr(html.data, "<h2>Equations</h2>"));
  base_buf_free(&bare);

  /* base64: the test vectors of RFC 4648 section 10 */
  static const char* const b64[][2] = {{"", ""},         {"f", "Zg=="},         {"fo", "Zm8="},
                                       {"foo", "Zm9v"},  {"foob", "Zm9vYg=="},  {"fooba", "Zm9vYmE="},
                                       {"foobar", "Zm9vYmFy"}};
  for (size_t i = 0; i < sizeof b64 / sizeof b64[0]; i++) {
    base_buf o = {0};
    emit_base64(&o, (const unsigned char*)b64[i][0], strlen(b64[i][0]));
    CHECK(strcmp(o.data ? o.data : "", b64[i][1]) == 0);
    base_buf_free(&o);
  }

  /* the full page: op counts in their columns, the chart inline with its caption escaped */
  emit_cgen_stats st;
  memset(&st, 0, sizeof st);
  st.derivatives = (sym_opcount){.adds = 11, .muls = 12, .divs = 13, .funs = 14, .assigns = 15};
  st.tangent_outputs.adds = 7;
  static const unsigned char png[] = {0x89, 'P', 'N', 'G', 0, 0xff, 'x'};
  emit_docs_info info;
  memset(&info, 0, sizeof info);
  info.stats = &st;
  info.chart_png = png;
  info.chart_png_len = sizeof png;
  info.chart_caption = "error <= 1e-3";
  base_buf full = {0};
  emit_docs_write_info(&full, &t, &info);
  CHECK(full.data && strstr(full.data, "<tr><td>kf_derivatives</td><td>11</td><td>12</td><td>13</td>"
                                       "<td>14</td><td>39</td><td>15</td>"));
  CHECK(full.data && strstr(full.data, "<tr><td>tangent_outputs</td><td>7</td>"));
  base_buf enc = {0};
  emit_base64(&enc, png, sizeof png);
  base_buf want = {0};
  base_buf_printf(&want, "src=\"data:image/png;base64,%s\"", enc.data);
  CHECK(full.data && strstr(full.data, want.data));
  CHECK(full.data && strstr(full.data, "error &lt;= 1e-3") && !strstr(full.data, "<pre id=\"equations\">"));
  CHECK(!strstr(html.data, "<img"));
  base_buf_free(&enc);
  base_buf_free(&want);
  base_buf_free(&full);
  base_buf_free(&html);
  base_arena_free(&a);
  CHECK_DONE();
}
