#!/usr/bin/env python3
"""The Python side of `kanefmu chart` and `kanefmu simplify`.

kanefmu (src/cli/main.c) runs this file, which it finds beside itself in
<prefix>/share/kanefmu/tools (the build tree has the same layout), as

    $KANEFMU_PYTHON kftool.py chart|simplify MODEL [options]

with KANEFMU_EXE naming the kanefmu that called it. It needs numpy, scipy, fmpy and matplotlib.

chart: builds the FMU of the model (and of each --variant), runs the scene (the model's
experiment, or inputs given as expressions of time with --input) in Co-Simulation with BDF and
Adams over a tolerance sweep, timed from C (chart_master.c, compiled here against the FMI
headers the FMU ships), measures the error of every output against a reference integrated
independently of CVODE (scipy's DOP853 on the Model Exchange derivatives, inputs held over each
communication step, checked against a second reference at 100x the tolerance), and writes a
work-precision chart (PNG) and its points (CSV), and prints the solver and tolerance that reach a
target error at the least CPU time.

simplify: runs the scene, finds the coordinates and speeds whose amplitude stays small, writes the
model with those declared <small>, and reports the operation counts of both (kanefmu stats) and
the error of the small-variable model against the full one.
"""

import argparse
import ast
import csv
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
PROG = "kanefmu"


class ToolError(Exception):
    pass


def need_python_packages():
    try:
        import numpy  # noqa: F401
        import scipy  # noqa: F401
        import fmpy  # noqa: F401
    except ImportError as e:
        raise ToolError(f"this command needs Python with numpy, scipy, fmpy and matplotlib "
                        f"({e}); set KANEFMU_PYTHON to such an interpreter")


# ---- scenes: inputs as expressions of time ------------------------------------------------

FUNCTIONS = {"sin", "cos", "tan", "exp", "log", "sqrt", "abs", "sign", "floor", "where",
             "minimum", "maximum", "arctan", "tanh"}
CONSTANTS = {"pi": math.pi, "e": math.e}
_ALLOWED_NODES = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Compare, ast.Call, ast.Name,
                  ast.Load, ast.Constant, ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.Mod,
                  ast.USub, ast.UAdd, ast.Lt, ast.LtE, ast.Gt, ast.GtE, ast.Eq, ast.NotEq,
                  ast.BitAnd, ast.BitOr, ast.Invert)


def time_expression(text, where):
    """a function of the time array from an expression such as '0.5*(t < 5) - 0.5*(t >= 5)' or
    '2*sin(pi*t)'; only t, numbers, pi, e, arithmetic, comparisons, & | ~ and FUNCTIONS"""
    import numpy as np
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as e:
        raise ToolError(f"{where}: cannot read '{text}': {e.msg} at column {e.offset}")
    for node in ast.walk(tree):
        if not isinstance(node, _ALLOWED_NODES):
            raise ToolError(f"{where}: '{text}': {type(node).__name__} is not allowed in a scene "
                            f"expression (write where(c, a, b) for a choice)")
        if isinstance(node, ast.Name) and node.id != "t" and node.id not in CONSTANTS \
                and node.id not in FUNCTIONS:
            raise ToolError(f"{where}: '{text}': unknown name '{node.id}' (the time is t; "
                            f"functions: {', '.join(sorted(FUNCTIONS))})")
        if isinstance(node, ast.Call) and not (isinstance(node.func, ast.Name)
                                               and node.func.id in FUNCTIONS):
            raise ToolError(f"{where}: '{text}': only {', '.join(sorted(FUNCTIONS))} may be called")
        if isinstance(node, ast.Constant) and not isinstance(node.value, (int, float)):
            raise ToolError(f"{where}: '{text}': only numbers are allowed as constants")
    code = compile(tree, where, "eval")
    env = {"__builtins__": {}, **CONSTANTS, **{f: getattr(np, f) for f in FUNCTIONS}}

    def f(t):
        with np.errstate(all="ignore"):
            v = eval(code, env, {"t": t})  # noqa: S307 -- the tree was checked above
        v = np.broadcast_to(np.asarray(v, dtype=float), t.shape).copy()
        if not np.all(np.isfinite(v)):
            k = int(np.argmin(np.isfinite(v)))
            raise ToolError(f"{where}: '{text}' is not finite at t = {t[k]:g}")
        return v
    return f


