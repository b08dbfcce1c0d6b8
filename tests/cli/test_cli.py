"""The kanefmu command (src/cli/main.c): stats, eqs, build, and how bad input is reported."""

import json
import os
import stat
import subprocess

import pytest

SAT = "models/satellite/satellite.xml"


def run(kanefmu, *args, cwd=None):
    return subprocess.run([str(kanefmu), *args], capture_output=True, text=True, cwd=cwd)


def test_stats_is_one_line_of_json(kanefmu, repo_root):
    r = run(kanefmu, "stats", str(repo_root / SAT))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert len(lines) == 1
    s = json.loads(lines[0])
    for key in ("bodies", "dof", "adds", "multiplies", "divides", "functions", "assignments",
                "generation_ms"):
        assert key in s, key
    assert s["bodies"] == 5 and s["dof"] == 10
    # the published data's bus inertia is reported, not refused
    assert "warning" in r.stderr and "triangle inequality" in r.stderr


def test_eqs_writes_code_and_listing(kanefmu, repo_root, tmp_path):
    out = tmp_path / "eqs"
    r = run(kanefmu, "eqs", str(repo_root / "models/pendulum/pendulum.xml"), "-o", str(out))
    assert r.returncode == 0, r.stderr
    code = (out / "model.c").read_text()
    listing = (out / "equations.txt").read_text()
    assert "void kf_derivatives(" in code and "kf_guid" in code
    assert "kinematical equations" in listing and "mass matrix" in listing
    # the same model gives byte-identical code
    out2 = tmp_path / "eqs2"
    run(kanefmu, "eqs", str(repo_root / "models/pendulum/pendulum.xml"), "-o", str(out2))
    assert (out2 / "model.c").read_bytes() == code.encode()


BAD = """<?xml version="1.0"?>
<model name="bad">
  <parameter name="m" value="1"/>
  <body name="arm" parent="N" mass="m*N.x">
    <rotation dofs="a" axes="1"/>
  </body>
</model>
"""


@pytest.mark.parametrize("cmd", ["stats", "eqs", "build"])
def test_bad_input_names_the_place_and_writes_nothing(kanefmu, tmp_path, cmd):
    model = tmp_path / "bad.xml"
    model.write_text(BAD)
    out = tmp_path / "out"
    args = [cmd, str(model)]
    if cmd == "eqs":
        args += ["-o", str(out)]
    if cmd == "build":
        args += ["-o", str(tmp_path / "bad.fmu")]
    r = run(kanefmu, *args, cwd=tmp_path)
    assert r.returncode != 0
    # file:line:col of the offending token: line 4, the 'N.x' inside mass="m*N.x"
    col = BAD.splitlines()[3].index("N.x") + 1
    assert f"{model}:4:{col}: error:" in r.stderr, r.stderr
    assert r.stdout == ""
    leftovers = sorted(p.name for p in tmp_path.iterdir() if p.name != "bad.xml")
    assert leftovers in ([], ["out"]), leftovers
    if out.exists():
        assert list(out.iterdir()) == []


def test_unknown_command_and_missing_model(kanefmu):
    r = run(kanefmu, "frobnicate")
    assert r.returncode != 0 and "unknown command" in r.stderr
    r = run(kanefmu, "stats")
    assert r.returncode != 0 and "no model" in r.stderr
    r = run(kanefmu, "stats", "/nonexistent/model.xml")
    assert r.returncode != 0 and "/nonexistent/model.xml" in r.stderr


def test_build_writes_a_readable_fmu(kanefmu, repo_root, tmp_path):
    fmu = tmp_path / "pendulum.fmu"
    old = os.umask(0o022)
    try:
        r = run(kanefmu, "build", str(repo_root / "models/pendulum/pendulum.xml"), "-o", str(fmu))
    finally:
        os.umask(old)
    assert r.returncode == 0, r.stderr
    mode = stat.S_IMODE(fmu.stat().st_mode)
    assert mode == 0o644, oct(mode)
    assert [p.name for p in tmp_path.iterdir()] == ["pendulum.fmu"]


DIV0 = """<?xml version="1.0"?>
<model name="zz">
  <parameter name="z" value="1"/>
  <body name="b1" parent="N" mass="1" inertia="0.1, 0.1, 0.1, 0, 0, 0">
    <translation dof="x" direction="N.x"/>
  </body>
  <force name="f" body="b1" point="b1.cm" vector="(1/(z-z))*N.x"/>
</model>
"""


def test_an_error_found_by_the_formalism_is_reported_with_its_place(kanefmu, tmp_path):
    # the diagnostics point into the model: it must outlive their printing (it once did not)
    model = tmp_path / "zz.xml"
    model.write_text(DIV0)
    r = run(kanefmu, "eqs", str(model), "-o", str(tmp_path / "out"))
    assert r.returncode == 1, (r.returncode, r.stderr)
    col = DIV0.splitlines()[6].index("/(z-z)") + 1  # the division operator
    assert f"{model}:7:{col}: error: division by zero" in r.stderr, r.stderr


LATER_FRAME = """<?xml version="1.0"?>
<model name="later">
  <body name="b1" parent="N" mass="1" inertia="0.1, 0.1, 0.1, 0, 0, 0">
    <translation dof="s" direction="b2.x"/>
  </body>
  <body name="b2" parent="N" mass="1" inertia="0.1, 0.1, 0.1, 0, 0, 0"/>
</model>
"""


def test_a_direction_may_use_a_parallel_frame_defined_later(kanefmu, tmp_path):
    model = tmp_path / "later.xml"
    model.write_text(LATER_FRAME)
    r = run(kanefmu, "stats", str(model))
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["dof"] == 1


def test_stats_names_the_fixed_bodies_lumped_into_their_parents(kanefmu, repo_root):
    # the paper's Table 2: the bus's composite mass is M_B + M_C (the clock is a fixed child of
    # the bus) and the massless flexure E is fixed to it too; the camera and the boom are not
    s = json.loads(run(kanefmu, "stats", str(repo_root / SAT)).stdout)
    assert s["lumped"] == {"clock": "bus", "flex": "bus"}
    p = json.loads(run(kanefmu, "stats", str(repo_root / "models/pendulum/pendulum.xml")).stdout)
    assert p["lumped"] == {}


def test_chart_is_an_option_of_build_only(kanefmu, repo_root):
    r = run(kanefmu, "stats", str(repo_root / "models/pendulum/pendulum.xml"), "--chart")
    assert r.returncode == 2 and "--chart is an option of build, not stats" in r.stderr
