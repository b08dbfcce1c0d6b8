"""`kanefmu chart` (src/cli/tools/kftool.py, dispatched by src/cli/main.c): the work-precision
chart of the pendulum, checked against the pendulum's exact solution and against itself."""

import csv
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.special import ellipj, ellipk

PENDULUM = "models/pendulum/pendulum.xml"
RTOLS = (1e-4, 1e-6, 1e-8)


def chart(kanefmu, *args, cwd):
    env = dict(os.environ, KANEFMU_PYTHON=sys.executable)
    return subprocess.run([str(kanefmu), "chart", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=240)


@pytest.fixture(scope="module")
def pendulum_chart(kanefmu, repo_root, tmp_path_factory):
    d = tmp_path_factory.mktemp("chart")
    r = chart(kanefmu, repo_root / PENDULUM, "--stop", "2", "--rtols",
              ",".join(map(str, RTOLS)), "--png", "p.png", "--csv", "p.csv",
              "--reference-csv", "ref.csv", "--target-error", "1e-4", cwd=d)
    assert r.returncode == 0, r.stderr
    with open(d / "p.csv") as f:
        rows = list(csv.DictReader(f))
    return d, r.stdout, rows


def test_errors_fall_with_the_tolerance(pendulum_chart):
    _, _, rows = pendulum_chart
    for method in ("BDF", "Adams", "auto"):
        pts = sorted((float(r["rtol"]), float(r["error"]), float(r["cpu_s"])) for r in rows
                     if r["kind"] == "cs" and r["method"] == method)
        assert [p[0] for p in pts] == sorted(RTOLS), method
        assert all(r["status"] == "ok" for r in rows if r["kind"] == "cs")
        errs = [p[1] for p in sorted(pts, reverse=True)]  # loose to tight
        # four decades of tolerance: each step of 100 buys at least a factor 10 of error
        assert all(b < a / 10 for a, b in zip(errs, errs[1:])), (method, errs)
        assert all(p[2] > 0 for p in pts)


def test_the_reference_checks_itself_and_is_below_every_run(pendulum_chart):
    _, _, rows = pendulum_chart
    ref = [r for r in rows if r["kind"] == "reference_check"]
    assert len(ref) == 1 and ref[0]["method"] == "DOP853"
    best = min(float(r["error"]) for r in rows if r["kind"] == "cs")
    assert 0 < float(ref[0]["error"]) < best / 10


def test_the_reference_is_the_exact_pendulum(pendulum_chart):
    # theta(t) = 2 asin(k sn(K(k) - w t | k^2)), k = sin(theta0 / 2), w = sqrt(g / L): released
    # from rest at theta0 = 0.5 rad, L = 0.5 m, g = 9.81 m/s2 (models/pendulum/pendulum.xml)
    d, _, _ = pendulum_chart
    data = np.genfromtxt(d / "ref.csv", delimiter=",", names=True)
    k = np.sin(0.25)
    w = np.sqrt(9.81 / 0.5)
    sn, _, _, _ = ellipj(ellipk(k * k) - w * data["time"], k * k)
    exact = 2 * np.arcsin(k * sn)
    assert data["time"][-1] == pytest.approx(2.0)
    assert np.max(np.abs(data["angle"] - exact)) < 1e-9


def test_the_error_is_the_deviation_over_the_amplitude(pendulum_chart, kanefmu, repo_root,
                                                        tmp_path):
    # the same CS run stepped by fmpy, scored here against the exact solution: the chart's error
    # (worst output) is at least this output's, and equal when the angle is the worst
    from fmpy import simulate_fmu
    _, _, rows = pendulum_chart
    fmu = tmp_path / "p.fmu"
    subprocess.run([str(kanefmu), "build", str(repo_root / PENDULUM), "-o", str(fmu)], check=True)
    r = simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=2.0, output_interval=0.001,
                     relative_tolerance=1e-6, output=["angle"])
    k, w = np.sin(0.25), np.sqrt(9.81 / 0.5)
    exact = 2 * np.arcsin(k * ellipj(ellipk(k * k) - w * r["time"], k * k)[0])
    err = np.abs(r["angle"] - exact).max() / np.ptp(exact)
    row = [x for x in rows if x["kind"] == "cs" and x["method"] == "BDF"
           and float(x["rtol"]) == 1e-6][0]
    if row["worst_output"] == "angle":
        assert float(row["error"]) == pytest.approx(err, rel=1e-3)
    else:
        assert float(row["error"]) >= err * (1 - 1e-3)


