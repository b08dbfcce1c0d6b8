#!/usr/bin/env python3
"""Parameter sweeps and Monte-Carlo studies of an FMU, serial or on Dask's distributed scheduler.

    .venv/bin/python scripts/sweep.py out/satellite.fmu --cases cases.csv -o results.csv \\
        --stop-time 10 --step-size 0.01 --scheduler local:2      # or tcp://host:8786, or serial

cases.csv has one column per variable to set (parameters, or start values of states and inputs,
by name) and one row per case. Each task instantiates the FMU once (Co-Simulation) and runs a
chunk of cases one after the other (fmi2Reset between them): set the values, initialise, step to
the stop time, read the outputs. The results are one row per case in case order: the case's
values, the outputs at the stop time, `status` ("ok" or the error) and `error`. A failing case is
reported in its row and does not stop the study. With a scheduler address the same code runs on a
real cluster: the FMU's bytes are sent to the workers, which need no shared file system.

As a module: `run_sweep(fmu_path, cases, stop_time, step_size, scheduler=None)` returns the rows.
"""

import argparse
import csv
import hashlib
import math
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

_UNZIPPED = {}  # per worker process: FMU hash -> (unzip dir, model description)


def _unzipped(fmu_bytes):
    from fmpy import extract, read_model_description

    key = hashlib.sha256(fmu_bytes).hexdigest()
    if key not in _UNZIPPED:
        d = tempfile.mkdtemp(prefix="kanefmu-sweep-")
        path = os.path.join(d, "model.fmu")
        with open(path, "wb") as f:
            f.write(fmu_bytes)
        unzip = extract(path, unzipdir=os.path.join(d, "x"))
        _UNZIPPED[key] = (unzip, read_model_description(path))
    return _UNZIPPED[key]


def run_chunk(fmu_bytes, first, cases, stop_time, step_size, outputs):
    """Runs cases[k] as case number first + k with one FMU instance; returns their rows."""
    from fmpy.fmi2 import FMU2Slave

    unzip, md = _unzipped(fmu_bytes)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    out_vrs = [vr[n] for n in outputs]
    nsteps = int(round(stop_time / step_size))
    rows, fmu, fresh = [], None, True
    for k, case in enumerate(cases):
        row = {"case": first + k, **case}
        try:
            if fmu is None:
                fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                                modelIdentifier=md.coSimulation.modelIdentifier,
                                instanceName=f"sweep{first + k}")
                fmu.instantiate()
                fresh = True
            if not fresh:
                fmu.reset()
            fresh = False
            fmu.setupExperiment(startTime=0.0, stopTime=stop_time)
            names = list(case)
            fmu.setReal([vr[n] for n in names], [float(case[n]) for n in names])
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            for i in range(nsteps):
                fmu.doStep(currentCommunicationPoint=i * step_size, communicationStepSize=step_size)
            y = fmu.getReal(out_vrs)
            if not all(math.isfinite(v) for v in y):
                raise ValueError("an output is not finite")
            row.update(zip(outputs, y))
            row.update(status="ok", error="")
        except Exception as e:  # the case fails, the study goes on with a new instance
            row.update({n: float("nan") for n in outputs})
            row.update(status="failed", error=f"{type(e).__name__}: {e}".replace("\n", " "))
            try:
                fmu.freeInstance()
            except Exception:
                pass
            fmu = None
        rows.append(row)
    if fmu is not None:
        fmu.terminate()
        fmu.freeInstance()
    return rows


def run_sweep(fmu_path, cases, stop_time, step_size, scheduler=None, outputs=None, chunk=25):
    """Rows of results, in case order. scheduler: None (serial, in this process), "local:N"
    (a LocalCluster of N single-threaded worker processes), or a scheduler address."""
    from fmpy import read_model_description

    fmu_bytes = Path(fmu_path).read_bytes()
    md = read_model_description(str(fmu_path))
    if outputs is None:
        outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    names = {v.name for v in md.modelVariables}
    for c in cases:
        for n in c:
            if n not in names:
                raise KeyError(f"{fmu_path} has no variable {n!r}")
    chunks = [(i, cases[i:i + chunk]) for i in range(0, len(cases), chunk)]
    if scheduler is None:
        rows = []
        for first, part in chunks:
            rows += run_chunk(fmu_bytes, first, part, stop_time, step_size, outputs)
        return rows
    from dask.distributed import Client, LocalCluster

    cluster = None
    if scheduler.startswith("local:"):
        cluster = LocalCluster(n_workers=int(scheduler.split(":")[1]), threads_per_worker=1,
                               processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        data = client.scatter(fmu_bytes, broadcast=True)
        futures = [client.submit(run_chunk, data, first, part, stop_time, step_size, outputs,
                                 pure=False) for first, part in chunks]
        rows = [r for part in client.gather(futures) for r in part]
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return sorted(rows, key=lambda r: r["case"])


def write_csv(rows, path):
    keys = list(rows[0]) if rows else []
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("fmu", type=Path)
    ap.add_argument("--cases", type=Path, required=True, help="CSV: a column per variable, a row per case")
    ap.add_argument("-o", "--output", type=Path, required=True, help="CSV of the results")
    ap.add_argument("--stop-time", type=float, required=True)
    ap.add_argument("--step-size", type=float, required=True, help="communication step")
    ap.add_argument("--scheduler", default="serial", help="serial, local:N or a Dask scheduler address")
    ap.add_argument("--chunk", type=int, default=25, help="cases per task (default 25)")
    args = ap.parse_args(argv)
    with open(args.cases, newline="") as f:
        cases = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
    t0 = time.perf_counter()
    rows = run_sweep(args.fmu, cases, args.stop_time, args.step_size,
                     None if args.scheduler == "serial" else args.scheduler, chunk=args.chunk)
    dt = time.perf_counter() - t0
    write_csv(rows, args.output)
    failed = sum(r["status"] != "ok" for r in rows)
    print(f"sweep: {len(rows)} cases ({failed} failed) in {dt:.2f} s, {len(rows) / dt:.1f} cases/s; "
          f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
