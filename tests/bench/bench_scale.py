#!/usr/bin/env python3
"""Scaling of kanefmu with the number of bodies: op counts, build time and ns per derivative of
the n-link chain (models/chain/chain.py), for both formulations of u' (src/mb).

    .venv/bin/python tests/bench/bench_scale.py [--kanefmu build/src/kanefmu]
        [--baseline-kanefmu PATH] [--ops-n 2,5,10,...] [--build-n 10,20,30,50,100]

1. Op counts (`kanefmu stats`, the tape's counts of q' and u') for every n of --ops-n: the
   formulation chosen, the counts of both (Kane's only up to 40 speeds, where the generator stops
   forming it), beside the articulated-body formula of Featherstone (224n-259 multiplies,
   205n-248 adds); the log-log slope of the chosen counts over n = 10..100.
2. `kanefmu build` of the chain for every n of --build-n, and of the spacecraft: wall clock and
   CPU (kanefmu and the compiler it runs), best of --repeat; with --baseline-kanefmu (a kanefmu
   built from an earlier commit) the same builds side by side, for n up to --baseline-max-n
   (the earlier code needed minutes at n = 20 and did not finish at 30).
3. ns per kf_derivatives call, timed from C (bench_scale_deriv.c, the recipe's -O2
   -fno-math-errno) for every n of --build-n.

Targets (issue 8): ops at n = 30 at most the formula's (mul+div+fun <= 6461, adds <= 5902);
slope <= 1.1; 50-link build under 20 s wall, 100-link under 60 s; the spacecraft's build no
slower than the baseline. The machine is shared: the load average is printed before and after
and CPU times beside wall times.

Writes tests/bench/results/scale.json and scale.png (log-log: ops, build time, ns per
derivative against n), naming the commit.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_common import git_state, print_git_state  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
RESULTS = os.path.join(HERE, "results")
CHAIN_PY = os.path.join(ROOT, "models", "chain", "chain.py")
SATELLITE = os.path.join(ROOT, "models", "satellite", "satellite.xml")
TEMPLATES = os.path.join(ROOT, "templates")
DERIV_C = os.path.join(HERE, "bench_scale_deriv.c")

TARGET_BUILD_S = {50: 20.0, 100: 60.0}
TARGET_SLOPE = 1.1


def aba_formula(n):
    """Featherstone's articulated-body algorithm, revolute chain: (multiplies, adds)"""
    return 224 * n - 259, 205 * n - 248


def loadavg() -> str:
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def slope(xs, ys):
    lx = [math.log(x) for x in xs]
    ly = [math.log(y) for y in ys]
    mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
    return sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sum((a - mx) ** 2 for a in lx)


def chain_file(tmp, n):
    path = os.path.join(tmp, f"chain{n}.xml")
    if not os.path.exists(path):
        subprocess.run([sys.executable, CHAIN_PY, str(n), "-o", path], check=True)
    return path


def stats(kanefmu, path):
    r = subprocess.run([kanefmu, "stats", path], capture_output=True, text=True, check=True)
    return json.loads(r.stdout)


def timed(cmd, **kw):
    """(wall s, CPU s of the child and its children, completed process)"""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, **kw)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, p


def build_time(kanefmu, path, out, repeat):
    best = None
    for _ in range(repeat):
        wall, cpu, p = timed([kanefmu, "build", path, "-o", out])
        if p.returncode != 0:
            raise RuntimeError(f"{kanefmu} build {path} failed:\n{p.stderr}")
        if best is None or wall < best[0]:
            best = (wall, cpu)
    return {"wall_s": round(best[0], 2), "cpu_s": round(best[1], 2)}


def ns_per_derivative(kanefmu, path, tmp, tag):
    d = os.path.join(tmp, f"eqs_{tag}")
    subprocess.run([kanefmu, "eqs", path, "-o", d], capture_output=True, check=True)
    exe = os.path.join(d, "bench")
    subprocess.run(["cc", "-std=c11", "-O2", "-fno-math-errno", "-I", TEMPLATES,
                    os.path.join(d, "model.c"), DERIV_C, "-lm", "-o", exe], check=True)
    # about 0.2 s per round
    probe = json.loads(subprocess.run([exe, "200"], capture_output=True, text=True,
                                      check=True).stdout)["ns_per_derivative"]
    calls = max(200, int(2e8 / max(probe, 1.0)))
    return json.loads(subprocess.run([exe, str(calls)], capture_output=True, text=True,
                                     check=True).stdout)["ns_per_derivative"]


