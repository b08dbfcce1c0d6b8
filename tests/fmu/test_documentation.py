"""documentation/index.html of a generated FMU (src/emit/docs.c), read as a user would and
checked against sources that do not come from the page: modelDescription.xml (variables, units,
starts, nominals, event indicators), `kanefmu stats` and the operators counted here in the
generated C of sources/model.c (op counts), the model file (bodies, small variables) and
`kanefmu build --chart=PNG` (the embedded chart, byte for byte)."""

import base64
import json
import re
import subprocess
import zipfile

import pytest
from lxml import etree, html

SAT = "models/satellite/satellite.xml"
SAT_SMALL = "models/satellite/satellite_small.xml"
CAR = "models/car/car.xml"


def build(kanefmu, model, out, *extra):
    r = subprocess.run([str(kanefmu), "build", str(model), "-o", str(out), *extra],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out


def page_and_md(fmu):
    with zipfile.ZipFile(fmu) as z:
        return (html.fromstring(z.read("documentation/index.html")),
                etree.fromstring(z.read("modelDescription.xml")), z.read("sources/model.c").decode())


def table(page, tid):
    """the rows of table `tid` as dicts keyed by its header"""
    t = page.get_element_by_id(tid)
    rows = t.findall("tr")
    head = [th.text_content() for th in rows[0].findall("th")]
    return [dict(zip(head, (td.text_content() for td in r.findall("td")))) for r in rows[1:]]


@pytest.fixture(scope="module")
def satellite(kanefmu, repo_root, tmp_path_factory):
    d = tmp_path_factory.mktemp("docs")
    return page_and_md(build(kanefmu, repo_root / SAT_SMALL, d / "s.fmu"))


def test_variables_match_the_model_description(satellite):
    page, md, _ = satellite
    rows = {r["name"]: r for r in table(page, "variables")}
    svs = md.find("ModelVariables").findall("ScalarVariable")
    assert len(rows) == len(svs)
    for sv in svs:
        r = rows[sv.get("name")]
        assert r["causality"] == sv.get("causality", "local")
        assert r["variability"] == sv.get("variability", "continuous")
        typ = sv.find("Real") if sv.find("Real") is not None else sv.find("Integer")
        assert r["type"] == typ.tag
        assert r["unit"] == (typ.get("unit") or "")
        # FMI 2.0: a Real without a nominal attribute has nominal 1
        assert r["nominal"] == ((typ.get("nominal") or "1") if typ.tag == "Real" else "")
        if typ.get("start") is None:
            assert r["start"] == ""
        else:
            assert float(r["start"]) == float(typ.get("start"))


def c_ops(code, fn):
    """operators of function fn in the generated C, counted on the text: a binary + or -, a
    sign change of a variable and a comparison are each an add (a negative number is not), * a
    multiply, / a divide, name( a call; one assignment per statement"""
    head = r"\n(?:(?:KF_HOT|KF_RARELY_RUN|KF_PIECE) )*(?:static )?(?:void|int) %s\(.*?\) \{\n(.*?)\n\}\n"
    # a long function is split into pieces fn_part0, fn_part1, ... that it calls in turn
    parts = re.findall(head % (fn + r"_part\d+"), code, re.S)
    body = "\n".join(parts) if parts else re.search(head % fn, code, re.S).group(1)
    n = {"adds": 0, "multiplies": 0, "divides": 0, "functions": 0, "assignments": 0}
    for line in body.splitlines():
        # a statement, with the label comment kf_derivatives may give it ("; /* M[2][5] */")
        m = re.match(r"\s*(?:const double \w+|(?:c|dx|y|z|ds)\[\w+\]) = (.*?);(?: /\*.*\*/)?$", line)
        if not m:
            continue
        n["assignments"] += 1
        rhs = re.sub(r"\[\w+\]", "", m.group(1))  # x[12], x[X_q_theta] -> x
        toks = re.findall(r"[A-Za-z_]\w*\s*\(|[A-Za-z_]\w*|\d+\.?\d*(?:e[-+]?\d+)?|[<>]=?|==|!=|"
                          r"[-+*/()?:,]", rhs)
        prev = None
        for i, tok in enumerate(toks):
            nxt = toks[i + 1] if i + 1 < len(toks) else ""
            if tok.endswith("(") and tok != "(":
                n["functions"] += 1
            elif tok in "+-":
                operand = prev is not None and (prev[-1].isalnum() or prev[-1] in "_)")
                literal = tok == "-" and nxt[:1].isdigit()
                n["adds"] += operand or not literal
            elif tok in ("<", ">", "<=", ">=", "==", "!="):
                n["adds"] += 1
            elif tok == "*":
                n["multiplies"] += 1
            elif tok == "/":
                n["divides"] += 1
            prev = "(" if tok.endswith("(") else tok
    return n


@pytest.mark.parametrize("model", [SAT, SAT_SMALL, CAR])
def test_op_counts_match_stats_and_the_generated_code(kanefmu, repo_root, tmp_path, model):
    page, _, code = page_and_md(build(kanefmu, repo_root / model, tmp_path / "m.fmu"))
    rows = {r["function"]: r for r in table(page, "opcounts")}
    st = json.loads(subprocess.run([str(kanefmu), "stats", str(repo_root / model)],
                                   capture_output=True, text=True, check=True).stdout)
    d = rows["kf_derivatives"]
    assert (int(d["adds"]), int(d["multiplies"]), int(d["divides"]), int(d["function calls"])) \
        == (st["adds"], st["multiplies"], st["divides"], st["functions"])
    assert int(d["multiplies + divides + calls"]) == st["muls_divs_funs"]
    for fn in ("kf_derivatives", "kf_outputs", "kf_constants", "kf_event_indicators",
               "tangent_derivatives", "tangent_outputs"):
        n = c_ops(code, fn)
        r = rows[fn]
        got = {"adds": int(r["adds"]), "multiplies": int(r["multiplies"]),
               "divides": int(r["divides"]), "functions": int(r["function calls"]),
               "assignments": int(r["assignments"])}
        assert got == n, fn


def test_formulation_solver_and_events(kanefmu, repo_root, satellite, tmp_path):
    page, md, _ = satellite
    text = page.get_element_by_id("formulation").text_content()
    # satellite_small.xml declares the bus rotations and the boom angles small
    for q in ("q_phi", "q_theta", "q_psi", "q_E", "q_F"):
        assert q in text
    assert "10 generalised speeds" in text
    bodies = table(page, "bodies")
    assert [b["body"] for b in bodies] == ["bus", "clock", "camera", "flex", "boom"]
    assert {b["body"]: b["parent"] for b in bodies}["boom"] == "flex"
    solver = {r["name"]: r for r in table(page, "solver")}
    svs = {sv.get("name"): sv for sv in md.find("ModelVariables").findall("ScalarVariable")}
    assert set(solver) == {n for n in svs if n.startswith("solver.")}
    for name, r in solver.items():
        typ = svs[name][0]
        assert float(r["default"]) == float(typ.get("start"))
        assert r["max"] == (typ.get("max") or "") or float(r["max"]) == float(typ.get("max"))
    assert "No event indicators" in page.get_element_by_id("events").text_content()
    # the car's tyres: one indicator per condition, as modelDescription.xml counts them
    car, car_md, _ = page_and_md(build(kanefmu, repo_root / CAR, tmp_path / "car.fmu"))
    n = int(car_md.get("numberOfEventIndicators"))
    assert n > 0 and car.get_element_by_id("events").text_content().startswith(f"{n} event ind")
    exp = md.find("DefaultExperiment")
    e = page.get_element_by_id("experiment").text_content()
    assert f"stop {float(exp.get('stopTime'))} s" in e


def test_build_chart_embeds_the_png_inline(kanefmu, repo_root, tmp_path):
    png = tmp_path / "c.png"
    # any PNG: the bytes must come back unchanged, with the caption from c.txt
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 3 + b"\x00\x01")
    (tmp_path / "c.txt").write_text("recommended for error <= 0.001: BDF & friends\n")
    page, _, _ = page_and_md(build(kanefmu, repo_root / "models/pendulum/pendulum.xml",
                                   tmp_path / "p.fmu", f"--chart={png}"))
    src = page.get_element_by_id("chart").get("src")
    assert src.startswith("data:image/png;base64,")
    assert base64.b64decode(src.split(",", 1)[1], validate=True) == png.read_bytes()
    assert page.get_element_by_id("chart-caption").text_content().startswith(
        "recommended for error <= 0.001: BDF & friends")
    with zipfile.ZipFile(tmp_path / "p.fmu") as z:
        doc = z.read("documentation/index.html").decode()
    assert "http://" not in doc and "https://" not in doc


