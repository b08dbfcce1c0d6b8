#!/usr/bin/env python3
"""How long `kanefmu build models/satellite/satellite.xml -o X.fmu` takes, and where it goes.

    .venv/bin/python tests/bench/bench_build.py [--kanefmu build-bench/src/kanefmu] [--repeat 5]

- whole build: wall clock and CPU (user + sys of kanefmu and the compiler it runs), best and
  median of --repeat runs;
- generation: `kanefmu eqs MODEL -o DIR` (read, formulate, emit model.c and the listing), and the
  generation_ms `kanefmu stats` reports (read and formulate only);
- compile: CC points at a wrapper that runs the compiler under /usr/bin/time, so the compiler
  invocations of the recipe (one per source, side by side, then the link: src/fmu/build.c) are
  timed inside the very build they belong to (same arguments, same files, same machine state)
  instead of being re-created by hand; the FMU honours $CC. Compile CPU is the sum over those
  invocations; compile wall is the `compile` stage of `kanefmu build -v`;
- the rest (writing the sources, modelDescription.xml, zipping, the rename): whole build minus
  generation minus compile, per run;
- and, apart, the recipe's compile split into its files: each .c of the FMU's sources/ compiled
  alone with the recipe's flags (-c), and the link, from the sources the FMU ships.

The machine is shared: the load average (/proc/loadavg, as `uptime` shows it) is printed before
and after, and CPU times are given beside wall times. Target: the whole build under 3 s.
Writes tests/bench/results/build.json.
"""

from __future__ import annotations

import argparse
import datetime
import io
import json
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
import zipfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_common import git_state, print_git_state, templates_from_head  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
RESULTS = os.path.join(HERE, "results")
SATELLITE = os.path.join(ROOT, "models", "satellite", "satellite.xml")
TARGET_S = 3.0
TIME = "/usr/bin/time"

WRAPPER = """#!/bin/sh
# the compiler of the recipe, timed: "wall user sys" appended to $KF_BENCH_CC_LOG
exec {time} -f "%e %U %S" -a -o "$KF_BENCH_CC_LOG" {cc} "$@"
"""


def uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        with open("/proc/loadavg") as f:
            return "load average: " + ", ".join(f.read().split()[:3])


def timed(argv: list[str], env=None, cwd=None) -> tuple[float, float, subprocess.CompletedProcess]:
    """(wall s, CPU s of the child and its children, result)"""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=cwd)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    if p.returncode != 0:
        sys.exit(f"{' '.join(argv)} failed ({p.returncode}):\n{p.stderr}")
    return wall, cpu, p


def summary(xs: list[float]) -> dict:
    return {"best": min(xs), "median": statistics.median(xs), "all": xs}


def fmt_table(header: list[str], rows: list[list]) -> str:
    cells = [[str(c) for c in r] for r in rows]
    w = [max(len(header[i]), *(len(r[i]) for r in cells)) for i in range(len(header))]

    def line(r):
        return "  ".join(c.ljust(w[i]) if i == 0 else c.rjust(w[i])
                         for i, c in enumerate(r)).rstrip()

    return "\n".join([line(header), line(["-" * x for x in w])] + [line(r) for r in cells])


