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

def test_one_job_compiles_in_one_command(kanefmu, repo_root, tmp_path):
    cc, log = logging_cc(tmp_path, delay=0.0)
    build(kanefmu, repo_root, tmp_path / "s.fmu", cc, jobs=1)
    c = calls(log)
    assert len(c) == 1 and "-c" not in c[0]["args"]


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
