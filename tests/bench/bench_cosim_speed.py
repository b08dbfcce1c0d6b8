#!/usr/bin/env python3
"""Work-precision of kanefmu Co-Simulation against fmpy's and scipy's integrators on the same FMU's
Model Exchange interface: is CS on the Pareto front (error against CPU time)?

    .venv/bin/python tests/bench/bench_cosim_speed.py [--build build] [--quick]   # ~3-5 min

Scenes (every method solves the same problem: the inputs are sampled at each communication point
t_k = k h and held over [t_k, t_k + h], as a co-simulation master holds them):

- sat_bangbang: the spacecraft (models/satellite), 20 s slew, h = 10 ms, clock and camera motor
  torques +T for t < 10 s and -T after (the clock turns about 1 rad);
- sat_sine: the same, T sin(2 pi t / 20 s), a new value at every communication point;
- car: models/car, 10 s, h = 10 ms, steer 0.04 rad sin(2 pi t / 10 s) and drive torque
  100 N.m sin(2 pi t / 10 s), a new value at every communication point.

Methods, each over a sweep of its accuracy knob:

- kanefmu CS, stepped from the C master tests/bench/cs_master.c (timed in C: instantiate to free),
  fmi2SetupExperiment's tolerance swept, solver.method 2 (automatic, the default), 1 (Adams),
  0 (BDF);
- fmpy ME: fmpy.simulate_fmu(ModelExchange) with CVode (rtol swept) and with fmpy's forward Euler
  (step h, h/4, h/16: fmpy's Euler takes one step per output interval, so the output interval is
  the step and the rows at the communication points are compared); the inputs given as a step table (every sample twice, so fmpy stops at
  each communication point as an input event and applies the new value there). fmpy's
  Input.nextEvent is a linear search over all event times (quadratic in the number of steps); it is
  replaced here by a binary search so fmpy is timed for its integration, not for that search;
- scipy.integrate RK45, DOP853, Radau, LSODA (rtol swept, atol = rtol x the FMU's state
  nominals, as kanefmu uses them) on fmi2GetDerivatives through fmpy's FMU2Model, one solver
  object per communication step (the input held, the solver restarted at each new value).

Error: the outputs at every communication point against the exact zero-order-hold solution,
classical RK4 on the ME interface in cs_master (rk4:N, N substeps per step), checked against N/2;
per output the largest |difference| divided by that output's largest |value| (its amplitude), and
the largest of these over the outputs. CPU time: process CPU (the machine is shared; wall time is
noisier), best of --repeat for the CS runs (each only milliseconds), one run for the Python ones.

The chart (results/cosim_pareto_<scene>.png) puts every run on error against CPU time, log-log,
and the Pareto front (the runs no other run beats on both); results/cosim_speed.json holds the
points, the front and, per CS point, which runs dominate it. The commit is in the JSON and in the
figures' titles.
"""

import argparse
import bisect
import ctypes
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_common import git_state, print_git_state  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "tests" / "bench" / "results"

SCENES = {
    "sat_bangbang": {"model": "models/satellite/satellite.xml", "t_end": 20.0, "h": 0.01,
                     "profile": "bangbang", "inputs": ("Tclock", "Tcamera"),
                     "amp": (0.0625, 0.0375), "rk4": 40},
    "sat_sine": {"model": "models/satellite/satellite.xml", "t_end": 20.0, "h": 0.01,
                 "profile": "sine", "inputs": ("Tclock", "Tcamera"), "amp": (0.08, 0.075),
                 "rk4": 40},
    "car": {"model": "models/car/car.xml", "t_end": 10.0, "h": 0.01, "profile": "sine",
            "inputs": ("steer", "Tdrive"), "amp": (0.04, 100.0), "rk4": 40},
}
CS_RTOLS = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10]
CS_SOLVERS = {"kanefmu CS auto (2)": 2, "kanefmu CS Adams (1)": 1, "kanefmu CS BDF (0)": 0}
ME_RTOLS = [1e-3, 1e-5, 1e-7, 1e-9]
SCIPY = ["RK45", "DOP853", "Radau", "LSODA"]
EULER_DIV = [1, 4, 16]