class Scene:
    """start time, communication step, number of steps, the inputs of every step (held over the
    step) and parameters changed from their start values"""

    def __init__(self, t0, h, n, inputs, params, text):
        self.t0, self.h, self.n = t0, h, n
        self.inputs = inputs  # name -> function of the time array
        self.params = params  # name -> value
        self.text = text

    def times(self):
        import numpy as np
        return self.t0 + self.h * np.arange(self.n + 1)

    def input_table(self, fmu):
        """n rows: the value of every input of fmu over step k (its start value if not given)"""
        import numpy as np
        tk = self.times()[:-1]
        cols = [self.inputs[name](tk) if name in self.inputs else np.full(self.n, start)
                for name, start in zip(fmu.input_names, fmu.input_starts)]
        return np.column_stack(cols) if cols else np.zeros((self.n, 0))


def scene_from_args(args, md):
    exp = md.defaultExperiment

    def given(attr):
        v = getattr(exp, attr, None) if exp else None
        return float(v) if v not in (None, "") else None
    t0 = args.start if args.start is not None else (given("startTime") or 0.0)
    stop = args.stop if args.stop is not None else given("stopTime")
    if stop is None:
        raise ToolError("the model has no <experiment stop=...>: give --stop")
    h = args.step if args.step is not None else (given("stepSize") or (stop - t0) / 500)
    if not (stop > t0) or not (h > 0):
        raise ToolError(f"the scene needs stop > start and step > 0 (start {t0}, stop {stop}, "
                        f"step {h})")
    n = int(round((stop - t0) / h))
    if abs(n * h - (stop - t0)) > 1e-9 * max(1.0, abs(stop)):
        raise ToolError(f"stop - start = {stop - t0:g} is not a whole number of steps of {h:g}")
    inputs, params, words = {}, {}, []
    known_in = set(v.name for v in md.modelVariables if v.causality == "input")
    known_par = set(v.name for v in md.modelVariables if v.causality == "parameter"
                    and v.type == "Real" and not v.name.startswith("solver."))
    for spec in args.input or []:
        name, eq, text = spec.partition("=")
        name = name.strip()
        if not eq or not name:
            raise ToolError(f"--input '{spec}': write NAME=EXPRESSION")
        if name not in known_in:
            raise ToolError(f"--input '{spec}': the model has no input '{name}' (inputs: "
                            f"{', '.join(sorted(known_in)) or 'none'})")
        inputs[name] = time_expression(text, f"--input {name}")
        words.append(f"{name} = {text.strip()}")
    for spec in args.param or []:
        name, eq, text = spec.partition("=")
        name = name.strip()
        if name not in known_par:
            raise ToolError(f"--param '{spec}': the model has no Real parameter '{name}'")
        try:
            params[name] = float(text)
        except ValueError:
            raise ToolError(f"--param '{spec}': '{text}' is not a number")
        words.append(f"{name} = {text.strip()}")
    text = f"t = {t0:g}..{t0 + n * h:g} s, step {h:g} s" + ("; " + ", ".join(words)
                                                           if words else "")
    return Scene(t0, h, n, inputs, params, text)


# ---- FMUs ---------------------------------------------------------------------------------

def kanefmu_exe():
    return os.environ.get("KANEFMU_EXE") or shutil.which("kanefmu") or "kanefmu"


def run_kanefmu(*args):
    r = subprocess.run([kanefmu_exe(), *map(str, args)], capture_output=True, text=True)
    if r.returncode != 0:
        sys.stderr.write(r.stderr)
        raise ToolError(f"kanefmu {args[0]} {args[1]} failed (exit {r.returncode})")
    return r.stdout


def stats(model):
    return json.loads(run_kanefmu("stats", model))


