"""modelDescription.xml declares <SourceFiles> for both interfaces, and fmpy's
build_platform_binary rebuilds a working binary from sources/ alone (its own CMake project,
linking the libraries the rebuild command in sources/README.txt names); sources/README.txt names the files
that are there."""

import re
import shutil
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.build import build_platform_binary



@pytest.fixture(scope="module")
def fmu(kanefmu, repo_root, tmp_path_factory):
    d = tmp_path_factory.mktemp("src")
    out = d / "pendulum.fmu"
    r = subprocess.run([str(kanefmu), "build", str(repo_root / "models/pendulum/pendulum.xml"), "-o",
                        str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out


def test_both_interfaces_declare_the_sources(fmu):
    md = read_model_description(str(fmu))
    names = zipfile.ZipFile(fmu).namelist()
    want = ["kf_rt_common.c", "kf_rt_me.c", "kf_rt_cs.c", "kf_rt_state.c", "model.c"]
    text = zipfile.ZipFile(fmu).read("modelDescription.xml").decode()
    for iface in ("ModelExchange", "CoSimulation"):
        block = re.search(rf"<{iface} .*?</{iface}>", text, re.S).group(0)
        assert re.findall(r'<File name="([^"]+)"/>', block) == want, iface
    assert md.buildConfigurations[0].sourceFileSets[0].sourceFiles == want
    for f in want:
        assert "sources/" + f in names


def test_readme_names_the_files_as_they_are(fmu):
    z = zipfile.ZipFile(fmu)
    readme = z.read("sources/README.txt").decode()
    there = {n[len("sources/"):] for n in z.namelist() if n.startswith("sources/")}
    named = set(re.findall(r"\b[\w.]+\.(?:h|c|map)\b", readme))
    assert named, readme
    assert named <= there, named - there
    assert {n for n in there if n.endswith(".h")} <= named
    assert "model.h" not in named  # the FMU has none


def test_fmpy_rebuilds_the_binary_from_sources(fmu, tmp_path):
    if not shutil.which("cmake"):
        pytest.fail("cmake is needed (scripts/setup.sh installs it)")
    unz = tmp_path / "unz"
    zipfile.ZipFile(fmu).extractall(unz)
    so = unz / "binaries" / "linux64" / "pendulum.so"
    ref = simulate_fmu(str(unz), stop_time=1.0, output_interval=0.1, fmi_type="CoSimulation")
    so.unlink()
    # the libraries of the README's rebuild command (SUNDIALS archives, -lm), in its order
    readme = (unz / "sources" / "README.txt").read_text()
    command = next(l for l in readme.splitlines() if l.strip().startswith("cc "))
    libs = [w for w in command.split() if w.endswith(".a") or (w.startswith("-l") and len(w) > 2)]
    assert any("sundials" in w for w in libs), readme
    (tmp_path / "b").mkdir()
    build_platform_binary(unz, build_dir=tmp_path / "b", cmake_options={
        "CMAKE_C_STANDARD_LIBRARIES:STRING": " ".join(libs),
        "CMAKE_POSITION_INDEPENDENT_CODE:BOOL": "ON",
    })
    assert so.is_file()
    for fmi_type in ("ModelExchange", "CoSimulation"):
        res = simulate_fmu(str(unz), stop_time=1.0, output_interval=0.1, fmi_type=fmi_type)
        assert np.allclose(res["angle"], ref["angle"], rtol=1e-5, atol=1e-6), fmi_type
