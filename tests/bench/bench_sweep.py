#!/usr/bin/env python3
"""Throughput of scripts/sweep.py: cases per second on a Dask LocalCluster of 1 and 2 worker
processes against the serial loop in this process, the same cases side by side, checked equal.

    .venv/bin/python tests/bench/bench_sweep.py [--kanefmu build/src/kanefmu] [--cases 200]
        [--stop-time 5] [--step-size 0.01]

The case: the spacecraft (models/satellite/satellite.xml) from random clock and camera start
angles, for --stop-time at --step-size communication steps. The cluster's start-up is
timed apart from the study (a real cluster is up before the study). The machine is shared: the
load average is printed before and after. Writes tests/bench/results/sweep.json.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path[:0] = [HERE, os.path.join(ROOT, "scripts")]
from bench_common import git_state, print_git_state  # noqa: E402
import sweep  # noqa: E402


def load():
    return open("/proc/loadavg").read().split()[:3]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--kanefmu", default=os.path.join(ROOT, "build", "src", "kanefmu"))
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--stop-time", type=float, default=5.0)
    ap.add_argument("--step-size", type=float, default=0.01)
    a = ap.parse_args()
    gs = git_state(a.kanefmu)
    print_git_state(gs)
    tmp = tempfile.mkdtemp()
    fmu = os.path.join(tmp, "satellite.fmu")
    subprocess.run([a.kanefmu, "build", os.path.join(ROOT, "models/satellite/satellite.xml"), "-o", fmu,
                    "-q"], check=True)
    rng = np.random.default_rng(1)
    cases = [{"q_C": rng.uniform(-1, 1), "q_D": rng.uniform(-1, 1)} for _ in range(a.cases)]
    print("load before", load(), flush=True)
    T, h = a.stop_time, a.step_size
    res = {"git": gs, "cases": a.cases, "stop_time": T, "step_size": h, "load_before": load()}
    t0 = time.perf_counter()
    serial = sweep.run_sweep(fmu, cases, T, h)
    res["serial_s"] = time.perf_counter() - t0
    from dask.distributed import Client, LocalCluster
    for n in (1, 2):
        t0 = time.perf_counter()
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
        up = time.perf_counter() - t0
        t0 = time.perf_counter()
        rows = sweep.run_sweep(fmu, cases, T, h, scheduler=cluster.scheduler_address)
        res[f"cluster{n}_s"] = time.perf_counter() - t0
        res[f"cluster{n}_startup_s"] = up
        client.close()
        cluster.close()
        same = all(r == s or all((r[k] == s[k]) or (r[k] != r[k] and s[k] != s[k]) for k in r)
                   for r, s in zip(rows, serial))
        res[f"cluster{n}_identical"] = bool(same)
    res["load_after"] = load()
    for k in ("serial", "cluster1", "cluster2"):
        res[f"{k}_cases_per_s"] = a.cases / res[f"{k}_s"]
    res["speedup_2_workers"] = res["serial_s"] / res["cluster2_s"]
    for k, v in res.items():
        if k != "git":
            print(f"{k}: {v}")
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    name = "sweep.json" if (T, h) == (5.0, 0.01) else f"sweep_T{T:g}_h{h:g}.json"
    with open(os.path.join(HERE, "results", name), "w") as f:
        json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