def fmu_opcounts(fmu):
    """the operation counts table of an FMU's documentation/index.html (src/emit/docs.c):
    function -> adds, muls_divs_funs"""
    page = (fmu.dir / "documentation" / "index.html").read_text()
    table = re.search(r'<table id="opcounts">(.*?)</table>', page, re.S)
    if not table:
        raise ToolError(f"{fmu.path}: no operation counts in its documentation")
    out = {}
    for row in re.findall(r"<tr>(.*?)</tr>", table.group(1)):
        cells = re.findall(r"<td>(.*?)</td>", row)
        if cells:
            out[cells[0]] = {"adds": int(cells[1]), "muls_divs_funs": int(cells[5])}
    return out


class Fmu:
    def __init__(self, model, work, tag):
        from fmpy import extract, read_model_description
        self.model = Path(model)
        self.tag = tag
        self.path = Path(work) / f"{tag}.fmu"
        t0 = time.perf_counter()
        run_kanefmu("build", model, "-o", self.path)
        self.build_s = time.perf_counter() - t0
        self.md = read_model_description(str(self.path))
        self.dir = Path(extract(str(self.path), str(Path(work) / f"{tag}_x")))
        ident = self.md.coSimulation.modelIdentifier
        self.so = self.dir / "binaries" / "linux64" / f"{ident}.so"
        self.vars = {v.name: v for v in self.md.modelVariables}
        ins = [v for v in self.md.modelVariables if v.causality == "input"]
        self.input_names = [v.name for v in ins]
        self.input_starts = [float(v.start) if v.start is not None else 0.0 for v in ins]
        self.output_names = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.nx = self.md.numberOfContinuousStates
        self.solver_vr = self.vars["solver.method"].valueReference

    def vr(self, name):
        return self.vars[name].valueReference


_master_cache = {}


def master_for(fmu, work):
    """chart_master.c compiled against the FMI headers in the FMU's sources/"""
    key = str(fmu.dir / "sources")
    if key not in _master_cache:
        exe = Path(work) / f"chart_master_{len(_master_cache)}"
        cc = os.environ.get("CC", "cc").split()
        r = subprocess.run([*cc, "-O2", "-std=c11", f"-I{fmu.dir / 'sources'}",
                            str(HERE / "chart_master.c"), "-o", str(exe), "-ldl", "-lm"],
                           capture_output=True, text=True)
        if r.returncode != 0:
            raise ToolError(f"cannot compile the C master:\n{r.stderr}")
        _master_cache[key] = exe
    return _master_cache[key]


def run_cs(fmu, scene, method, rtol, outputs, work, repeat=20, min_cpu=0.05):
    """one CS run timed in C: (cpu_s, wall_s, runs, y[n+1, len(outputs)]) or (None, t_fail, ..)"""
    import numpy as np
    master = master_for(fmu, work)
    table = np.ascontiguousarray(scene.input_table(fmu), dtype=float)
    fin = Path(work) / f"{fmu.tag}_in.bin"
    fout = Path(work) / f"{fmu.tag}_out.bin"
    table.tofile(fin)
    pars = [x for name, val in scene.params.items() for x in (fmu.vr(name), repr(val))]
    cmd = [master, fmu.so, fmu.md.guid, fmu.dir.as_uri() + "/resources", fmu.solver_vr, method,
           repr(rtol), repr(scene.t0), repr(scene.h), scene.n, repeat, min_cpu, fin, fout,
           len(fmu.input_names), *[fmu.vr(n) for n in fmu.input_names],
           len(outputs), *[fmu.vr(o) for o in outputs], len(scene.params), *pars]
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if r.returncode != 0:
        raise ToolError(f"the C master failed (exit {r.returncode}):\n{r.stderr}")
    words = r.stdout.split()
    if words[0] == "failed":
        return None, float(words[1]), 0, None
    y = np.fromfile(fout, dtype=float).reshape(scene.n + 1, len(outputs))
    return float(words[1]), float(words[2]), int(words[3]), y


