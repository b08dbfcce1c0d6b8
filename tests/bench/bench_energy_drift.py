#!/usr/bin/env python3
"""The undamped spacecraft's energy drift over 1000 s at each tolerance, per solver.method.

    .venv/bin/python tests/bench/bench_energy_drift.py [--build build] [--stop 1000] [--step 0.1]

The spacecraft with the output `energy` (kinetic() + the flexure springs' potential,
tests/fmu/energy_variant.py), its flexure damping cE = cF set to 0 so that the energy is
constant, no torques, two initial states: `boom` (the boom's vibration alone, 2e-5 J) and
`tumble` (bus, clock and camera turning, 0.1155 J). Co-Simulation through fmpy with 0.1 s
communication steps; for each solver.method (0 BDF, 1 Adams, 2 automatic, 3 explicit and
4 implicit Runge-Kutta) at rtol 1e-4 .. 1e-10, and RK4 (5) at fixed steps of solver.maxStep
1e-2 .. 1e-3 s: the largest |E(t) - E(0)| / E(0) over the run and the end's (E(T) - E(0)) /
E(0) (negative: energy lost). The statuses other than fmi2OK are counted.

Writes tests/bench/results/energy_drift.json (with the commit it ran at).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "fmu"))
from bench_common import git_state, print_git_state  # noqa: E402
import energy_variant as ev  # noqa: E402

ROOT = HERE.parents[1]
METHODS = {0: "BDF", 1: "Adams", 2: "auto", 3: "ERK", 4: "DIRK"}
RTOLS = [1e-4, 1e-6, 1e-8, 1e-10]
RK4_STEPS = [1e-2, 3e-3, 1e-3]


def run(md, d, method, rtol, max_step, scene, t_end, h):
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="drift")
    s.instantiate()
    s.setInteger([vr["solver.method"]], [method])
    start = {**ev.UNDAMPED, **ev.SCENES[scene]}
    if max_step:
        start["solver.maxStep"] = max_step
    s.setReal([vr[k] for k in start], list(start.values()))
    s.setupExperiment(tolerance=rtol, startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    e, statuses = [s.getReal([vr["energy"]])[0]], {}
    for k in range(int(round(t_end / h))):
        st = s.fmi2DoStep(s.component, k * h, h, 1)
        if st:
            statuses[str(st)] = statuses.get(str(st), 0) + 1
        e.append(s.getReal([vr["energy"]])[0])
    s.terminate()
    s.freeInstance()
    e = np.array(e)
    return {"E0": e[0], "max_drift": float(np.abs(e - e[0]).max() / e[0]),
            "end_drift": float((e[-1] - e[0]) / e[0]), "statuses": statuses}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=str(ROOT / "build"))
    ap.add_argument("--stop", type=float, default=1000.0)
    ap.add_argument("--step", type=float, default=0.1)
    a = ap.parse_args()
    kanefmu = os.path.join(a.build, "src", "kanefmu")
    g = git_state(kanefmu)
    print_git_state(g)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        model = ev.write(Path(tmp) / "satellite_energy.xml")
        fmu = os.path.join(tmp, "satellite_energy.fmu")
        subprocess.run([kanefmu, "build", str(model), "-o", fmu], check=True, capture_output=True)
        md, d = read_model_description(fmu), extract(fmu, os.path.join(tmp, "x"))
        cases = [(m, r, None) for m in METHODS for r in RTOLS] + [(5, 1e-6, hs) for hs in RK4_STEPS]
        for scene in ev.SCENES:
            for method, rtol, hs in cases:
                r = run(md, d, method, rtol, hs, scene, a.stop, a.step)
                name = "RK4" if method == 5 else METHODS[method]
                what = f"maxStep {hs:g}" if hs else f"rtol {rtol:g}"
                print(f"{scene:6s} {name:5s} {what:14s} E0 {r['E0']:.4g} J  max drift "
                      f"{r['max_drift']:.2e}  end {r['end_drift']:+.2e}  {r['statuses'] or ''}",
                      flush=True)
                rows.append({"scene": scene, "method": method, "name": name,
                             "rtol": None if hs else rtol, "max_step": hs, **r})
    out = HERE / "results" / "energy_drift.json"
    out.write_text(json.dumps({"git": g, "stop": a.stop, "step": a.step, "runs": rows}, indent=1)
                   + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
