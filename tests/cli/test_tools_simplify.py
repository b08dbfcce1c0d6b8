"""`kanefmu simplify` (src/cli/tools/kf_simplify.py): the spacecraft's slew, where the proposal
must be the paper's small-variable set (Table 11, models/satellite/satellite_small.xml), its op
counts those `kanefmu stats` gives the shipped small model, and its error the one an fmpy
Co-Simulation of both models measures."""

import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest
from fmpy import simulate_fmu

SAT = "models/satellite/satellite.xml"
SAT_SMALL = "models/satellite/satellite_small.xml"
SLEW = ["--input", "Tclock=0.25*(t<5) - 0.25*(t>=5)",
        "--input", "Tcamera=0.15*(t<5) - 0.15*(t>=5)"]


def tool(kanefmu, *args, cwd):
    env = dict(os.environ, KANEFMU_PYTHON=sys.executable)
    return subprocess.run([str(kanefmu), "simplify", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=240)


@pytest.fixture(scope="module")
def slew(kanefmu, repo_root, tmp_path_factory):
    d = tmp_path_factory.mktemp("simplify")
    r = tool(kanefmu, repo_root / SAT, *SLEW, "-o", "prop.xml", "--json", "r.json", cwd=d)
    assert r.returncode == 0, r.stderr
    return d, r.stdout, json.loads((d / "r.json").read_text())


def stats(kanefmu, model):
    r = subprocess.run([str(kanefmu), "stats", str(model)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_the_proposal_is_the_papers_small_set(slew, repo_root):
    _, _, rep = slew
    shipped = re.search(r'<small names="([^"]*)"', (repo_root / SAT_SMALL).read_text()).group(1)
    assert sorted(rep["proposed_small"]) == sorted(shipped.split())
    sizes = {v["name"]: v for v in rep["variables"]}
    assert not sizes["q_C"]["small"] and not sizes["q_D"]["small"]


def test_op_counts_are_those_of_the_models(slew, kanefmu, repo_root):
    d, out, rep = slew
    full, small = stats(kanefmu, repo_root / SAT), stats(kanefmu, repo_root / SAT_SMALL)
    assert rep["ops_full"] == {"adds": full["adds"], "muls_divs_funs": full["muls_divs_funs"]}
    assert rep["ops_small"] == {"adds": small["adds"], "muls_divs_funs": small["muls_divs_funs"]}
    # the written proposal is a model kanefmu reads, with the shipped small model's counts
    assert stats(kanefmu, d / "prop.xml")["adds"] == small["adds"]
    assert (f"{full['adds']}/{full['muls_divs_funs']} -> "
            f"{small['adds']}/{small['muls_divs_funs']}") in out


def test_measured_sizes_and_error_agree_with_fmpy(slew, kanefmu, repo_root, tmp_path):
    _, _, rep = slew
    t = np.arange(1001) * 0.01
    sig = np.zeros(1001, dtype=[("time", float), ("Tclock", float), ("Tcamera", float)])
    sig["time"] = t
    sig["Tclock"] = np.where(t < 5, 0.25, -0.25)
    sig["Tcamera"] = np.where(t < 5, 0.15, -0.15)
    runs = {}
    for tag, model in (("full", repo_root / SAT), ("small", repo_root / SAT_SMALL)):
        fmu = tmp_path / f"{tag}.fmu"
        subprocess.run([str(kanefmu), "build", str(model), "-o", str(fmu)], check=True,
                       capture_output=True)
        runs[tag] = simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=10.0,
                                 output_interval=0.01, relative_tolerance=1e-10, input=sig,
                                 output=["phi", "theta", "psi", "clock_angle", "boom_E",
                                         "boom_F", "wz"])
    sizes = {v["name"]: v["measure"] for v in rep["variables"]}
    f, s = runs["full"], runs["small"]
    assert sizes["q_C"] == pytest.approx(np.abs(f["clock_angle"]).max(), rel=1e-3)
    assert sizes["q_F"] == pytest.approx(np.abs(f["boom_F"]).max(), rel=1e-3)
    errs = []
    for name in ("phi", "theta", "psi", "boom_E", "boom_F", "wz"):
        amp = f[name].max() - f[name].min()
        errs.append(np.abs(s[name] - f[name]).max() / amp)
        assert rep["errors"][name] == pytest.approx(errs[-1], rel=0.2, abs=1e-7), name
    assert 0 < rep["error"] < 1e-3


def test_nothing_small_nothing_written(kanefmu, repo_root, tmp_path):
    # the pendulum swings 0.5 rad: no angle stays small
    r = tool(kanefmu, repo_root / "models/pendulum/pendulum.xml", "--stop", "1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "nothing to declare small" in r.stdout
    assert list(tmp_path.iterdir()) == []
