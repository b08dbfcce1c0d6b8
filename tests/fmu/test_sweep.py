"""scripts/sweep.py: a study on a Dask LocalCluster with two workers gives the same rows, bit for
bit, as the same cases run serially; a failing case is reported in its row and the others run."""

import csv
import math
import subprocess
import sys

import numpy as np
import pytest

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[2] / "scripts"))
import sweep  # noqa: E402

pytest.importorskip("dask.distributed")


@pytest.fixture(scope="module")
def fmu(kanefmu, repo_root, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "pendulum.fmu"
    r = subprocess.run([str(kanefmu), "build", str(repo_root / "models/pendulum/pendulum.xml"), "-o",
                        str(out), "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out


def cases(n):
    rng = np.random.default_rng(3)
    cs = [{"L": rng.uniform(0.3, 1.0), "m": rng.uniform(0.5, 2.0), "q_theta": rng.uniform(-1, 1)}
          for _ in range(n)]
    cs[5]["L"] = float("nan")  # refused by fmi2SetReal: this case fails, the others go on
    return cs


def test_cluster_matches_serial_and_failures_stay_in_their_row(fmu):
    cs = cases(24)
    serial = sweep.run_sweep(fmu, cs, 1.0, 0.01, chunk=5)
    dist = sweep.run_sweep(fmu, cs, 1.0, 0.01, scheduler="local:2", chunk=5)
    assert [r["case"] for r in dist] == list(range(24))
    assert [r["status"] for r in serial] == ["failed" if k == 5 else "ok" for k in range(24)]
    assert "Exception" in serial[5]["error"] or "Error" in serial[5]["error"], serial[5]
    for a, b in zip(serial, dist):
        assert a.keys() == b.keys()
        for k in a:
            if isinstance(a[k], float) and math.isnan(a[k]):
                assert math.isnan(b[k])
            else:
                assert a[k] == b[k], (k, a[k], b[k])
    # released from rest at q_theta with no torque, the pendulum never swings past it
    for r, c in zip(serial, cs):
        if r["status"] == "ok":
            assert abs(r["angle"]) <= abs(c["q_theta"]) + 1e-6


def test_command_line_writes_a_table(fmu, repo_root, tmp_path):
    cfile = tmp_path / "cases.csv"
    with open(cfile, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["L", "q_theta"])
        w.writeheader()
        for c in cases(8):
            w.writerow({"L": c["L"], "q_theta": c["q_theta"]})
    out = tmp_path / "res.csv"
    r = subprocess.run([sys.executable, str(repo_root / "scripts" / "sweep.py"), str(fmu), "--cases",
                        str(cfile), "-o", str(out), "--stop-time", "0.5", "--step-size", "0.01"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "8 cases (1 failed)" in r.stdout
    rows = list(csv.DictReader(open(out)))
    assert len(rows) == 8 and rows[5]["status"] == "failed" and rows[0]["status"] == "ok"
    assert {"case", "L", "q_theta", "angle", "rate", "bob_x", "status", "error"} <= set(rows[0])
