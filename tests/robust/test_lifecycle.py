"""The instance lifecycle (tests/robust/lifecycle.c) under valgrind on an FMU that kanefmu
generated, not only on the hand-written model of ctest's lifecycle_valgrind: 0 errors, 0 bytes
lost, allocations through the callbacks balanced. Two cycles here; tests/robust/README.md has the
1000-cycle run."""

import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile

import pytest


def test_generated_fmu_lifecycle_under_valgrind(kanefmu, build_dir, repo_root, tmp_path):
    valgrind = shutil.which("valgrind")
    assert valgrind, "valgrind is missing: scripts/setup.sh installs it"
    driver = build_dir / "tests" / "robust" / "lifecycle"
    if not driver.is_file():
        pytest.fail(f"{driver} does not exist: build first")
    fmu = tmp_path / "pendulum.fmu"
    r = subprocess.run([str(kanefmu), "build", str(repo_root / "models/pendulum/pendulum.xml"),
                        "-o", str(fmu)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    with zipfile.ZipFile(fmu) as z:
        md = ET.fromstring(z.read("modelDescription.xml"))
        so = next(n for n in z.namelist() if n.startswith("binaries/linux64/") and n.endswith(".so"))
        z.extract(so, tmp_path)
    guid = md.get("guid")
    vr = {v.get("name"): v.get("valueReference") for v in md.iter("ScalarVariable")}
    # the arm's length and the pivot torque; the states q_theta, u_theta are vr 0 and 1
    assert vr["q_theta"] == "0" and vr["u_theta"] == "1"
    r = subprocess.run([valgrind, "--error-exitcode=99", "--leak-check=full",
                        "--errors-for-leak-kinds=definite,indirect,possible", str(driver),
                        str(tmp_path / so), guid, "2", vr["L"], "0.55", vr["T"]],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "ERROR SUMMARY: 0 errors" in r.stderr, r.stderr
    assert "2 cycles" in r.stdout and "all freed" in r.stdout