def test_build_chart_refuses_a_file_that_is_no_png(kanefmu, repo_root, tmp_path):
    bad = tmp_path / "c.png"
    bad.write_text("not an image")
    out = tmp_path / "p.fmu"
    r = subprocess.run([str(kanefmu), "build", str(repo_root / "models/pendulum/pendulum.xml"),
                        "-o", str(out), f"--chart={bad}"], capture_output=True, text=True)
    assert r.returncode != 0 and "not a PNG file" in r.stderr
    assert not out.exists()


@pytest.mark.parametrize("forced", [None, "recursive"])
def test_the_chosen_formulation_and_both_counts_match_stats(kanefmu, repo_root, tmp_path,
                                                            forced):
    import os
    env = dict(os.environ)
    env.pop("KANEFMU_FORMULATION", None)
    if forced:
        env["KANEFMU_FORMULATION"] = forced
    model = repo_root / SAT
    fmu = tmp_path / "s.fmu"
    subprocess.run([str(kanefmu), "build", str(model), "-o", str(fmu)], check=True,
                   capture_output=True, env=env)
    st = json.loads(subprocess.run([str(kanefmu), "stats", str(model)], capture_output=True,
                                   text=True, check=True, env=env).stdout)
    page, _, _ = page_and_md(fmu)
    text = page.get_element_by_id("formulation").text_content()
    assert f"u' from the {st['formulation']} formulation" in text
    assert ("LDLT factorisation" in text) == (st["formulation"] == "kane")
    rows = {r["formulation"]: r for r in table(page, "formulations")}
    for f in ("kane", "recursive"):
        if f in st:
            assert int(rows[f]["adds"]) == st[f]["adds"]
            assert int(rows[f]["multiplies + divides + calls"]) == st[f]["muls_divs_funs"]
            assert (rows[f]["chosen"] == "yes") == (f == st["formulation"])
    assert st["formulation"] == (forced or "kane")  # the spacecraft is leaner with Kane's