def reference(fmu, scene, outputs, rtol, xscale=None):
    """outputs at every communication point from scipy's DOP853 on the FMU's Model Exchange
    derivatives (CVODE plays no part), inputs held over each step, restarted where they change.
    The absolute tolerance of state i is rtol * xscale[i] (1 if None). Returns (y[n+1, ny],
    the largest |x_i| over the scene, derivative evaluations, CPU s)"""
    import ctypes
    import numpy as np
    from fmpy.fmi2 import FMU2Model
    from scipy.integrate import solve_ivp
    c0 = time.process_time()
    m = FMU2Model(guid=fmu.md.guid, unzipDirectory=str(fmu.dir),
                  modelIdentifier=fmu.md.modelExchange.modelIdentifier, instanceName="reference")
    m.instantiate()
    m.setupExperiment(startTime=scene.t0)
    if scene.params:
        m.setReal([fmu.vr(k) for k in scene.params], list(scene.params.values()))
    table = scene.input_table(fmu)
    vin = [fmu.vr(n) for n in fmu.input_names]
    if vin:
        m.setReal(vin, list(table[0]))
    m.enterInitializationMode()
    m.exitInitializationMode()
    while m.newDiscreteStates()[0]:  # newDiscreteStatesNeeded
        pass
    m.enterContinuousTimeMode()
    nx, comp = fmu.nx, m.component
    P = ctypes.POINTER(ctypes.c_double)
    set_time, set_x = m.dll.fmi2SetTime, m.dll.fmi2SetContinuousStates
    get_dx, get_x = m.dll.fmi2GetDerivatives, m.dll.fmi2GetContinuousStates
    x = np.zeros(nx)
    get_x(comp, x.ctypes.data_as(P), nx)
    dx = np.zeros(nx)
    dxp = dx.ctypes.data_as(P)
    nev = [0]

    def f(t, xs):
        xs = np.ascontiguousarray(xs, dtype=float)
        set_time(comp, t)
        set_x(comp, xs.ctypes.data_as(P), nx)
        get_dx(comp, dxp, nx)
        nev[0] += 1
        return dx.copy()

    vout = [fmu.vr(o) for o in outputs]

    def out_at(t, xs):
        xs = np.ascontiguousarray(xs, dtype=float)
        set_time(comp, t)
        set_x(comp, xs.ctypes.data_as(P), nx)
        return m.getReal(vout)

    tt = scene.times()
    y = np.zeros((scene.n + 1, len(outputs)))
    y[0] = out_at(tt[0], x)
    xmax = np.abs(x)
    atol = rtol * (np.ones(nx) if xscale is None else xscale)
    k0 = 0
    while k0 < scene.n:
        k1 = k0 + 1  # steps k0..k1-1 share their inputs: one smooth integration
        while k1 < scene.n and np.array_equal(table[k1], table[k0]):
            k1 += 1
        if vin:
            m.setReal(vin, list(table[k0]))
        sol = solve_ivp(f, (tt[k0], tt[k1]), x, method="DOP853", rtol=rtol, atol=atol,
                        t_eval=tt[k0 + 1:k1 + 1])
        if sol.status != 0:
            raise ToolError(f"the reference integration failed at t = {sol.t[-1]:g}: "
                            f"{sol.message}")
        for j in range(k1 - k0):
            y[k0 + 1 + j] = out_at(sol.t[j], sol.y[:, j])
        x = sol.y[:, -1].copy()
        xmax = np.maximum(xmax, np.abs(sol.y).max(axis=1))
        k0 = k1
    m.terminate()
    m.freeInstance()
    if not np.all(np.isfinite(y)):
        raise ToolError("the reference has non-finite outputs")
    return y, xmax, nev[0], time.process_time() - c0


def tight_reference(fmu, scene, outputs, rtol_check):
    """the reference at rtol_check / 100 and its check at rtol_check, both with absolute
    tolerances scaled by each state's size in a first, loose pass (a boom angle of 1e-6 rad needs
    an absolute tolerance far below the bus's). Returns (y, y_check, evaluations, CPU s)"""
    import numpy as np
    _, xmax, n0, c0 = reference(fmu, scene, outputs, max(rtol_check, 1e-8))
    xscale = np.maximum(xmax, 1e-6 * max(1.0, float(xmax.max())))
    y, _, n1, c1 = reference(fmu, scene, outputs, rtol_check / 100, xscale)
    ycheck, _, n2, c2 = reference(fmu, scene, outputs, rtol_check, xscale)
    return y, ycheck, n0 + n1 + n2, c0 + c1 + c2


