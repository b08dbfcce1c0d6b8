"""packaging/CMakeLists.txt: an installed kanefmu works from its prefix, away from the tree."""

import os
import subprocess
import sys

from fmpy.validation import validate_fmu


def test_installed_kanefmu_uses_its_own_templates(build_dir, repo_root, tmp_path):
    prefix = tmp_path / "prefix"
    r = subprocess.run(["cmake", "--install", str(build_dir), "--prefix", str(prefix)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    exe = prefix / "bin" / "kanefmu"
    v = subprocess.run([str(exe), "--version"], capture_output=True, text=True)
    assert v.returncode == 0
    templates = v.stdout.split("templates:", 1)[1].strip()
    assert templates.startswith(str(prefix)), templates
    work = tmp_path / "work"
    work.mkdir()
    fmu = work / "pendulum.fmu"
    b = subprocess.run([str(exe), "build", str(repo_root / "models/pendulum/pendulum.xml"),
                        "-o", str(fmu)], capture_output=True, text=True, cwd=work)
    assert b.returncode == 0, b.stderr
    assert validate_fmu(str(fmu)) == []
    # `kanefmu chart` runs the driver installed beside the command (<prefix>/share/kanefmu/tools)
    tools = prefix / "share" / "kanefmu" / "tools"
    assert (tools / "kftool.py").is_file() and (tools / "chart_master.c").is_file()
    env = dict(os.environ, KANEFMU_PYTHON=sys.executable)
    env.pop("KANEFMU_TOOLS", None)
    c = subprocess.run([str(exe), "chart", str(repo_root / "models/pendulum/pendulum.xml"),
                        "--stop", "0.2", "--step", "0.01", "--rtols", "1e-6", "--methods", "bdf",
                        "--png", "p.png"], capture_output=True, text=True, cwd=work, env=env,
                       timeout=120)
    assert c.returncode == 0, c.stderr
    assert (work / "p.png").is_file() and (work / "p.csv").is_file()


def test_installed_kanefmu_carries_no_source_path(build_dir, repo_root, tmp_path):
    """No path of the source tree is built into the tool's constant data (a fallback to the
    sources would put one there); debug information may name the sources, .rodata may not."""
    prefix = tmp_path / "prefix"
    r = subprocess.run(["cmake", "--install", str(build_dir), "--prefix", str(prefix)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    ro = tmp_path / "rodata.bin"
    r = subprocess.run(["objcopy", "-O", "binary", "--only-section=.rodata",
                        str(prefix / "bin" / "kanefmu"), str(ro)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    data = ro.read_bytes()
    assert len(data) > 1000  # the section is there: the usage text and messages live in it
    assert str(repo_root).encode() not in data
