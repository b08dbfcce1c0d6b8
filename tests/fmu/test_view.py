"""scripts/view.py: a self-contained HTML page animating the mechanism. Opened in headless
Chromium at two times, the screenshots show every body (one mass-center dot each, segments) and
the bodies moved between the two."""

import shutil
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image
from scipy import ndimage

ORANGE = np.array([0xff, 0x7f, 0x0e])  # mass centers
SEGMENT = np.array([0x44, 0x44, 0x44])  # segments between joints and origins


@pytest.fixture(scope="module")
def page(kanefmu, repo_root, tmp_path_factory):
    d = tmp_path_factory.mktemp("view")
    fmu = d / "dp.fmu"
    r = subprocess.run([str(kanefmu), "build", str(repo_root / "models/double_pendulum_3d/double_pendulum_3d.xml"),
                        "-o", str(fmu), "--pose-outputs", "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    html = d / "dp.html"
    r = subprocess.run([sys.executable, str(repo_root / "scripts" / "view.py"), str(fmu), "-o", str(html),
                        "--stop-time", "2", "--frames", "100"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "2 bodies" in r.stdout
    return html


def shot(html, frame, out):
    exe = shutil.which("chromium")
    if not exe:
        pytest.fail("chromium is needed (scripts/setup.sh installs the Debian package)")
    r = subprocess.run([exe, "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                        f"--screenshot={out}", "--window-size=640,480", f"file://{html}#frame={frame}"],
                       capture_output=True, text=True, timeout=120)
    assert out.is_file(), r.stderr
    return np.asarray(Image.open(out).convert("RGB"), dtype=int)[:-45]  # above the slider bar


def test_nothing_comes_from_the_network(page):
    text = page.read_text()
    for s in ("http:", "https:", "src=", "<link", "@import", "fetch("):
        assert s not in text, s


def test_bodies_are_drawn_and_move(page, tmp_path):
    a = shot(page, 0, tmp_path / "a.png")
    b = shot(page, 100, tmp_path / "b.png")
    for img in (a, b):
        lab, n = ndimage.label(np.all(np.abs(img - ORANGE) < 40, axis=2))
        sizes = ndimage.sum(np.ones_like(lab), lab, range(1, n + 1))
        assert np.sum(sizes >= 20) == 2, sizes  # one dot per body
        assert np.sum(np.all(np.abs(img - SEGMENT) < 20, axis=2)) > 100  # segments drawn
    changed = np.any(a != b, axis=2)
    assert changed.sum() > 200, changed.sum()
    ca = ndimage.center_of_mass(np.all(np.abs(a - ORANGE) < 40, axis=2))
    cb = ndimage.center_of_mass(np.all(np.abs(b - ORANGE) < 40, axis=2))
    assert np.hypot(ca[0] - cb[0], ca[1] - cb[1]) > 5  # the mass centers moved


def test_pose_outputs_of_the_pendulum(kanefmu, repo_root, tmp_path):
    """--pose-outputs: the arm (rotating about N.y by q, mass center at -L along its z) has
    origin 0, mass center (-L sin q, 0, -L cos q) and axes Ry(q)."""
    from ref import generated

    out = tmp_path / "eqs"
    r = subprocess.run([str(kanefmu), "eqs", str(repo_root / "models/pendulum/pendulum.xml"), "-o", str(out),
                        "--pose-outputs"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    g = generated.Compiled(generated.compile_model(out / "model.c"))
    q, L = 0.7, 0.5
    y = dict(zip(g.output_names, g.outputs(0.0, np.array([q, 0.0]))))
    assert [y[f"arm_{a}"] for a in "xyz"] == [0.0, 0.0, 0.0]
    assert np.allclose([y[f"arm_cm_{a}"] for a in "xyz"], [-L * np.sin(q), 0, -L * np.cos(q)], atol=1e-15)
    R = np.array([[y[f"arm_R{i}{k}"] for k in (1, 2, 3)] for i in (1, 2, 3)])
    Ry = np.array([[np.cos(q), 0, np.sin(q)], [0, 1, 0], [-np.sin(q), 0, np.cos(q)]])
    assert np.allclose(R, Ry, atol=1e-15)