def output_scales(yref, names):
    """amplitude (range over the scene) of each output; outputs that stay constant within 1e-10
    of their size are left out of the error (NaN scale)"""
    import numpy as np
    rng = yref.max(axis=0) - yref.min(axis=0)
    size = np.maximum(1.0, np.abs(yref).max(axis=0))
    return np.where(rng > 1e-10 * size, rng, np.nan)


def scaled_error(y, yref, scales):
    """per output: the largest deviation over the scene divided by the output's amplitude"""
    import numpy as np
    e = np.abs(y - yref).max(axis=0) / scales
    return e


# ---- chart -------------------------------------------------------------------------------

# solver.method of the runtime (templates/kf_runtime_info.h, KF_SOLVER_*)
METHODS = {"bdf": (0, "BDF"), "adams": (1, "Adams"), "auto": (2, "auto"), "erk": (3, "ERK"),
           "dirk": (4, "DIRK")}
CODES = {label: code for code, label in METHODS.values()}
STYLES = {"BDF": "o-", "Adams": "s--", "auto": "^-.", "ERK": "v:", "DIRK": "D:"}


def cmd_chart(args):
    need_python_packages()
    import numpy as np
    work = Path(tempfile.mkdtemp(prefix="kanefmu_chart_"))
    t_start = time.perf_counter()
    try:
        models = [(Path(args.model), "full")] + [(Path(v), Path(v).stem) for v in args.variant]
        fmus = []
        for i, (path, tag) in enumerate(models):
            if not path.is_file():
                raise ToolError(f"{path}: no such model file")
            fmus.append(Fmu(path, work, f"m{i}"))
        base = fmus[0]
        names = [f"{base.md.modelName}" if i == 0 else p.stem for i, (p, _) in enumerate(models)]
        scene = scene_from_args(args, base.md)
        outputs = base.output_names
        if not outputs:
            raise ToolError(f"{args.model}: the model has no outputs to chart")
        for f, nm in zip(fmus[1:], names[1:]):
            missing = [o for o in outputs if o not in f.output_names]
            if missing or f.input_names != base.input_names:
                raise ToolError(f"variant {nm} differs from the model in its outputs or inputs "
                                f"({', '.join(missing) or 'inputs'})")
        rtols = sorted((float(r) for r in args.rtols.split(",")), reverse=True)
        methods = [m.strip().lower() for m in args.methods.split(",")]
        for m in methods:
            if m not in METHODS:
                raise ToolError(f"--methods: unknown method '{m}' ({', '.join(METHODS)})")

        tight = args.ref_rtol / 100
        yref, ycheck, nev, ref_cpu = tight_reference(base, scene, outputs, args.ref_rtol)
        scales = output_scales(yref, outputs)
        if np.all(np.isnan(scales)):
            raise ToolError("every output stays constant in this scene: nothing to chart "
                            "(give inputs with --input, or a longer --stop)")
        ref_err = float(np.nanmax(scaled_error(ycheck, yref, scales)))
        if args.reference_csv:
            np.savetxt(args.reference_csv, np.column_stack([scene.times(), yref]), delimiter=",",
                       header=",".join(["time"] + outputs), comments="", fmt="%.17g")

        rows = []
        for f, nm in zip(fmus, names):
            for m in methods:
                code, label = METHODS[m]
                for rtol in rtols:
                    cpu, wall, runs, y = run_cs(f, scene, code, rtol, outputs, work,
                                                repeat=args.repeat, min_cpu=args.min_cpu)
                    row = {"kind": "cs", "model": nm, "method": label, "rtol": rtol}
                    if cpu is None:
                        row.update(status=f"failed at t={wall:g}", cpu_s="", wall_s="",
                                   runs=0, error="", worst_output="")
                    else:
                        e = scaled_error(y, yref, scales)
                        worst = int(np.nanargmax(e)) if np.any(np.isfinite(e)) else 0
                        err = float(np.nanmax(e)) if np.all(np.isfinite(y)) else float("inf")
                        row.update(status="ok", cpu_s=cpu, wall_s=wall, runs=runs, error=err,
                                   worst_output=outputs[worst])
                    rows.append(row)
        rows.append({"kind": "reference_check", "model": names[0], "method": "DOP853",
                     "rtol": args.ref_rtol, "status": f"against DOP853 at rtol {tight:g}",
                     "cpu_s": ref_cpu, "wall_s": "", "runs": nev, "error": ref_err,
                     "worst_output": ""})

        png = Path(args.png or f"{names[0]}_chart.png")
        out_csv = Path(args.csv or png.with_suffix(".csv"))
        write_csv(out_csv, rows, scene, outputs, scales)
        ok = [r for r in rows if r["kind"] == "cs" and r["status"] == "ok"]
        rec = recommend(ok, args.target_error)
        summary = summary_text(rec, ok, args.target_error, ref_err, scene, outputs, scales)
        plot(png, rows, names[0], scene, args.target_error, rec, ref_err)
        Path(args.summary or png.with_suffix(".txt")).write_text(summary + "\n")
        elapsed = time.perf_counter() - t_start
        print(summary)
        print(f"wrote {png}, {out_csv} and the summary ({elapsed:.1f} s)")
        best = min((r["error"] for r in ok), default=None)
        if best is not None and ref_err > 0.1 * best:
            print(f"warning: the reference's own error ({ref_err:.2g}) is above a tenth of the "
                  f"best run's ({best:.2g}): lower --ref-rtol", file=sys.stderr)
        return 0
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


