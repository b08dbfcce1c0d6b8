#!/usr/bin/env python3
"""Co-Simulation of the spacecraft stepped from a C master (tests/bench/cs_master.c, as Simulink
or OMSimulator would step it), against the exact zero-order-hold solution and against fmpy's own
Model Exchange simulation of the same FMU, timed side by side in this one run.

    .venv/bin/python tests/bench/bench_cs_native.py [--build build] [--repeat 3] [--quick]

1. accuracy: the 20 s slew with an input that changes at every 1 ms step (sampled sine; bang-bang
   with a +-10 % random dither) and with the inputs held still, CS at rtol 1e-4 .. 1e-8 against
   the exact zero-order-hold solution of the same sampled inputs: classical RK4 on the FMU's
   Model Exchange interface (cs_master rk4:N, fmi2GetDerivatives alone), 10 substeps per step,
   checked against 5. solver.method 0 (CVODE BDF restarted at every new input: the runtime
   before ARKODE) beside 2 (automatic, the default: ARKODE's Runge-Kutta for steps with new
   inputs). Error: the largest |difference| over all states and outputs, and per output scaled
   by its largest magnitude.
2. cost of one step: 100 s of 1 ms steps, CPU us per fmi2DoStep (with the master's set and get),
   inputs held still against new every step, best of --repeat.
3. the 100 s slew (bangbang: two values; sine: a new value every 1 ms), CS at rtol 1e-6 against
   fmpy.simulate_fmu(ModelExchange, CVode, rtol 1e-6, output_interval 1 ms, the same samples),
   CPU time ratio and each one's error against the RK4 zero-order-hold reference (2 substeps).

Writes tests/bench/results/cs_native.json (with the commit it ran at).
"""

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_common import git_state, print_git_state  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
H = 1e-3
AMP = {"bangbang": (0.0025, 0.0015), "sine": (0.0032, 0.003), "dither": (0.0025, 0.0015),
       "const": (0.0025, 0.0015)}
RTOLS = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8]
SOLVERS = {"before (0: CVODE BDF restarted at every new input)": 0, "after (2: automatic)": 2}


