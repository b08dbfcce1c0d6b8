#!/usr/bin/env python3
"""Simulate an FMU with fmpy and plot its outputs against time into a PNG, grouped by kind.

    .venv/bin/python scripts/simulate_plot.py out/satellite.fmu -o out/satellite.png \
        --input "Tclock=where(t < 2, 10, where(t < 4, -10, 0))" \
        --group "attitude=phi,theta,psi" --group "rates=wx,wy,wz"

Start/stop time and step size default to the FMU's DefaultExperiment. An --input gives an input
as a numpy expression of the time t (functions of numpy by name: where, sin, cos, ...); the inputs
that drive the run are drawn in the first panel. Each --group "TITLE=a,b,..." is one panel of the
outputs named; outputs in no group are grouped by unit. The title stays clear of the axes.
"""

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed

import matplotlib.pyplot as plt  # noqa: E402
import fmpy  # noqa: E402


def outputs_of(model_description):
    return [v for v in model_description.modelVariables if v.causality == "output"]


def unit_of(var):
    if var is None:
        return None
    return getattr(var, "unit", None) or getattr(getattr(var, "declaredType", None), "unit", None)


def by_name(md, name):
    return next((v for v in md.modelVariables if v.name == name), None)


def group_outputs(ap, outputs, specs):
    """[(title, [(name, None, unit)], None)]: the --group panels in order, then one per unit."""
    known = {v.name: v for v in outputs}
    panels, used = [], set()
    for spec in specs:
        title, _, names = spec.partition("=")
        names = [n.strip() for n in names.split(",") if n.strip()]
        if not title.strip() or not names:
            ap.error(f"--group {spec!r}: write TITLE=NAME,NAME,...")
        missing = [n for n in names if n not in known]
        if missing:
            ap.error(f"--group {spec!r}: no output {missing[0]!r} (outputs: {sorted(known)})")
        panels.append((title.strip(), [(n, None, unit_of(known[n])) for n in names], None))
        used.update(names)
    rest = {}
    for v in outputs:
        if v.name not in used:
            rest.setdefault(unit_of(v) or "", []).append(v)
    for unit, vs in rest.items():
        panels.append((unit or "outputs", [(v.name, None, unit_of(v)) for v in vs], None))
    return panels


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("fmu", type=Path, help="the .fmu to simulate")
    ap.add_argument("-o", "--output", type=Path, help="PNG to write (default: FMU name .png)")
    ap.add_argument("--fmi-type", choices=["CoSimulation", "ModelExchange"],
                    help="interface to use (default: fmpy's choice)")
    ap.add_argument("--start-time", type=float)
    ap.add_argument("--stop-time", type=float)
    ap.add_argument("--step-size", type=float, help="output interval")
    ap.add_argument("--input", action="append", default=[], metavar="NAME=EXPR",
                    help="an input as a numpy expression of t (repeatable)")
    ap.add_argument("--group", action="append", default=[], metavar="TITLE=NAME,...",
                    help="one panel of these outputs (repeatable; the rest grouped by unit)")
    args = ap.parse_args(argv)

    if not args.fmu.is_file():
        ap.error(f"{args.fmu}: no such file")
    png = args.output or args.fmu.with_suffix(".png")

    md = fmpy.read_model_description(str(args.fmu))
    outputs = outputs_of(md)
    if not outputs:
        print(f"simulate_plot: {args.fmu} declares no outputs, nothing to plot", file=sys.stderr)
        return 1
    names = [v.name for v in outputs]

    signals = None
    if args.input:
        import numpy as np

        exp = md.defaultExperiment
        t0 = args.start_time if args.start_time is not None else float(getattr(exp, "startTime", 0) or 0)
        t1 = args.stop_time if args.stop_time is not None else float(getattr(exp, "stopTime", 1) or 1)
        dt = args.step_size or float(getattr(exp, "stepSize", 0) or 0) or (t1 - t0) / 1000
        t = np.arange(t0, t1 + dt / 2, dt)
        inputs = {v.name for v in md.modelVariables if v.causality == "input"}
        cols = []
        for spec in args.input:
            name, _, expr = spec.partition("=")
            name = name.strip()
            if name not in inputs:
                ap.error(f"--input {spec!r}: {args.fmu} has no input {name!r} (inputs: {sorted(inputs)})")
            env = {k: getattr(np, k) for k in dir(np) if not k.startswith("_")}
            env["t"] = t
            cols.append((name, np.broadcast_to(np.asarray(eval(expr, {"__builtins__": {}}, env), float), t.shape)))
        signals = np.zeros(len(t), dtype=[("time", float)] + [(n, float) for n, _ in cols])
        signals["time"] = t
        for n, v in cols:
            signals[n] = v

    result = fmpy.simulate_fmu(
        str(args.fmu),
        input=signals,
        fmi_type=args.fmi_type,
        start_time=args.start_time,
        stop_time=args.stop_time,
        output_interval=args.step_size,
        output=names,
    )

    t = result["time"]
    panels = group_outputs(ap, outputs, args.group)
    if signals is not None:
        panels.insert(0, ("inputs", [(n, signals[n], unit_of(by_name(md, n)))
                                     for n in signals.dtype.names[1:]], signals["time"]))
    fig, axes = plt.subplots(len(panels), 1, sharex=True, squeeze=False,
                             figsize=(9, 1.2 + 2.0 * len(panels)))
    for ax, (title, curves, tt) in zip(axes[:, 0], panels):
        for name, values, unit in curves:
            ax.plot(tt if tt is not None else t, values if values is not None else result[name],
                    lw=1.2, label=f"{name} [{unit}]" if unit else name,
                    drawstyle="steps-post" if title == "inputs" else "default")
        units = sorted({u for _, _, u in curves if u})
        ax.set_ylabel(f"{title}\n[{', '.join(units)}]" if units else title, fontsize=9)
        ax.legend(fontsize=7, loc="upper right", ncol=min(len(curves), 3))
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"{md.modelName}: {len(outputs)} outputs, t = {t[0]:g} .. {t[-1]:g} s")
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.canvas.draw()
    # the title must not overlap the first panel (its tick labels and legend included)
    title_box = fig._suptitle.get_window_extent()
    top = max(a.get_tightbbox().y1 for a in axes[:, 0])
    clear = title_box.y0 >= top
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=120)
    plt.close(fig)
    print(f"simulate_plot: wrote {png} ({len(names)} outputs, t = {t[0]:g} .. {t[-1]:g} s; "
          f"panels: {'; '.join(p[0] for p in panels)}; title {'clear of' if clear else 'OVER'} the axes)")
    return 0 if clear else 1


if __name__ == "__main__":
    sys.exit(main())
