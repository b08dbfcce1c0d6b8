"""`kanefmu build` compiles the recipe's sources side by side (src/fmu/build.c,
compile_and_link): one `-c` compile per source, at most KANEFMU_JOBS (default: the processors
online) at a time, the largest source first, then one link of the objects. The library is the one
the single command of the recipe makes, whatever the number of jobs."""

import json
import os
import subprocess
import zipfile

import pytest

SAT = "models/satellite/satellite.xml"


def logging_cc(tmp_path, delay):
    """a compiler wrapper that records each call (its arguments, start and end) in a JSON line
    and waits `delay` seconds in each compile, so that overlaps show"""
    log = tmp_path / "cc.log"
    cc = tmp_path / "logging-cc"
    cc.write_text(f"""#!/usr/bin/env python3
import json, os, subprocess, sys, time
t0 = time.time()
if "-c" in sys.argv:
    time.sleep({delay})
r = subprocess.call(["cc"] + sys.argv[1:])
with open({str(log)!r}, "a") as f:
    f.write(json.dumps({{"args": sys.argv[1:], "start": t0, "end": time.time()}}) + "\\n")
sys.exit(r)
""")
    cc.chmod(0o755)
    return cc, log


def build(kanefmu, repo_root, out, cc, jobs):
    env = dict(os.environ, CC=str(cc), KANEFMU_JOBS=str(jobs), SOURCE_DATE_EPOCH="1700000000")
    r = subprocess.run([str(kanefmu), "build", str(repo_root / SAT), "-o", str(out)],
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    with zipfile.ZipFile(out) as z:
        return z.read("binaries/linux64/satellite.so")


def calls(log):
    return [json.loads(line) for line in log.read_text().splitlines()]


def test_sources_compile_side_by_side_then_link_once(kanefmu, repo_root, tmp_path):
    cc, log = logging_cc(tmp_path, delay=1.0)
    build(kanefmu, repo_root, tmp_path / "s.fmu", cc, jobs=2)
    c = calls(log)
    compiles = [x for x in c if "-c" in x["args"]]
    links = [x for x in c if "-c" not in x["args"]]
    srcs = [x["args"][x["args"].index("-c") + 1] for x in compiles]
    # every C file of the recipe once, the generated model among them
    assert sorted(os.path.basename(s) for s in srcs) == sorted(
        ["model.c", "kf_rt_common.c", "kf_rt_me.c", "kf_rt_cs.c", "kf_rt_state.c"])
    assert len(links) == 1 and "-shared" in links[0]["args"]
    assert not any(a.endswith(".c") for a in links[0]["args"])
    assert all("-shared" not in x["args"] for x in compiles)
    # two at a time: some compiles overlap, never three at once, and the link comes last
    overlap = [(a, b) for i, a in enumerate(compiles) for b in compiles[i + 1:]
               if a["start"] < b["end"] and b["start"] < a["end"]]
    assert overlap
    for x in compiles:
        assert sum(y["start"] <= x["start"] < y["end"] for y in compiles) <= 2
    assert links[0]["start"] >= max(x["end"] for x in compiles) - 1e-3
    # the largest source is started first (measured here: the generated model.c of `kanefmu
    # eqs` against the runtime's files of the recipe)
    eqs = tmp_path / "eqs"
    r = subprocess.run([str(kanefmu), "eqs", str(repo_root / SAT), "-o", str(eqs)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    size = {os.path.basename(s): os.path.getsize(s) for s in srcs if os.path.isabs(s)}
    size["model.c"] = (eqs / "model.c").stat().st_size
    # two start at once (which of them first is the processes' race); the rest wait for one
    by_start = sorted(compiles, key=lambda x: x["start"])
    first_two = {os.path.basename(x["args"][x["args"].index("-c") + 1]) for x in by_start[:2]}
    assert max(size, key=size.get) in first_two, (first_two, size)
    assert sorted(size, key=size.get)[-2] in first_two, (first_two, size)

def test_one_job_compiles_one_source_at_a_time(kanefmu, repo_root, tmp_path):
    cc, log = logging_cc(tmp_path, delay=0.2)
    build(kanefmu, repo_root, tmp_path / "s.fmu", cc, jobs=1)
    c = sorted(calls(log), key=lambda x: x["start"])
    assert len(c) == 6 and "-c" not in c[-1]["args"]
    for a, b in zip(c, c[1:]):
        assert a["end"] <= b["start"] + 1e-3


@pytest.mark.parametrize("jobs", [2, 3])
def test_the_library_does_not_depend_on_the_jobs(kanefmu, repo_root, tmp_path, jobs):
    one = build(kanefmu, repo_root, tmp_path / "one.fmu", "cc", jobs=1)
    many = build(kanefmu, repo_root, tmp_path / "many.fmu", "cc", jobs=jobs)
    assert one == many


def test_a_failing_compile_is_reported_and_leaves_nothing(kanefmu, repo_root, tmp_path):
    """a compiler that fails on one source while another compiles: the error names it, the exit
    is non-zero, and neither the FMU nor a temporary file is left"""
    cc = tmp_path / "failing-cc"
    cc.write_text('#!/bin/sh\nfor a in "$@"; do case "$a" in *kf_rt_me.c) '
                  'echo "kf_rt_me.c:1:1: error: refused by the test" >&2; exit 1;; esac; done\n'
                  'exec cc "$@"\n')
    cc.chmod(0o755)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    env = dict(os.environ, CC=str(cc), KANEFMU_JOBS="2", TMPDIR=str(tmp))
    r = subprocess.run([str(kanefmu), "build", str(repo_root / SAT), "-o", str(out / "s.fmu")],
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode != 0
    assert "refused by the test" in r.stderr and "failed" in r.stderr
    assert list(out.iterdir()) == [] and list(tmp.iterdir()) == []


def test_a_large_model_compiles_in_parts_to_the_same_numbers(kanefmu, repo_root, tmp_path):
    """a 20-link chain's model.c comes in 2 parts: the build compiles it once per part
    (-DKF_PART=1, 2) and links both objects; the FMU's derivatives are bit for bit those of the
    same model.c compiled whole by the rebuild command of sources/README.txt"""
    import ctypes
    import shutil
    import sys

    import numpy as np
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Model

    model = tmp_path / "chain20.xml"
    subprocess.run([sys.executable, str(repo_root / "models/chain/chain.py"), "20", "-o",
                    str(model)], check=True)
    cc, log = logging_cc(tmp_path, delay=0.0)
    out = tmp_path / "chain20.fmu"
    env = dict(os.environ, CC=str(cc), KANEFMU_JOBS="2")
    r = subprocess.run([str(kanefmu), "build", str(model), "-o", str(out)], capture_output=True,
                       text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    c = calls(log)
    model_parts = sorted(next(a for a in x["args"] if a.startswith("-DKF_PART="))
                         for x in c if "sources/model.c" in x["args"])
    assert model_parts == ["-DKF_PART=1", "-DKF_PART=2"]
    link = next(x for x in c if "-c" not in x["args"])
    assert sum(a.endswith(".o") and "model.part" in a for a in link["args"]) == 2

    parts = tmp_path / "parts"
    whole = tmp_path / "whole"
    with zipfile.ZipFile(out) as z:
        z.extractall(parts)
    src = (parts / "sources" / "model.c").read_text()
    assert "compiled in 2 parts" in src
    shutil.copytree(parts, whole)
    so = whole / "binaries" / "linux64" / "chain20.so"
    so.unlink()
    readme = (whole / "sources" / "README.txt").read_text()
    command = next(l for l in readme.splitlines() if l.strip().startswith("cc ")).split()
    assert "-DKF_PART" not in " ".join(command)
    r = subprocess.run(command, cwd=whole / "sources", capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    shutil.move(str(whole / "sources" / "chain20.so"), str(so))

    md = read_model_description(str(out))
    nx = len(md.derivatives)
    rng = np.random.default_rng(3)
    states = rng.uniform(-1.0, 1.0, size=(4, nx))

    def derivatives(d, name):
        m = FMU2Model(guid=md.guid, unzipDirectory=str(d),
                      modelIdentifier=md.modelExchange.modelIdentifier, instanceName=name)
        m.instantiate()
        m.setupExperiment(startTime=0.0)
        m.enterInitializationMode()
        m.exitInitializationMode()
        m.enterContinuousTimeMode()
        res = []
        x, dx = (ctypes.c_double * nx)(), (ctypes.c_double * nx)()
        for s in states:
            x[:] = list(s)
            m.setContinuousStates(x, nx)
            m.getDerivatives(dx, nx)
            res.append(list(dx))
        m.terminate()
        m.freeInstance()
        return np.array(res)

    a, b = derivatives(parts, "parts"), derivatives(whole, "whole")
    assert np.all(np.isfinite(a)) and np.abs(a).max() > 0
    assert np.array_equal(a, b), np.abs(a - b).max()