def inputs_of(sc):
    """(n, 2) input values held over step k, the shapes cs_master uses"""
    n = int(round(sc["t_end"] / sc["h"]))
    t = np.arange(n) * sc["h"]
    if sc["profile"] == "bangbang":
        s = np.where(np.arange(n) < n // 2, 1.0, -1.0)
    else:
        s = np.sin(2 * np.pi * t / sc["t_end"])
    return np.outer(s, sc["amp"])


def step_table(sc, u):
    """fmpy input table: each sample at its step's start and again at its end (a step change)"""
    n, h = u.shape[0], sc["h"]
    names = sc["inputs"]
    dt = [("time", float)] + [(nm, float) for nm in names]
    tab = np.zeros(2 * n, dtype=dt)
    t = np.arange(n) * h
    tab["time"][0::2], tab["time"][1::2] = t, t + h
    for j, nm in enumerate(names):
        tab[nm][0::2] = tab[nm][1::2] = u[:, j]
    return tab


def patch_fmpy_input_search():
    import fmpy.simulation as fs

    def next_event(self, time_):
        if self.t is None:
            return float("inf")
        ev = self.t_events
        i = bisect.bisect_right(ev, time_)
        while i < len(ev) and np.isclose(ev[i], time_):
            i += 1
        return ev[i] if i < len(ev) else float("inf")

    orig = fs.Input.__init__

    def init(self, *a, **k):
        orig(self, *a, **k)
        if self.t is not None:
            self.t_events = np.sort(np.asarray(self.t_events, dtype=float))

    fs.Input.__init__ = init
    fs.Input.nextEvent = next_event


class Scene:
    def __init__(self, name, sc, kanefmu, master, tmp):
        from fmpy import extract, read_model_description

        self.name, self.sc = name, sc
        fmu = tmp / f"{name}.fmu"
        subprocess.run([str(kanefmu), "build", str(ROOT / sc["model"]), "-o", str(fmu)],
                       check=True, capture_output=True)
        self.md = read_model_description(str(fmu))
        self.dir = extract(str(fmu), str(tmp / name))
        self.so = Path(self.dir) / "binaries" / "linux64" / \
            f"{self.md.coSimulation.modelIdentifier}.so"
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.master, self.tmp = master, tmp
        self.u = inputs_of(sc)
        self.n = self.u.shape[0]

    def cs_master(self, mode, solver=None):
        sc = self.sc
        out = self.tmp / "out.bin"
        cmd = [str(self.master)] + (["-s", str(solver)] if solver is not None else []) + \
              [str(self.so), self.md.guid, mode, repr(sc["t_end"]), repr(sc["h"]),
               sc["profile"], repr(sc["amp"][0]), repr(sc["amp"][1]),
               str(self.vr[sc["inputs"][0]]), str(self.vr[sc["inputs"][1]]), str(out)] + \
              [str(self.vr[o]) for o in self.outs]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            return None, None, r.stderr.strip().splitlines()[:3]
        cpu, _ = map(float, r.stdout.split())
        return cpu, np.fromfile(out, dtype=float).reshape(-1, len(self.outs)), None

    def fmpy_me(self, solver, rtol=None, step=None):
        import fmpy

        sc = self.sc
        c0 = time.process_time()
        try:
            r = fmpy.simulate_fmu(self.dir, model_description=self.md, fmi_type="ModelExchange",
                                  solver=solver, relative_tolerance=rtol, step_size=step,
                                  stop_time=sc["t_end"], output_interval=step or sc["h"],
                                  input=step_table(sc, self.u), output=self.outs,
                                  record_events=False, set_stop_time=False)
        except Exception as e:  # fmpy raises on a CVode failure
            return time.process_time() - c0, None, str(e).split(": ")[-1][:160]
        cpu = time.process_time() - c0
        t = np.arange(self.n + 1) * sc["h"]
        # the last row at each communication time (after its event)
        tt = np.asarray(r["time"])
        idx = np.searchsorted(tt, t + 1e-9 * sc["h"], side="right") - 1
        if idx.min() < 0 or np.abs(tt[idx] - t).max() > 1e-6 * sc["h"]:
            return cpu, None, "fmpy result misses communication points"
        return cpu, np.column_stack([np.asarray(r[o])[idx] for o in self.outs]), None

    def scipy_me(self, method, rtol):
        from fmpy.fmi2 import FMU2Model
        from scipy import integrate

        md, sc = self.md, self.sc
        nx = len(md.derivatives)
        # md.derivatives lists the derivative variables; the state is what each derives
        nominal = np.array([float(d.variable.derivative.nominal or 1.0) for d in md.derivatives])
        solver_cls = getattr(integrate, method)
        c0 = time.process_time()
        fmu = FMU2Model(guid=md.guid, unzipDirectory=self.dir,
                        modelIdentifier=md.modelExchange.modelIdentifier,
                        instanceName="scipy")
        fmu.instantiate()
        fmu.setupExperiment(tolerance=rtol, startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        while True:
            ev = fmu.newDiscreteStates()
            if not ev[0]:
                break
        fmu.enterContinuousTimeMode()
        xb = np.zeros(nx)
        dxb = np.zeros(nx)
        px = xb.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        pdx = dxb.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        fmu.getContinuousStates(px, nx)
        x = xb.copy()
        comp = fmu.component
        set_time, set_x, get_dx = fmu.fmi2SetTime, fmu.fmi2SetContinuousStates, \
            fmu.fmi2GetDerivatives

        def f(t, y):
            set_time(comp, t)
            xb[:] = y
            set_x(comp, px, nx)
            get_dx(comp, pdx, nx)
            return dxb.copy()

        vin = [self.vr[i] for i in sc["inputs"]]
        vout = [self.vr[o] for o in self.outs]
        rec = np.zeros((self.n + 1, len(self.outs)))
        rec[0] = fmu.getReal(vout)
        h, atol = sc["h"], rtol * nominal
        first = None
        for k in range(self.n):
            fmu.setReal(vin, list(self.u[k]))
            t0 = k * h
            s = solver_cls(f, t0, x, t0 + h, rtol=rtol, atol=atol,
                           **({"first_step": first} if first else {}))
            while s.status == "running":
                try:
                    msg = s.step()
                except Exception as e:  # the FMU's status through fmpy
                    msg = str(e)[:160]
                    s.status = "failed"
                if s.status == "failed":
                    fmu.terminate()
                    fmu.freeInstance()
                    return time.process_time() - c0, None, f"{method}: {msg}"
            # the next solver starts with the last step size (as an integrator restarted at a
            # communication point would), not from scipy's own first-step guess
            first = min(s.step_size, h) if s.step_size else None
            x = s.y.copy()
            set_time(comp, t0 + h)
            xb[:] = x
            set_x(comp, px, nx)
            rec[k + 1] = fmu.getReal(vout)
        fmu.terminate()
        fmu.freeInstance()
        return time.process_time() - c0, rec, None


def rel_error(y, ref):
    scale = np.maximum(np.abs(ref).max(axis=0), 1e-300)
    return float((np.abs(y - ref).max(axis=0) / scale).max())


def pareto(points):
    """indices of the points no other point beats on both CPU time and error"""
    front = []
    for i, p in enumerate(points):
        if not any(q["cpu_s"] <= p["cpu_s"] and q["err"] <= p["err"] and
                   (q["cpu_s"] < p["cpu_s"] or q["err"] < p["err"]) for q in points):
            front.append(i)
    return front


def plot(name, pts, front, floor, git, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5))
    methods = list(dict.fromkeys(p["method"] for p in pts))
    for m in methods:
        mp = sorted((p for p in pts if p["method"] == m), key=lambda p: p["knob"], reverse=True)
        cs = m.startswith("kanefmu")
        ax.plot([p["cpu_s"] for p in mp], [p["err"] for p in mp],
                marker="o" if cs else "s", lw=2.2 if cs and "auto" in m else 1.0,
                ms=5 if cs else 4, label=m)
    fp = sorted((pts[i] for i in front), key=lambda p: p["cpu_s"])
    ax.step([p["cpu_s"] for p in fp], [p["err"] for p in fp], where="post", color="k",
            lw=0.8, ls="--", label="Pareto front")
    ax.axhline(floor, color="grey", lw=0.6, ls=":", label="reference N vs N/2")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("CPU s (process time)")
    ax.set_ylabel("largest error / amplitude over the outputs")
    ax.set_title(f"{name}: CS vs ME integrators, inputs held per step "
                 f"(commit {git['commit'][:10]})", fontsize=9)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.environ.get("KANEFMU_BUILD_DIR", "build"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="one scene (sat_sine), fewer points")
    ap.add_argument("--scenes", default=",".join(SCENES))
    args = ap.parse_args(argv)
    patch_fmpy_input_search()
    build = (ROOT / args.build).resolve()
    kanefmu = build / "src" / "kanefmu"
    git = git_state(str(kanefmu))
    print_git_state(git)
    tmp = Path(tempfile.mkdtemp(prefix="kf_pareto_"))
    master = tmp / "cs_master"
    subprocess.run(["cc", "-O2", "-std=c11", f"-I{ROOT}/tests/runtime", f"-I{ROOT}/tests/unit",
                    f"-I{ROOT}/fmi_headers", str(ROOT / "tests/bench/cs_master.c"), "-o",
                    str(master), "-ldl", "-lm"], check=True)
    scenes = ["sat_sine"] if args.quick else args.scenes.split(",")
    cs_rtols = CS_RTOLS[::2] if args.quick else CS_RTOLS
    me_rtols = ME_RTOLS[:2] if args.quick else ME_RTOLS
    res = {"git": git, "load_before": os.getloadavg(), "scenes": {}}
    w_start = time.time()
    for name in scenes:
        sc = SCENES[name]
        s = Scene(name, sc, kanefmu, master, tmp)
        _, ref, err = s.cs_master(f"rk4:{sc['rk4']}")
        _, ref2, _ = s.cs_master(f"rk4:{sc['rk4'] // 2}")
        if ref is None:
            sys.exit(f"{name}: reference failed: {err}")
        floor = rel_error(ref2, ref)
        print(f"\n{name}: {s.n} steps of {sc['h']} s; reference RK4 {sc['rk4']} vs "
              f"{sc['rk4'] // 2} substeps: {floor:.1e}", flush=True)
        pts, failed = [], []

        def add(method, knob, cpu, y, why):
            if y is None or not np.all(np.isfinite(y)):
                failed.append({"method": method, "knob": knob, "why": why or "non-finite"})
                print(f"  {method:24s} {knob:8.0e}  failed: {why}", flush=True)
                return
            p = {"method": method, "knob": knob, "cpu_s": cpu, "err": rel_error(y, ref)}
            pts.append(p)
            print(f"  {method:24s} {knob:8.0e}  {cpu:8.4f} s  err {p['err']:.2e}", flush=True)

        for label, solver in CS_SOLVERS.items():
            for rtol in cs_rtols:
                runs = [s.cs_master(repr(rtol), solver) for _ in range(args.repeat)]
                if any(r[1] is None for r in runs):
                    add(label, rtol, None, None, next(r[2] for r in runs if r[1] is None))
                    continue
                add(label, rtol, min(r[0] for r in runs), runs[0][1], None)
        for rtol in me_rtols:
            add("fmpy ME CVode", rtol, *s.fmpy_me("CVode", rtol=rtol))
        for div in ([1, 4] if args.quick else EULER_DIV):
            add("fmpy ME Euler", sc["h"] / div, *s.fmpy_me("Euler", step=sc["h"] / div))
        for m in SCIPY:
            for rtol in me_rtols:
                add(f"scipy {m}", rtol, *s.scipy_me(m, rtol))
        front = pareto(pts)
        dominated = {}
        for i, p in enumerate(pts):
            if p["method"].startswith("kanefmu") and i not in front:
                by = sorted({q["method"] for q in pts if q["cpu_s"] <= p["cpu_s"] and
                             q["err"] <= p["err"] and not q["method"].startswith("kanefmu")})
                dominated[f"{p['method']} rtol {p['knob']:.0e}"] = by
        res["scenes"][name] = {"setup": {k: v for k, v in sc.items()}, "n_steps": s.n,
                               "outputs": s.outs, "reference_N_vs_N2": floor, "points": pts,
                               "failed": failed, "front": [pts[i] for i in front],
                               "cs_points_beaten_by_other_methods": {
                                   k: v for k, v in dominated.items() if v}}
        print(f"  Pareto front: " + ", ".join(f"{pts[i]['method']} {pts[i]['knob']:.0e}"
                                              for i in sorted(front,
                                                              key=lambda i: pts[i]["cpu_s"])))
        for k, v in dominated.items():
            if v:
                print(f"  {k} beaten by {', '.join(v)}")
        png = (tmp if args.quick else RESULTS) / f"cosim_pareto_{name}.png"
        plot(name, pts, front, floor, git, png)
        print(f"  wrote {png}", flush=True)
    res["load_after"] = os.getloadavg()
    res["wall_s"] = time.time() - w_start
    out = RESULTS / "cosim_speed.json"
    if not args.quick:
        out.write_text(json.dumps(res, indent=1) + "\n")
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