def recommend(ok, target):
    fine = [r for r in ok if r["error"] <= target]
    return min(fine, key=lambda r: r["cpu_s"]) if fine else None


def describe(r):
    return (f"{r['method']} (solver.method = {CODES[r['method']]}), rtol {r['rtol']:g}, model {r['model']}: "
            f"error {r['error']:.2g}, {1e3 * r['cpu_s']:.3g} ms CPU per run")


def summary_text(rec, ok, target, ref_err, scene, outputs, scales):
    lines = [f"scene: {scene.text}",
             f"error: largest deviation of each output over the scene / its amplitude, worst "
             f"output; reference DOP853 (own error {ref_err:.2g})"]
    left = [o for o, s in zip(outputs, scales) if not math.isfinite(s)]
    if left:
        lines.append(f"constant in this scene, not scored: {', '.join(left)}")
    if rec:
        lines.append(f"recommended for error <= {target:g}: {describe(rec)}")
    elif ok:
        best = min(ok, key=lambda r: r["error"])
        lines.append(f"no run reached error {target:g}; the most accurate: {describe(best)}")
    else:
        lines.append("no run finished")
    return "\n".join(lines)


def write_csv(path, rows, scene, outputs, scales):
    fields = ["kind", "model", "method", "rtol", "status", "cpu_s", "wall_s", "runs", "error",
              "worst_output"]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in fields})


def plot(path, rows, model_name, scene, target, rec, ref_err):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 5.2), dpi=100)
    curves = {}
    for r in rows:
        if r["kind"] == "cs" and r["status"] == "ok" and r["error"] > 0:
            curves.setdefault((r["model"], r["method"]), []).append(r)
    for (model, method), pts in curves.items():
        pts.sort(key=lambda r: r["rtol"], reverse=True)
        x = [1e3 * r["cpu_s"] for r in pts]
        y = [r["error"] for r in pts]
        ax.loglog(x, y, STYLES[method], label=f"{model}, CS {method}")
        for r, xi, yi in zip(pts, x, y):
            ax.annotate(f"{math.log10(r['rtol']):.0f}", (xi, yi), textcoords="offset points",
                        xytext=(4, 3), fontsize=7)
    ax.axhline(target, color="grey", lw=0.8, ls=":", label=f"target {target:g}")
    if ref_err > 0:
        ax.axhline(ref_err, color="red", lw=0.8, ls="-.", label=f"reference's own error")
    if rec:
        ax.loglog([1e3 * rec["cpu_s"]], [rec["error"]], "k*", ms=14, mfc="none",
                  label="recommended")
    ax.set_xlabel("CPU time of one CS run [ms] (timed in C)")
    ax.set_ylabel("error / output amplitude (worst output)")
    ax.set_title(f"{model_name}: work against precision\n{scene.text}", fontsize=9)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    ax.text(0.99, 0.01, "labels: log10 rtol", transform=ax.transAxes, ha="right", va="bottom",
            fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


# ---- command line ------------------------------------------------------------------------

def scene_options(p):
    p.add_argument("--input", action="append", metavar="NAME=EXPR",
                   help="an input as an expression of time t, held over each step "
                        "(e.g. 'Tclock=0.5*(t<5) - 0.5*(t>=5)'); repeatable")
    p.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="a parameter changed from its start value; repeatable")
    p.add_argument("--start", type=float, help="start time (default: the model's experiment)")
    p.add_argument("--stop", type=float, help="stop time (default: the model's experiment)")
    p.add_argument("--step", type=float, help="communication step (default: the experiment's)")


