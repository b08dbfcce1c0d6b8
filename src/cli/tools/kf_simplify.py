"""`kanefmu simplify MODEL --input ...`: which variables may be declared <small> for a scene.

Simulates the scene in Co-Simulation (tight tolerance, BDF, from the C master), takes the
largest |q| of every angle coordinate (unit rad) and, with --speeds, the largest |u| * duration
of every angular speed (the angle it could sweep), and proposes as small those that stay within
--threshold. The proposal is written as the model with one more <small> element; `kanefmu stats`
of both gives the operation counts of the derivatives, and both FMUs run the scene again to
measure the error the simplification costs (largest deviation of each output over the scene over
the full model's amplitude of it, worst output) and the CPU time of a run.
"""

import json
import re
import shutil
import tempfile
import time
from pathlib import Path
from xml.sax.saxutils import quoteattr


def small_variant_text(text, names, new_name):
    """the model file with <small names="..."/> added before </model> and the model renamed"""
    end = text.rfind("</model>")
    if end < 0:
        return None
    line = (f'  <!-- proposed by kanefmu simplify: these stay small in the scene -->\n'
            f'  <small names={quoteattr(" ".join(names))}/>\n')
    text = text[:end] + line + text[end:]
    return re.sub(r'(<model\b[^>]*\bname=)(["\'])[^"\']*\2', lambda m: f'{m.group(1)}"{new_name}"',
                  text, count=1)


def cmd_simplify(args, kt):
    kt.need_python_packages()
    import numpy as np
    t_start = time.perf_counter()
    model = Path(args.model)
    if not model.is_file():
        raise kt.ToolError(f"{model}: no such model file")
    work = Path(tempfile.mkdtemp(prefix="kanefmu_simplify_"))
    try:
        full = kt.Fmu(model, work, "full")
        scene = kt.scene_from_args(args, full.md)
        if not full.output_names:
            raise kt.ToolError(f"{model}: the model has no outputs to compare")
        states = [v for v in full.md.modelVariables
                  if v.causality == "local" and v.variability == "continuous"
                  and (v.name.startswith("q_") or v.name.startswith("u_"))]
        names = [v.name for v in states]
        cpu, t_fail, _, x = kt.run_cs(full, scene, 0, args.rtol, names, work, repeat=1, min_cpu=0)
        if cpu is None:
            raise kt.ToolError(f"the scene failed in Co-Simulation at t = {t_fail:g}")
        duration = scene.n * scene.h
        already = set()
        for m in re.finditer(r'<small\s+names\s*=\s*["\']([^"\']*)["\']', model.read_text()):
            already.update(m.group(1).split())
        rows, small = [], []
        for v, col in zip(states, x.T):
            if v.unit not in ("rad", "rad/s") or v.name in already:
                continue
            is_speed = v.name.startswith("u_")
            if is_speed and not args.speeds:
                continue
            size = float(np.max(np.abs(col))) * (duration if is_speed else 1.0)
            ok = size <= args.threshold
            rows.append({"name": v.name, "measure": size, "small": ok})
            if ok:
                small.append(v.name)
        report = {"model": str(model), "scene": scene.text, "threshold": args.threshold,
                  "variables": rows, "proposed_small": small}
        if not small:
            print(f"scene: {scene.text}")
            print(f"no angle stays within {args.threshold:g} rad in this scene: nothing to "
                  f"declare small")
            _print_sizes(rows)
            if args.json:
                Path(args.json).write_text(json.dumps(report, indent=1) + "\n")
            return 0
        variant_text = small_variant_text(model.read_text(), small,
                                          f"{full.md.modelName}_small")
        if variant_text is None:
            raise kt.ToolError(f"{model}: no </model> to add the <small> element to")
        variant_path = work / f"{model.stem}_simplified.xml"
        variant_path.write_text(variant_text)
        small_fmu = kt.Fmu(variant_path, work, "small")
        s_full, s_small = kt.stats(model), kt.stats(variant_path)
        outputs = full.output_names
        # the error the simplification costs: both at a tolerance far below it
        _, _, _, y_full = kt.run_cs(full, scene, 0, args.rtol, outputs, work, repeat=1, min_cpu=0)
        cpu_s, t_fail, _, y_small = kt.run_cs(small_fmu, scene, 0, args.rtol, outputs, work,
                                              repeat=1, min_cpu=0)
        if cpu_s is None:
            raise kt.ToolError(f"the small-variable model failed at t = {t_fail:g}")
        scales = kt.output_scales(y_full, outputs)
        e = kt.scaled_error(y_small, y_full, scales)
        worst = int(np.nanargmax(e))
        # and what it saves in a run at an ordinary tolerance
        timing = {}
        for tag, f in (("full", full), ("small", small_fmu)):
            c, _, _, _ = kt.run_cs(f, scene, 0, args.timing_rtol, outputs, work, repeat=20,
                                   min_cpu=0.05)
            timing[tag] = c
        report.update({
            "ops_full": {"adds": s_full["adds"], "muls_divs_funs": s_full["muls_divs_funs"]},
            "ops_small": {"adds": s_small["adds"], "muls_divs_funs": s_small["muls_divs_funs"]},
            "error": float(e[worst]), "worst_output": outputs[worst],
            "errors": {o: (float(v) if np.isfinite(v) else None) for o, v in zip(outputs, e)},
            "compare_rtol": args.rtol, "timing_rtol": args.timing_rtol,
            "cpu_s_full": timing["full"], "cpu_s_small": timing["small"]})
        out = Path(args.out or f"{model.stem}_simplified.xml")
        shutil.copyfile(variant_path, out)
        report["written"] = str(out)
        print(f"scene: {scene.text}")
        _print_sizes(rows)
        print(f"proposed: <small names=\"{' '.join(small)}\"/>  (written to {out})")
        print(f"operation counts of the derivatives (adds / multiplies+divides+calls): "
              f"{s_full['adds']}/{s_full['muls_divs_funs']} -> "
              f"{s_small['adds']}/{s_small['muls_divs_funs']}")
        print(f"error against the full model (largest deviation / amplitude, both at rtol "
              f"{args.rtol:g}): {e[worst]:.2g} ({outputs[worst]})")
        if timing["full"] and timing["small"]:
            print(f"CPU per CS run at rtol {args.timing_rtol:g}: {1e3 * timing['full']:.3g} ms -> "
                  f"{1e3 * timing['small']:.3g} ms (BDF, timed in C)")
        if args.json:
            Path(args.json).write_text(json.dumps(report, indent=1) + "\n")
        print(f"({time.perf_counter() - t_start:.1f} s)")
        return 0
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


def _print_sizes(rows):
    for r in rows:
        what = "max |u| * duration" if r["name"].startswith("u_") else "max |q|"
        print(f"  {r['name']:>12}: {what} = {r['measure']:.3g} rad"
              f"{'  small' if r['small'] else ''}")