def fmpy_signal(profile, t_end):
    a1, a2 = AMP[profile]
    dt = [("time", float), ("Tclock", float), ("Tcamera", float)]
    if profile == "bangbang":
        half = t_end / 2
        return np.array([(0.0, a1, a2), (half, a1, a2), (half, -a1, -a2), (t_end, -a1, -a2)], dt)
    n = int(round(t_end / H))
    t = np.arange(n + 1) * H
    s = np.sin(2 * np.pi * t / t_end)
    sig = np.zeros(n + 1, dtype=dt)
    sig["time"], sig["Tclock"], sig["Tcamera"] = t, a1 * s, a2 * s
    return sig


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.environ.get("KANEFMU_BUILD_DIR", "build"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="accuracy part only at 1e-4, 1e-6, 1e-8")
    args = ap.parse_args(argv)
    import fmpy
    from fmpy import extract, read_model_description

    build = (ROOT / args.build).resolve()
    kanefmu = build / "src" / "kanefmu"
    git = git_state(str(kanefmu))
    print_git_state(git)
    tmp = Path(tempfile.mkdtemp(prefix="kf_csnative_"))
    fmu = tmp / "satellite.fmu"
    subprocess.run([str(kanefmu), "build", str(ROOT / "models/satellite/satellite.xml"), "-o",
                    str(fmu)], check=True, capture_output=True)
    md = read_model_description(str(fmu))
    d = extract(str(fmu), str(tmp / "x"))
    so = Path(d) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    states = [v.name for v in md.modelVariables if v.valueReference < len(md.derivatives)]
    rec = states + outs
    master = tmp / "cs_master"
    subprocess.run(["cc", "-O2", "-std=c11", f"-I{ROOT}/tests/runtime", f"-I{ROOT}/tests/unit",
                    f"-I{ROOT}/fmi_headers", str(ROOT / "tests/bench/cs_master.c"), "-o",
                    str(master), "-ldl", "-lm"], check=True)

    def run(mode, profile, t_end, solver=None, names=rec):
        a1, a2 = AMP[profile]
        out = tmp / "out.bin"
        cmd = [str(master)] + (["-s", str(solver)] if solver is not None else []) + \
              [str(so), md.guid, mode, repr(t_end), repr(H), profile, repr(a1), repr(a2),
               str(vr["Tclock"]), str(vr["Tcamera"]), str(out)] + [str(vr[o]) for o in names]
        r = subprocess.run(cmd, check=True, capture_output=True, text=True)
        cpu, wall = map(float, r.stdout.split())
        return cpu, wall, np.fromfile(out, dtype=float).reshape(-1, len(names))

    def errors(y, ref):
        scale = np.maximum(np.abs(ref).max(axis=0), 1e-300)
        d = np.abs(y - ref).max(axis=0)
        return float(d.max()), float((d / scale).max()), rec[int(np.argmax(d / scale))]

    res = {"git": git, "setup": {"h": H, "amplitudes": AMP, "repeat": args.repeat,
                                 "load_before": os.getloadavg()}}
    print(f"load {os.getloadavg()}", flush=True)

    # 1. accuracy against the exact zero-order-hold solution
    t_acc = 20.0
    rtols = [1e-4, 1e-6, 1e-8] if args.quick else RTOLS
    acc = {}
    for profile in ("sine", "dither", "const"):
        _, _, ref = run("rk4:10", profile, t_acc)
        _, _, ref5 = run("rk4:5", profile, t_acc)
        acc[profile] = {"rk4_10_vs_5": float(np.abs(ref - ref5).max()), "runs": {}}
        for label, solver in SOLVERS.items():
            rows = {}
            for rtol in rtols:
                cpu, _, y = run(repr(rtol), profile, t_acc, solver)
                e_abs, e_rel, worst = errors(y, ref)
                rows[repr(rtol)] = {"max_abs_err": e_abs, "max_rel_err": e_rel, "worst": worst,
                                    "cpu_s": cpu, "us_per_step": cpu / (t_acc / H) * 1e6}
            acc[profile]["runs"][label] = rows
    res["accuracy_20s"] = acc
    print("\n1. 20 s slew, 1 ms steps: largest |CS - exact ZOH| over states and outputs "
          f"(RK4 10 vs 5 substeps: {acc['sine']['rk4_10_vs_5']:.1e})")
    print("| rtol | " + " | ".join(f"{p} {lab.split()[0]}" for p in acc for lab in SOLVERS) + " |")
    print("|---:|" + "---:|" * (len(acc) * len(SOLVERS)))
    for rtol in rtols:
        cells = [f"{acc[p]['runs'][lab][repr(rtol)]['max_abs_err']:.2e}" for p in acc
                 for lab in SOLVERS]
        print(f"| {rtol:.0e} | " + " | ".join(cells) + " |")

    # 2. cost of one step, 100 s
    t_cost = 100.0
    cost = {}
    for label, solver in SOLVERS.items():
        cost[label] = {}
        for profile in ("const", "bangbang", "sine", "dither"):
            best = min(run("1e-06", profile, t_cost, solver, names=outs)[0]
                       for _ in range(args.repeat))
            cost[label][profile] = best / (t_cost / H) * 1e6
    res["us_per_step_100s_rtol1e-6"] = cost
    print("\n2. CPU us per step (set 2 inputs, fmi2DoStep, get 12 outputs), 100 s, rtol 1e-6")
    print("| solver | held (const) | bangbang | sine | dither | sine / held |")
    print("|---|---:|---:|---:|---:|---:|")
    for label, c in cost.items():
        print(f"| {label} | {c['const']:.2f} | {c['bangbang']:.2f} | {c['sine']:.2f} | "
              f"{c['dither']:.2f} | {c['sine'] / c['const']:.1f} |")

    # 3. the 100 s slew against fmpy's Model Exchange run
    slew = {}
    for profile in ("bangbang", "sine"):
        _, _, ref = run("rk4:2", profile, t_cost, names=outs)
        cs_runs = [run("1e-06", profile, t_cost, names=outs) for _ in range(args.repeat)]
        cs_cpu = min(r[0] for r in cs_runs)
        y_cs = cs_runs[0][2]
        mes = []
        for _ in range(args.repeat):
            c0, w0 = time.process_time(), time.perf_counter()
            r = fmpy.simulate_fmu(str(fmu), fmi_type="ModelExchange", solver="CVode",
                                  relative_tolerance=1e-6, stop_time=t_cost, output_interval=H,
                                  input=fmpy_signal(profile, t_cost), output=outs,
                                  set_stop_time=False)
            mes.append((time.process_time() - c0, time.perf_counter() - w0, r))
        me_cpu = min(m[0] for m in mes)
        r = mes[0][2]
        t_cs = np.arange(y_cs.shape[0]) * H
        y_me = np.column_stack([np.interp(t_cs, r["time"], r[o]) for o in outs])
        scale = np.maximum(np.abs(ref).max(axis=0), 1e-300)
        e_cs = float((np.abs(y_cs - ref).max(axis=0) / scale).max())
        e_me = float((np.abs(y_me - ref).max(axis=0) / scale).max())
        slew[profile] = {"cs_cpu_s": cs_cpu, "me_cpu_s": me_cpu, "ratio_cpu": me_cpu / cs_cpu,
                         "cs_max_rel_err_vs_zoh": e_cs, "me_max_rel_err_vs_zoh": e_me,
                         "relative_to": "largest |output| of the RK4 reference, per output"}
    res["slew_100s_vs_fmpy_me"] = slew
    print("\n3. 100 s slew, rtol 1e-6: CS (C master) vs fmpy ME (CVode), CPU s, error against "
          "the exact ZOH solution (largest over outputs, relative to each output's amplitude)")
    print("| profile | CS s | ME s | ME / CS | CS err | ME err |")
    print("|---|---:|---:|---:|---:|---:|")
    for p, s in slew.items():
        print(f"| {p} | {s['cs_cpu_s']:.3f} | {s['me_cpu_s']:.3f} | {s['ratio_cpu']:.1f} | "
              f"{s['cs_max_rel_err_vs_zoh']:.1e} | {s['me_max_rel_err_vs_zoh']:.1e} |")
    res["setup"]["load_after"] = os.getloadavg()
    out = ROOT / "tests/bench/results/cs_native.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
