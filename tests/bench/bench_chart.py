#!/usr/bin/env python3
"""`kanefmu chart` on the spacecraft (with its small-variable variant, a 10 s slew) and on the car
(a steer and drive scene): the time of the whole command against the issue's target of 60 s
each, and what the charts recommend.

    .venv/bin/python tests/bench/bench_chart.py [--build build]

Writes tests/bench/results/chart.json and the charts, chart_satellite.png / chart_car.png (with
their CSV and summary beside them).
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import time

from bench_common import ROOT, git_state, print_git_state

RESULTS = os.path.join(ROOT, "tests", "bench", "results")
TARGET_S = 60.0
CASES = {
    "satellite": ["models/satellite/satellite.xml", "--variant",
                  "models/satellite/satellite_small.xml",
                  "--input", "Tclock=0.25*(t<5) - 0.25*(t>=5)",
                  "--input", "Tcamera=0.15*(t<5) - 0.15*(t>=5)"],
    "car": ["models/car/car.xml", "--input", "steer=0.04*sin(pi*t/2)*(t>1)",
            "--input", "Tdrive=100*(t>5)"],
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.environ.get("KANEFMU_BUILD_DIR", "build"))
    a = ap.parse_args(argv)
    kanefmu = os.path.join(ROOT, a.build, "src", "kanefmu")
    g = git_state(kanefmu)
    print_git_state(g)
    env = dict(os.environ, KANEFMU_PYTHON=sys.executable)
    out = {"git": g, "target_s": TARGET_S, "cases": {}}
    ok = True
    for name, args in CASES.items():
        png = os.path.join(RESULTS, f"chart_{name}.png")
        c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        w0 = time.perf_counter()
        r = subprocess.run([kanefmu, "chart", *args, "--png", png], capture_output=True,
                           text=True, cwd=ROOT, env=env)
        wall = time.perf_counter() - w0
        c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
        if r.returncode != 0:
            sys.exit(f"kanefmu chart {name} failed:\n{r.stderr}")
        rec = [ln for ln in r.stdout.splitlines() if ln.startswith(("recommended", "no run"))]
        out["cases"][name] = {"command": ["kanefmu", "chart", *args], "wall_s": round(wall, 2),
                              "cpu_s": round(cpu, 2), "summary": r.stdout.splitlines()[:-1],
                              "recommendation": rec[0] if rec else None}
        ok = ok and wall < TARGET_S
        print(f"{name}: {wall:.1f} s wall, {cpu:.1f} s CPU (target {TARGET_S:.0f} s); "
              f"{rec[0] if rec else 'no recommendation'}", flush=True)
    with open(os.path.join(RESULTS, "chart.json"), "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print(f"wrote {os.path.relpath(RESULTS, ROOT)}/chart.json")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
