"""The repository stands on its own: a clone of HEAD, in a temporary folder with nothing beside
it, configures, builds and passes the tests that read the tree's data files (models/,
tests/data/, the model schema, templates/, fmi_headers/, the FMU test sources) and the FMI 2.0
schema of the declared dependency fmpy. A test that reads a file outside the repository (say
a folder next to a developer's checkout) fails here.

It tests the committed HEAD, not uncommitted changes. The Python packages are those of the
running interpreter (the venv made from tests/requirements.txt), a dependency, not a tree file.
"""

import os
import subprocess
import sys

import pytest

# the tests of the clone: every C unit test (they read tests/data/, the model schema, the FMI
# schema, templates/ and fmi_headers/) and the FMU and CLI tests that read models/, the FMI
# schema and the hand-made FMU sources; the slow simulations are left to the suite itself
PYTEST_SUBSET = ["tests/fmu/test_models_fmu.py::test_fmu_validates", "tests/fmu/test_fmi_headers.py",
                 "tests/fmu/test_handmade_fmu.py", "tests/cli/test_cli.py",
                 "tests/cli/test_install.py"]
UNIT_TESTS = r"^test_(base|sym|model|mb|emit|fmu)_"

# spellings of places outside the repository that files in it must not name
# (each spelled in two parts, so that this guard does not itself name a place outside the tree)
OUTSIDE = ["/wo" + "rk/", "../sha" + "red", "sha" + "red/seeds", "seeds/" + "000_"]


def run(cmd, cwd, timeout, env=None):
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    assert r.returncode == 0, f"{' '.join(map(str, cmd))} failed ({r.returncode}):\n" \
                              f"{r.stdout[-4000:]}\n{r.stderr[-4000:]}"
    return r


def test_no_file_names_a_place_outside_the_repository(repo_root):
    args = ["git", "grep", "-n", "-I", "-F"]
    for s in OUTSIDE:
        args += ["-e", s]
    r = subprocess.run(args + ["--", "."], cwd=repo_root, capture_output=True,
                       text=True)
    assert r.returncode in (0, 1), r.stderr
    assert r.stdout == "", "files of the tree name places outside it:\n" + r.stdout


@pytest.mark.timeout(1200)
def test_a_clone_alone_builds_and_passes(repo_root, tmp_path):
    head = run(["git", "rev-parse", "HEAD"], repo_root, 30).stdout.strip()
    alone = tmp_path / "alone"  # the clone's parent holds nothing else
    alone.mkdir()
    clone = alone / "kanefmu"
    run(["git", "clone", "-q", "--no-hardlinks", str(repo_root), str(clone)], alone, 300)
    run(["git", "checkout", "-q", head], clone, 60)
    assert sorted(p.name for p in alone.iterdir()) == ["kanefmu"]

    env = {k: v for k, v in os.environ.items()
           if not k.startswith("KANEFMU_")}  # nothing pointing back at this checkout
    env["KANEFMU_BUILD_DIR"] = "build"
    run(["cmake", "-S", ".", "-B", "build", "-DKANEFMU_WERROR=ON",
         f"-DKANEFMU_PYTHON={sys.executable}"], clone, 300, env)
    units = sorted(p.stem for p in (clone / "tests" / "unit").glob("test_*.c"))
    run(["cmake", "--build", "build", "-j2", "--target", "kanefmu", *units], clone, 900, env)
    run(["ctest", "--test-dir", "build", "-R", UNIT_TESTS, "--output-on-failure", "-j2"], clone,
        600, env)
    run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *PYTEST_SUBSET], clone,
        900, env)
