#!/usr/bin/env python3
"""Animate a mechanism from a simulation: one self-contained HTML page (nothing loaded from the
network) showing each body's frame and the segments joining joints and mass centers, with a time
slider and a play button.

    build/src/kanefmu build models/satellite/satellite.xml -o out/satellite_view.fmu --pose-outputs
    .venv/bin/python scripts/view.py out/satellite_view.fmu -o out/satellite.html --stop-time 30 \\
        --input "Tclock=where(t < 5, 0.2, where(t < 10, -0.2, 0))"

The FMU must have been built with `kanefmu build ... --pose-outputs` (every body's origin, mass
center and axes as outputs). Inputs are given as in scripts/simulate_plot.py. Open the page in a
browser; drag to turn the view; `#frame=K` in the address opens it at frame K.
"""

import argparse
import json
import re
import sys
from pathlib import Path

import fmpy
import numpy as np

PAGE = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; font: 13px sans-serif; background: #fff; }}
#bar {{ position: absolute; left: 8px; right: 8px; bottom: 6px; display: flex; gap: 8px; align-items: center; }}
#slider {{ flex: 1; }}
#title {{ position: absolute; left: 8px; top: 6px; }}
</style></head>
<body>
<canvas id="c"></canvas>
<div id="title">{title}</div>
<div id="bar"><button id="play">play</button><input id="slider" type="range" min="0" value="0">
<span id="time"></span></div>
<script>
const D = {data};
const cv = document.getElementById("c"), g = cv.getContext("2d");
const slider = document.getElementById("slider"), label = document.getElementById("time");
slider.max = D.t.length - 1;
let az = 0.8, el = 0.45, frame = 0, timer = null;
const m = /frame=(\\d+)/.exec(location.hash);
if (m) frame = Math.min(+m[1], D.t.length - 1);
function size() {{ cv.width = innerWidth; cv.height = innerHeight; draw(); }}
function proj(p) {{
  const ca = Math.cos(az), sa = Math.sin(az), ce = Math.cos(el), se = Math.sin(el);
  const x = ca * (p[0] - D.center[0]) + sa * (p[1] - D.center[1]);
  const y = -sa * (p[0] - D.center[0]) + ca * (p[1] - D.center[1]);
  const z = p[2] - D.center[2];
  const s = 0.8 * Math.min(cv.width, cv.height - 40) / D.extent;
  return [cv.width / 2 + s * y, (cv.height - 40) / 2 - s * (ce * z - se * x)];
}}
function line(a, b, color, w) {{
  const p = proj(a), q = proj(b);
  g.strokeStyle = color; g.lineWidth = w; g.beginPath(); g.moveTo(p[0], p[1]); g.lineTo(q[0], q[1]); g.stroke();
}}
function dot(a, color, r) {{
  const p = proj(a); g.fillStyle = color; g.beginPath(); g.arc(p[0], p[1], r, 0, 7); g.fill();
}}
function draw() {{
  const k = frame;
  g.fillStyle = "#fff"; g.fillRect(0, 0, cv.width, cv.height);
  const L = 0.12 * D.extent, axes = ["#d62728", "#2ca02c", "#1f77b4"];
  for (let i = 0; i < 3; i++) {{ const e = [0, 0, 0]; e[i] = L; line([0, 0, 0], e, axes[i], 1); }}
  const dots = [];
  for (const b of D.bodies) {{
    const o = b.o[k], c = b.cm[k], R = b.R[k];
    let po = [0, 0, 0], PR = [1, 0, 0, 0, 1, 0, 0, 0, 1];
    if (b.parent >= 0) {{ po = D.bodies[b.parent].o[k]; PR = D.bodies[b.parent].R[k]; }}
    const j = [0, 1, 2].map(i => po[i] + PR[3 * i] * b.joint[0] + PR[3 * i + 1] * b.joint[1] + PR[3 * i + 2] * b.joint[2]);
    line(po, j, "#444", 3); line(j, o, "#444", 3); line(o, c, "#888", 2);
    for (let a = 0; a < 3; a++) line(o, [0, 1, 2].map(i => o[i] + L * R[3 * i + a]), axes[a], 2);
    dots.push([j, "#000", 3], [c, "#ff7f0e", 5]);
  }}
  for (const d of dots) dot(...d);  // joints and mass centers on top of every line
  slider.value = k; label.textContent = "t = " + D.t[k].toFixed(3) + " s";
}}
slider.oninput = () => {{ frame = +slider.value; draw(); }};
document.getElementById("play").onclick = () => {{
  if (timer) {{ clearInterval(timer); timer = null; return; }}
  timer = setInterval(() => {{ frame = (frame + 1) % D.t.length; draw(); }}, 1000 * D.dt);
}};
let drag = null;
cv.onmousedown = e => drag = [e.clientX, e.clientY, az, el];
onmouseup = () => drag = null;
onmousemove = e => {{ if (drag) {{ az = drag[2] + (e.clientX - drag[0]) / 200; el = drag[3] + (e.clientY - drag[1]) / 200; draw(); }} }};
onresize = size; size();
</script></body></html>
"""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("fmu", type=Path)
    ap.add_argument("-o", "--output", type=Path, help="HTML page to write (default: FMU name .html)")
    ap.add_argument("--stop-time", type=float)
    ap.add_argument("--step-size", type=float, help="output interval")
    ap.add_argument("--frames", type=int, default=300, help="at most this many frames (default 300)")
    ap.add_argument("--input", action="append", default=[], metavar="NAME=EXPR",
                    help="an input as a numpy expression of t (repeatable)")
    args = ap.parse_args(argv)
    if not args.fmu.is_file():
        ap.error(f"{args.fmu}: no such file")
    md = fmpy.read_model_description(str(args.fmu))
    outs = {v.name: v for v in md.modelVariables if v.causality == "output"}
    heads = [(v.name, v.description) for v in outs.values()
             if (v.description or "").startswith("view: origin of ") and "; parent " in v.description]
    if not heads:
        print(f"view: {args.fmu} has no pose outputs: build it with kanefmu build ... --pose-outputs",
              file=sys.stderr)
        return 1
    bodies = []
    for name, desc in heads:
        mm = re.match(r"view: origin of (\S+); parent (\S+); joint (\S+) (\S+) (\S+)$", desc)
        bodies.append({"name": mm.group(1), "parent_name": mm.group(2),
                       "joint": [float(mm.group(k)) for k in (3, 4, 5)]})
    index = {b["name"]: i for i, b in enumerate(bodies)}
    for b in bodies:
        b["parent"] = index.get(b.pop("parent_name"), -1)

    exp = md.defaultExperiment
    t1 = args.stop_time if args.stop_time is not None else float(getattr(exp, "stopTime", 1) or 1)
    dt = args.step_size or max(t1 / args.frames, float(getattr(exp, "stepSize", 0) or 0) or 0)
    signals = None
    if args.input:
        t = np.arange(0.0, t1 + dt / 2, dt)
        env = {k: getattr(np, k) for k in dir(np) if not k.startswith("_")}
        env["t"] = t
        cols = []
        for spec in args.input:
            n, _, expr = spec.partition("=")
            cols.append((n.strip(), np.broadcast_to(np.asarray(eval(expr, {"__builtins__": {}}, env), float), t.shape)))
        signals = np.zeros(len(t), dtype=[("time", float)] + [(n, float) for n, _ in cols])
        signals["time"] = t
        for n, v in cols:
            signals[n] = v
    names = []
    for b in bodies:
        n = b["name"]
        names += [f"{n}_{a}" for a in "xyz"] + [f"{n}_cm_{a}" for a in "xyz"]
        names += [f"{n}_R{i}{k}" for i in (1, 2, 3) for k in (1, 2, 3)]
    res = fmpy.simulate_fmu(str(args.fmu), stop_time=t1, output_interval=dt, input=signals,
                            output=names, fmi_type="CoSimulation")
    step = max(1, len(res) // args.frames)
    res = res[::step]
    pts = []
    for b in bodies:
        n = b["name"]
        b["o"] = np.column_stack([res[f"{n}_{a}"] for a in "xyz"])
        b["cm"] = np.column_stack([res[f"{n}_cm_{a}"] for a in "xyz"])
        b["R"] = np.column_stack([res[f"{n}_R{i}{k}"] for i in (1, 2, 3) for k in (1, 2, 3)])
        pts += [b["o"], b["cm"]]
    allp = np.vstack(pts + [np.zeros((1, 3))])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    data = {"t": np.round(res["time"], 6).tolist(), "dt": float(res["time"][1] - res["time"][0]) if len(res) > 1 else 0.05,
            "center": ((lo + hi) / 2).tolist(), "extent": float(max(np.max(hi - lo), 1e-3) * 1.3),
            "bodies": [{"name": b["name"], "parent": b["parent"], "joint": b["joint"],
                        "o": np.round(b["o"], 6).tolist(), "cm": np.round(b["cm"], 6).tolist(),
                        "R": np.round(b["R"], 6).tolist()} for b in bodies]}
    html = PAGE.format(title=f"{md.modelName}: {len(bodies)} bodies, t = 0 .. {data['t'][-1]:g} s",
                       data=json.dumps(data, separators=(",", ":")))
    out = args.output or args.fmu.with_suffix(".html")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(html)
    print(f"view: wrote {out} ({len(bodies)} bodies, {len(data['t'])} frames)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