def fmt_table(head, rows):
    w = [max([len(str(h))] + [len(str(r[i])) for r in rows]) for i, h in enumerate(head)]
    line = lambda r: "  ".join(str(v).rjust(w[i]) for i, v in enumerate(r))  # noqa: E731
    return "\n".join([line(head), line(["-" * x for x in w])] + [line(r) for r in rows])


def plot(ops_rows, build_rows, fit, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    a = axes[0]
    n = [r["n"] for r in ops_rows]
    a.loglog(n, [r["recursive"]["adds"] + r["recursive"]["mdf"] for r in ops_rows], "o-", ms=3,
             label=f"recursive (ABA), adds + mul/div/fun (slope {fit:.2f})")
    kn = [r for r in ops_rows if r["kane"]]
    a.loglog([r["n"] for r in kn], [r["kane"]["adds"] + r["kane"]["mdf"] for r in kn], "s-", ms=3,
             label="Kane mass matrix + LDL^T")
    fn = [x for x in n if x >= 2]
    a.loglog(fn, [sum(aba_formula(x)) for x in fn], "k--", lw=1,
             label="ABA formula 429n-507 (mul + add)")
    a.set_xlabel("links n")
    a.set_ylabel("operations of q', u'")
    a.set_title("chain: operations")
    a.grid(True, which="both", alpha=0.3)
    a.legend(fontsize=8)
    b = axes[1]
    bn = [r["n"] for r in build_rows]
    b.loglog(bn, [r["build"]["wall_s"] for r in build_rows], "o-", ms=3, label="build, wall")
    b.loglog(bn, [r["build"]["cpu_s"] for r in build_rows], "s-", ms=3, label="build, CPU")
    base = [r for r in build_rows if r.get("baseline_build")]
    if base:
        b.loglog([r["n"] for r in base], [r["baseline_build"]["cpu_s"] for r in base], "^:", ms=4,
                 label="baseline commit, CPU")
    for k, v in TARGET_BUILD_S.items():
        b.plot([k], [v], "rv", ms=7)
    b.plot([], [], "rv", label="targets (wall)")
    b.set_xlabel("links n")
    b.set_ylabel("s")
    b.set_title("chain: kanefmu build")
    b.grid(True, which="both", alpha=0.3)
    b.legend(fontsize=8)
    c = axes[2]
    c.loglog(bn, [r["ns_per_derivative"] for r in build_rows], "o-", ms=3, label="kanefmu")
    c.set_xlabel("links n")
    c.set_ylabel("ns per kf_derivatives")
    c.set_title("chain: time per derivative")
    c.grid(True, which="both", alpha=0.3)
    c.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kanefmu", default=os.environ.get(
        "KANEFMU", os.path.join(ROOT, "build", "src", "kanefmu")))
    ap.add_argument("--baseline-kanefmu", help="a kanefmu of an earlier commit, side by side")
    ap.add_argument("--baseline-max-n", type=int, default=10)
    ap.add_argument("--ops-n", default="2,5,10,20,30,40,50,60,70,80,90,100")
    ap.add_argument("--build-n", default="10,20,30,50,100")
    ap.add_argument("--repeat", type=int, default=1)
    a = ap.parse_args(argv)
    g = git_state(a.kanefmu)
    print_git_state(g)
    load0 = loadavg()
    print(f"load average {load0}", flush=True)
    ops_n = [int(v) for v in a.ops_n.split(",")]
    build_n = [int(v) for v in a.build_n.split(",") if v]
    out = {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
           "git": g, "machine": platform.machine(), "cpus": os.cpu_count(), "load_before": load0}
    with tempfile.TemporaryDirectory(prefix="kf-bench-scale-") as tmp:
        ops_rows, table = [], []
        for n in ops_n:
            s = stats(a.kanefmu, chain_file(tmp, n))
            row = {"n": n, "formulation": s["formulation"],
                   "adds": s["adds"], "mdf": s["muls_divs_funs"],
                   "generation_ms": s["generation_ms"]}
            for f in ("kane", "recursive"):
                row[f] = s[f] and {"adds": s[f]["adds"], "mdf": s[f]["muls_divs_funs"]}
            mul, add = aba_formula(n)
            row["aba_formula"] = {"muls": mul, "adds": add}
            ops_rows.append(row)
            k = row["kane"]
            table.append([n, row["formulation"], row["adds"], row["mdf"],
                          f"{k['adds']}/{k['mdf']}" if k else "not formed",
                          f"{row['recursive']['adds']}/{row['recursive']['mdf']}",
                          f"{add}/{mul}", f"{row['generation_ms']:.0f}"])
            print(f"ops n={n}: {row['formulation']} {row['adds']} adds, {row['mdf']} mdf",
                  flush=True)
        fit_rows = [r for r in ops_rows if 10 <= r["n"] <= 100]
        fit = slope([r["n"] for r in fit_rows], [r["adds"] + r["mdf"] for r in fit_rows])
        fit_adds = slope([r["n"] for r in fit_rows], [r["adds"] for r in fit_rows])
        fit_mdf = slope([r["n"] for r in fit_rows], [r["mdf"] for r in fit_rows])
        out["ops"] = {"rows": ops_rows,
                      "loglog_slope": {"range": [fit_rows[0]["n"], fit_rows[-1]["n"]],
                                       "total": round(fit, 3), "adds": round(fit_adds, 3),
                                       "mdf": round(fit_mdf, 3)}}
        text = [f"Chain op counts (kanefmu stats: q' and u'); ABA formula adds/muls "
                f"205n-248 / 224n-259",
                fmt_table(["n", "chosen", "adds", "mul+div+fun", "kane adds/mdf",
                           "recursive adds/mdf", "ABA formula adds/muls", "gen ms"], table),
                f"log-log slope over n = {fit_rows[0]['n']}..{fit_rows[-1]['n']}: total {fit:.3f}, "
                f"adds {fit_adds:.3f}, mul+div+fun {fit_mdf:.3f} (target <= {TARGET_SLOPE})"]
        r30 = next((r for r in ops_rows if r["n"] == 30), None)
        if r30:
            ok = r30["mdf"] <= r30["aba_formula"]["muls"] and r30["adds"] <= r30["aba_formula"]["adds"]
            text.append(f"n = 30: {r30['adds']} adds (formula {r30['aba_formula']['adds']}), "
                        f"{r30['mdf']} mul+div+fun (formula {r30['aba_formula']['muls']} muls): "
                        f"{'met' if ok else 'MISSED'}")
        print("\n".join(text), flush=True)

        build_rows, btable = [], []
        for n in build_n:
            path = chain_file(tmp, n)
            row = {"n": n, "build": build_time(a.kanefmu, path, os.path.join(tmp, "c.fmu"),
                                               a.repeat),
                   "ns_per_derivative": ns_per_derivative(a.kanefmu, path, tmp, f"c{n}"),
                   "load": loadavg()}
            if a.baseline_kanefmu and n <= a.baseline_max_n:
                row["baseline_build"] = build_time(a.baseline_kanefmu, path,
                                                   os.path.join(tmp, "b.fmu"), a.repeat)
                row["baseline_ns_per_derivative"] = ns_per_derivative(a.baseline_kanefmu, path,
                                                                      tmp, f"b{n}")
            t = TARGET_BUILD_S.get(n)
            verdict = "" if t is None else ("met" if row["build"]["wall_s"] < t else "MISSED")
            bb = row.get("baseline_build")
            btable.append([n, row["build"]["wall_s"], row["build"]["cpu_s"],
                           f"{bb['wall_s']}/{bb['cpu_s']}" if bb else "-",
                           f"{row['ns_per_derivative']:.0f}",
                           f"{row['baseline_ns_per_derivative']:.0f}" if bb else "-",
                           f"< {t:g} s {verdict}" if t else "", row["load"]])
            build_rows.append(row)
            print(f"build n={n}: {row['build']}, {row['ns_per_derivative']:.0f} ns "
                  f"(load {row['load']})", flush=True)
        sat = {"build": build_time(a.kanefmu, SATELLITE, os.path.join(tmp, "s.fmu"),
                                   max(3, a.repeat))}
        if a.baseline_kanefmu:
            sat["baseline_build"] = build_time(a.baseline_kanefmu, SATELLITE,
                                               os.path.join(tmp, "sb.fmu"), max(3, a.repeat))
        out["build"] = {"rows": build_rows, "satellite": sat, "targets_wall_s": TARGET_BUILD_S}
        text = ["", "kanefmu build (best of %d) and ns per kf_derivatives (C, -O2)" % a.repeat,
                fmt_table(["n", "wall s", "CPU s", "baseline wall/CPU s", "ns/deriv",
                           "baseline ns", "target", "load"], btable),
                f"satellite: {sat['build']}"
                + (f", baseline {sat['baseline_build']}" if "baseline_build" in sat else "")]
        print("\n".join(text), flush=True)
    out["load_after"] = loadavg()
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "scale.json"), "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    plot(ops_rows, build_rows, fit, os.path.join(RESULTS, "scale.png"))
    print(f"load average after {out['load_after']}")
    print(f"wrote {os.path.relpath(RESULTS, ROOT)}/scale.json and scale.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
