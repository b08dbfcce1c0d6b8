"""scripts/simulate_plot.py: outputs grouped into panels (--group, the rest by unit), the inputs
that drive the run in the first panel, the title clear of the axes."""

import subprocess
import sys

import pytest


@pytest.fixture(scope="module")
def pendulum(kanefmu, repo_root, tmp_path_factory):
    fmu = tmp_path_factory.mktemp("plot") / "pendulum.fmu"
    r = subprocess.run([str(kanefmu), "build", str(repo_root / "models/pendulum/pendulum.xml"), "-o",
                        str(fmu), "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return fmu


def plot(repo_root, fmu, png, *args):
    return subprocess.run([sys.executable, str(repo_root / "scripts" / "simulate_plot.py"), str(fmu),
                           "-o", str(png), "--stop-time", "2", *args], capture_output=True, text=True)


def test_panels_by_group_then_unit_with_the_inputs_first(pendulum, repo_root, tmp_path):
    png = tmp_path / "p.png"
    r = plot(repo_root, pendulum, png, "--input", "T=where(t < 1, 0.5, 0)", "--group", "swing=angle,bob_x")
    assert r.returncode == 0, r.stderr
    assert "panels: inputs; swing; rad/s; title clear of the axes" in r.stdout, r.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = plot(repo_root, pendulum, png)
    assert r.returncode == 0 and "panels: rad; rad/s; m; title clear" in r.stdout, r.stdout


def test_a_group_naming_no_output_is_refused(pendulum, repo_root, tmp_path):
    r = plot(repo_root, pendulum, tmp_path / "p.png", "--group", "x=angle,nope")
    assert r.returncode == 2 and "no output 'nope'" in r.stderr