def test_png_and_recommendation(pendulum_chart):
    d, out, rows = pendulum_chart
    assert (d / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    line = [ln for ln in out.splitlines() if ln.startswith("recommended for error <= 0.0001")]
    assert len(line) == 1, out
    # the recommendation is the cheapest run that reaches the target
    fine = [r for r in rows if r["kind"] == "cs" and float(r["error"]) <= 1e-4]
    best = min(fine, key=lambda r: float(r["cpu_s"]))
    assert f"{best['method']} (solver.method" in line[0]
    assert f"rtol {float(best['rtol']):g}," in line[0]


def test_a_scene_from_the_command_line_moves_the_model(kanefmu, repo_root, tmp_path):
    # the torque drives the pendulum: the reference differs from the free swing
    r = chart(kanefmu, repo_root / PENDULUM, "--stop", "0.5", "--step", "0.01",
              "--input", "T=2*(t<0.25) + sin(20*t)", "--rtols", "1e-5,1e-8", "--methods", "bdf",
              "--reference-csv", "ref.csv", "--png", "s.png", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    # CS and the reference hold the same input over the same steps: the error still follows
    # the tolerance (an input a step early or late in either would leave a floor far above)
    with open(tmp_path / "s.csv") as f:
        errs = {float(x["rtol"]): float(x["error"]) for x in csv.DictReader(f) if x["kind"] == "cs"}
    assert errs[1e-8] < errs[1e-5] / 30 and errs[1e-8] < 1e-5, errs
    assert "T = 2*(t<0.25) + sin(20*t)" in r.stdout
    data = np.genfromtxt(tmp_path / "ref.csv", delimiter=",", names=True)
    k = np.sin(0.25)
    w = np.sqrt(9.81 / 0.5)
    sn, _, _, _ = ellipj(ellipk(k * k) - w * data["time"], k * k)
    assert np.max(np.abs(data["angle"] - 2 * np.arcsin(k * sn))) > 1e-2


@pytest.mark.parametrize("args, message", [
    (["--input", "torque=1"], "no input 'torque'"),
    (["--input", "T=open('x')"], "may be called"),
    (["--input", "T=2*tau"], "unknown name 'tau'"),
    (["--input", "T=t.__class__"], "Attribute is not allowed"),
    (["--param", "m=heavy"], "'heavy' is not a number"),
    (["--stop", "1", "--step", "0.3"], "not a whole number of steps"),
])
def test_bad_scenes_are_refused_without_output(kanefmu, repo_root, tmp_path, args, message):
    r = chart(kanefmu, repo_root / PENDULUM, "--png", "x.png", *args, cwd=tmp_path)
    assert r.returncode == 1
    assert "kanefmu chart: error:" in r.stderr and message in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_build_chart_makes_and_embeds_one(kanefmu, repo_root, tmp_path):
    import base64
    import zipfile
    from lxml import html
    env = dict(os.environ, KANEFMU_PYTHON=sys.executable)
    out = tmp_path / "p.fmu"
    r = subprocess.run([str(kanefmu), "build", str(repo_root / PENDULUM), "-o", str(out),
                        "--chart"], capture_output=True, text=True, env=env, timeout=240)
    assert r.returncode == 0, r.stderr
    with zipfile.ZipFile(out) as z:
        page = html.fromstring(z.read("documentation/index.html"))
    src = page.get_element_by_id("chart").get("src")
    assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    caption = page.get_element_by_id("chart-caption").text_content()
    assert "recommended for error <= 0.001" in caption and "t = 0..10 s" in caption
    assert list(tmp_path.iterdir()) == [out]


def test_build_chart_fails_whole_when_the_chart_fails(kanefmu, repo_root, tmp_path):
    # the spacecraft's experiment has no inputs: nothing moves, there is nothing to chart
    env = dict(os.environ, KANEFMU_PYTHON=sys.executable)
    out = tmp_path / "s.fmu"
    r = subprocess.run([str(kanefmu), "build", str(repo_root / "models/satellite/satellite.xml"),
                        "-o", str(out), "--chart"], capture_output=True, text=True, env=env,
                       timeout=240)
    assert r.returncode != 0
    assert "every output stays constant" in r.stderr and "FMU is not built" in r.stderr
    assert not out.exists()