def main(argv=None):
    global PROG
    ap = argparse.ArgumentParser(prog="kanefmu", description="work-precision charts and small-variable "
                                 "proposals for kanefmu models")
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("chart", help="error against CPU time of Co-Simulation runs")
    c.add_argument("model")
    scene_options(c)
    c.add_argument("--variant", action="append", default=[], metavar="MODEL",
                   help="a simplified variant of the model (e.g. its *_small.xml); repeatable")
    c.add_argument("--rtols", default="1e-3,1e-4,1e-5,1e-6,1e-7,1e-8,1e-9,1e-10",
                   help="relative tolerances of the sweep, comma-separated")
    c.add_argument("--methods", default="bdf,adams,auto",
                   help="solver.method values to chart, comma-separated: bdf, adams, auto (the "
                        "FMU's default), erk, dirk (default bdf,adams,auto)")
    c.add_argument("--target-error", type=float, default=1e-3,
                   help="error (relative to each output's amplitude) the recommendation must reach")
    c.add_argument("--ref-rtol", type=float, default=1e-11,
                   help="tolerance of the reference check; the reference itself uses 1/100 of it")
    c.add_argument("--png", help="chart file (default MODEL_chart.png)")
    c.add_argument("--csv", help="points file (default: the chart's name with .csv)")
    c.add_argument("--summary", help="write the printed summary here (default: the chart's name "
                   "with .txt; kanefmu build --chart=PNG shows it under the chart)")
    c.add_argument("--reference-csv", help="write the reference's outputs (time, outputs) here")
    c.add_argument("--repeat", type=int, default=20, help="at most this many timed runs per point")
    c.add_argument("--min-cpu", type=float, default=0.05,
                   help="repeat a point until its runs took this many CPU seconds")
    c.add_argument("--keep", action="store_true", help="keep the working directory")
    s = sub.add_parser("simplify", help="propose <small> variables for a scene")
    s.add_argument("model")
    scene_options(s)
    s.add_argument("--threshold", type=float, default=0.05,
                   help="largest |q| (rad) a small angle may reach, or |u| * duration with "
                        "--speeds (default 0.05)")
    s.add_argument("--speeds", action="store_true", help="also propose angular speeds")
    s.add_argument("--rtol", type=float, default=1e-10,
                   help="tolerance of the runs that measure the error (default 1e-10)")
    s.add_argument("--timing-rtol", type=float, default=1e-6,
                   help="tolerance of the timed runs (default 1e-6)")
    s.add_argument("-o", dest="out",
                   help="write the small-variable model here (default MODEL_simplified.xml)")
    s.add_argument("--json", help="also write the report as JSON here")
    s.add_argument("--lock-threshold", type=float, default=1e-3,
                   help="propose locking each joint coordinate that starts at 0 and stays within "
                        "this (rad or m; default 1e-3, 0: no locks)")
    s.add_argument("--lock", metavar="DOF[,DOF]", help="lock these coordinates instead")
    s.add_argument("--outputs", metavar="NAME[,NAME]",
                   help="keep only these outputs and show what the others cost")
    s.add_argument("--keep", action="store_true", help="keep the working directory")
    args = ap.parse_args(argv)
    PROG = f"kanefmu {args.cmd}"
    try:
        if args.cmd == "chart":
            return cmd_chart(args)
        sys.path.insert(0, str(HERE))
        from kf_simplify import cmd_simplify
        return cmd_simplify(args, sys.modules[__name__])
    except ToolError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