def recipe_split(fmu: str, tmp: str, repeat: int) -> dict:
    """each .c of the recipe compiled alone (-c, the recipe's flags), then the link"""
    src = os.path.join(tmp, "split")
    with zipfile.ZipFile(fmu) as z:
        z.extractall(src)
    sdir = os.path.join(src, "sources")
    # the concrete command the FMU's README.txt gives (the recipe with the placeholders filled)
    with open(os.path.join(sdir, "README.txt")) as f:
        line = next(x for x in f if "-shared" in x)
    words = line.split()[1:]
    flags = [w for w in words if w.startswith("-") and not w.startswith(("-I", "-Wl", "-l"))
             and w not in ("-shared", "-o")]
    incs = [w for w in words if w.startswith("-I")]
    sources = [w for w in words if w.endswith(".c")]
    libs = [w for w in words if w.endswith(".a")]
    ldflags = [w for w in words if w.startswith(("-Wl", "-l"))]
    cc = os.environ.get("CC", "cc")
    out = {"flags": flags, "files": {}}
    objs = []
    for s in sources:
        obj = os.path.join(sdir, s[:-2] + ".o")
        walls, cpus = [], []
        for _ in range(repeat):
            w, c, _ = timed([cc, *flags, *incs, "-c", s, "-o", obj], cwd=sdir)
            walls.append(w)
            cpus.append(c)
        out["files"][os.path.basename(s)] = {"wall": summary(walls), "cpu": summary(cpus)}
        objs.append(obj)
    if libs and all(os.path.exists(x) for x in libs):
        walls, cpus = [], []
        for _ in range(repeat):
            w, c, _ = timed([cc, *flags, *objs, "-shared", "-o", os.path.join(tmp, "x.so"),
                             *[x for x in ldflags if x != "-lm"], *libs, "-lm"], cwd=sdir)
            walls.append(w)
            cpus.append(c)
        out["link"] = {"wall": summary(walls), "cpu": summary(cpus)}
        # and the whole line as README.txt gives it: one compiler call for all of it
        one = [cc, *words]
        one[one.index("-o") + 1] = os.path.join(tmp, "y.so")
        walls, cpus = [], []
        for _ in range(repeat):
            w, c, _ = timed(one, cwd=sdir)
            walls.append(w)
            cpus.append(c)
        out["one_call"] = {"wall": summary(walls), "cpu": summary(cpus)}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kanefmu", default=os.environ.get(
        "KANEFMU", os.path.join(ROOT, "build-bench", "src", "kanefmu")))
    ap.add_argument("--templates", choices=("worktree", "HEAD"), default="worktree",
                    help="the runtime to build the FMU with: templates/ as it is, or as "
                    "committed (git archive HEAD)")
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args(argv)
    if not os.access(a.kanefmu, os.X_OK):
        sys.exit(f"{a.kanefmu}: not found; build first: cmake -S . -B build-bench "
                 "-DCMAKE_BUILD_TYPE=Release && cmake --build build-bench -j2")
    if not os.access(TIME, os.X_OK):
        sys.exit(f"{TIME} is needed to time the compiler (Debian package 'time')")
    os.makedirs(RESULTS, exist_ok=True)
    cc = shutil.which(os.environ.get("CC", "cc"))
    cc_version = subprocess.run([cc, "--version"], capture_output=True,
                                text=True).stdout.splitlines()[0]
    up0 = uptime()
    gs = git_state(a.kanefmu)
    print(f"uptime: {up0}  ({os.cpu_count()} CPUs; {cc_version})", flush=True)
    print_git_state(gs)
    print(f"runtime: templates/ of the {'commit' if a.templates == 'HEAD' else 'working tree'}")

    tmp = tempfile.mkdtemp(prefix="kf-bench-build-")
    try:
        wrapper = os.path.join(tmp, "cc-timed")
        with open(wrapper, "w") as f:
            f.write(WRAPPER.format(time=TIME, cc=cc))
        os.chmod(wrapper, 0o755)
        cc_log = os.path.join(tmp, "cc.log")
        env = dict(os.environ, CC=wrapper, KF_BENCH_CC_LOG=cc_log)
        if a.templates == "HEAD":
            env["KANEFMU_TEMPLATES"] = templates_from_head(tmp)
        fmu = os.path.join(tmp, "tmp.fmu")

        # warm-up: page cache, the compiler's own files
        timed([a.kanefmu, "build", SATELLITE, "-o", fmu], env=env)
        open(cc_log, "w").close()

        total_w, total_c, comp_w, comp_c, gen_w, gen_c, stats_ms = [], [], [], [], [], [], []
        rest_w, rest_c = [], []
        for i in range(a.repeat):
            w, c, _ = timed([a.kanefmu, "eqs", SATELLITE, "-o", os.path.join(tmp, f"eqs{i}")])
            gen_w.append(w)
            gen_c.append(c)
            _, _, p = timed([a.kanefmu, "stats", SATELLITE])
            stats_ms.append(json.loads(p.stdout.strip().splitlines()[-1])["generation_ms"])
            with open(cc_log) as f:
                seen = len(f.read().splitlines())
            w, c, p = timed([a.kanefmu, "build", SATELLITE, "-o", fmu, "-v"], env=env)
            total_w.append(w)
            total_c.append(c)
            with open(cc_log) as f:
                calls = [[float(x) for x in line.split()] for line in f.read().splitlines()[seen:]]
            cu = sum(x[1] for x in calls)
            cs = sum(x[2] for x in calls)
            stage = [l for l in p.stderr.splitlines() if l.startswith("kanefmu: compile")]
            cw = float(stage[-1].split()[-2]) / 1e3
            comp_w.append(cw)
            comp_c.append(cu + cs)
            rest_w.append(w - cw - gen_w[-1])
            rest_c.append(c - cu - cs - gen_c[-1])
        size = os.path.getsize(fmu)
        split = recipe_split(fmu, tmp, 3)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    up1 = uptime()

    res = {
        "date": datetime.datetime.now().isoformat(timespec="seconds"), "host": platform.node(),
        "cpus": os.cpu_count(), "cc": cc_version, "git": gs, "templates": a.templates,
        "uptime_before": up0,
        "uptime_after": up1,
        "repeat": a.repeat, "fmu_bytes": size,
        "build": {"wall": summary(total_w), "cpu": summary(total_c)},
        "generation_eqs": {"wall": summary(gen_w), "cpu": summary(gen_c)},
        "generation_stats_ms": summary(stats_ms),
        "compile": {"wall": summary(comp_w), "cpu": summary(comp_c)},
        "rest": {"wall": summary(rest_w), "cpu": summary(rest_c)},
        "recipe_split": split,
    }

    def row(name, wall, cpu=None):
        return [name, f"{min(wall):.3f}", f"{statistics.median(wall):.3f}",
                f"{min(cpu):.3f}" if cpu else "", f"{statistics.median(cpu):.3f}" if cpu else ""]

    print(f"\n`kanefmu build models/satellite/satellite.xml -o tmp.fmu`, {a.repeat} runs "
          f"({size} bytes)")
    print(fmt_table(["s", "wall best", "wall median", "CPU best", "CPU median"], [
        row("whole build", total_w, total_c),
        row("  generation (kanefmu eqs)", gen_w, gen_c),
        row("  compile (the recipe's cc)", comp_w, comp_c),
        row("  rest: sources, XML, zip", rest_w, rest_c),
        ["  (stats generation_ms)", f"{min(stats_ms) / 1e3:.4f}",
         f"{statistics.median(stats_ms) / 1e3:.4f}", "", ""],
    ]))
    print("\nthe recipe's compile, one file at a time (-c, best of 3)")
    rows = [[s, f"{v['wall']['best']:.3f}", f"{v['cpu']['best']:.3f}"]
            for s, v in split["files"].items()]
    if "link" in split:
        rows.append(["link (-shared, static SUNDIALS)", f"{split['link']['wall']['best']:.3f}",
                     f"{split['link']['cpu']['best']:.3f}"])
    if "one_call" in split:
        rows.append(["all of it in one cc call (README.txt)",
                     f"{split['one_call']['wall']['best']:.3f}",
                     f"{split['one_call']['cpu']['best']:.3f}"])
    print(fmt_table(["file", "wall s", "CPU s"], rows))
    best = min(total_w)
    med = statistics.median(total_w)
    print(f"\ntarget < {TARGET_S:g} s: best {best:.2f} s, median {med:.2f} s wall: "
          + ("met" if med < TARGET_S else f"MISSED by {med - TARGET_S:.2f} s (median)")
          + f"; CPU median {statistics.median(total_c):.2f} s")
    print(f"uptime after: {up1}")
    with open(os.path.join(RESULTS, "build.json"), "w") as f:
        json.dump(res, f, indent=1)
        f.write("\n")
    print(f"wrote {os.path.relpath(RESULTS, ROOT)}/build.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
