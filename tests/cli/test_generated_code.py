"""The generated model.c of every shipped model reads like a hand-written model and does no
work per step that a parameter change alone decides:

- no statement of the per-step functions (derivatives, outputs, event indicators, tangents)
  computes a value from parameters and constants alone (those belong in kf_constants);
- variables are named: x[X_q_theta], p[P_m], in[IN_T], y[Y_angle], c[C_P3], each name an
  enum constant of its position; kf_derivatives has its kinematics and dynamics sections and
  marks M[i][j], f[i], 1/D[i] as equations.txt names them;
- `(void)` only for arguments the function does not use;
- the same model gives the same bytes;
- the derivative code is compiled for AVX and for the baseline, and both give the same bits.
"""

import json
import platform
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from ref import generated

MODELS = sorted((Path(__file__).resolve().parents[2] / "models").glob("*/*.xml"))
FUNCTION = re.compile(r"^(?:(?:KF_HOT|KF_RARELY_RUN|KF_PIECE) )*(?:static )?(?:void|int) (\w+)\(([^;{}]*?)\) \{\n(.*?)^\}",
                      re.S | re.M)
STATEMENT = re.compile(r"^\s*(?:const double (z\d+)|(\w+\[\w+\])) = (.*?);(?: /\* [^*]* \*/)?$")
CALLS = {"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sqrt", "exp", "log", "fabs",
         "pow", "kf_sign", "fmin", "fmax"}


def generate(kanefmu, model, out):
    r = subprocess.run([str(kanefmu), "eqs", str(model), "-o", str(out)], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return (out / "model.c").read_text()


def functions(code):
    return {m.group(1): (m.group(2), m.group(3)) for m in FUNCTION.finditer(code)}


def parameter_only(body):
    """Statements whose right-hand side reads p[] or c[] (or such values) and nothing else; a
    number alone (an output that is identically 0) is no computation."""
    const_temps, found = set(), []
    for line in body.splitlines():
        m = STATEMENT.match(line)
        if not m:
            continue
        names = re.findall(r"\b([A-Za-z_]\w*)\b(?!\s*\])", m.group(3))
        reads = [n for n in names if n not in CALLS and not re.fullmatch(r"[XPCY]_\w+|IN_\w+", n)]
        if reads and all(n in ("p", "c") or n in const_temps for n in reads):
            found.append(line.strip())
            if m.group(1):
                const_temps.add(m.group(1))
    return found


@pytest.mark.parametrize("model", MODELS, ids=[m.stem for m in MODELS])
def test_generated_model_c(kanefmu, model, tmp_path):
    code = generate(kanefmu, model, tmp_path / "a")
    assert generate(kanefmu, model, tmp_path / "b") == code  # deterministic
    fns = functions(code)
    per_step = [f for f in fns if f != "kf_constants" and not f.startswith("kf_jac_")]
    assert {"kf_derivatives", "kf_outputs", "kf_event_indicators"} <= set(per_step)
    for f in per_step:
        assert parameter_only(fns[f][1]) == [], f"{f} computes parameter-only values per step"
    # named positions: every index into x, p, in, y, c is an enum constant declared in the file
    enums = set(re.findall(r"^  ((?:X|P|IN|Y|C)_\w+) = \d+,$", code, re.M))
    for f in per_step + ["kf_constants"]:
        for arr, idx in re.findall(r"\b(x|p|in|y|c|dx)\[(\w+)\]", fns[f][1]):
            assert idx in enums or (f, idx) == ("kf_constants", "k"), \
                f"{f}: {arr}[{idx}] is not a named position"  # (the finiteness loop's c[k])
    # kf_derivatives, or the pieces it calls when it is long
    parts = sorted((f for f in fns if re.fullmatch(r"kf_derivatives_part\d+", f)),
                   key=lambda f: int(f[len("kf_derivatives_part"):]))
    body = "".join(fns[f][1] for f in parts) if parts else fns["kf_derivatives"][1]
    assert "kinematical equations (Step 2)" in body
    stats = json.loads(subprocess.run([str(kanefmu), "stats", str(model)], capture_output=True,
                                      text=True, timeout=120, check=True).stdout)
    kane = stats["formulation"] == "kane"
    if "u_" in code:
        assert "dynamical equations (Step 3)" in body
        assert ("the mass matrix M" in body) == kane
        # Step 3's quantities named as equations.txt names them (here the force array; the
        # mass matrix and its factors wherever they take a statement of their own)
        if kane:
            assert re.search(r"; /\* (?:[^*]*, )?f\[\d+\]", body)
    if model.stem in ("satellite", "car"):
        assert kane and re.search(r"; /\* M\[\d+\]\[\d+\]", body) and "/* 1/D[" in body
    # (void) exactly for the arguments the body does not name
    for f, (args, fbody) in fns.items():
        if f.startswith("kf_jac_"):
            continue
        for a in re.findall(r"\*?\s*(\w+)(?:,|$)", args):
            voided = f"(void){a};" in fbody
            rest = re.sub(r"/\*.*?\*/", "", fbody.replace(f"(void){a};", ""), flags=re.S)
            used = re.search(rf"(?<![\w.]){a}\b", rest) is not None
            assert voided != used, f"{f}: argument {a} {'used' if used else 'unused'} " \
                                   f"{'but' if voided == used and used else 'and'} " \
                                   f"{'(void)-cast' if voided else 'not (void)-cast'}"


def _cpu_has_avx():
    try:
        flags = next(ln for ln in Path("/proc/cpuinfo").read_text().splitlines()
                     if ln.startswith("flags"))
    except (OSError, StopIteration):
        return False
    return " avx " in flags + " "


@pytest.mark.parametrize("stem", ["satellite", "chain10", "car"])
def test_the_avx_clone_gives_the_baselines_bits(kanefmu, stem, tmp_path):
    """kf_derivatives (or, when it is cut into pieces, each piece) is compiled twice, for AVX
    and for the baseline, and the loader picks by the CPU. The clones must be there, and the
    derivatives must be the same bits whichever runs: the library with clones, the baseline
    alone (-DKF_NO_CLONES), the AVX code alone (-DKF_NO_CLONES -mavx) and clang's (which gets no
    clones: clang 14 leaves no symbol kf_derivatives for them), at random states."""
    if platform.machine() != "x86_64" or platform.system() != "Linux":
        pytest.skip("the clones are made on x86-64 Linux only")
    model = next(m for m in MODELS if m.stem == stem)
    code = generate(kanefmu, model, tmp_path / "gen")
    split = "kf_derivatives_part0" in code
    assert (stem == "chain10") == split  # both shapes are covered
    variants = {"clones": (None, ()), "baseline": (None, ("-DKF_NO_CLONES",))}
    if _cpu_has_avx():
        variants["avx"] = (None, ("-DKF_NO_CLONES", "-mavx"))
    if shutil.which("clang"):  # the sanitizer tree's compiler: kf_derivatives must be there
        variants["clang"] = ("clang", ())
    libs = {}
    for name, (cc, flags) in variants.items():
        d = tmp_path / name
        d.mkdir()
        (d / "model.c").write_text(code)
        libs[name] = generated.compile_model(d / "model.c", cc=cc, extra_flags=("-O2", *flags))
    syms = subprocess.run(["nm", str(libs["clones"])], capture_output=True, text=True,
                          check=True).stdout
    hot = "kf_derivatives_part0" if split else "kf_derivatives"
    assert re.search(rf"\b{hot}\.avx\b", syms) and re.search(rf"\b{hot}\.default\b", syms), syms
    assert not re.search(rf"\b{hot}\.avx\b", subprocess.run(
        ["nm", str(libs["baseline"])], capture_output=True, text=True, check=True).stdout)
    loaded = {k: generated.Compiled(v) for k, v in libs.items()}
    rng = np.random.default_rng(7)
    ref = loaded["baseline"]
    for _ in range(50):
        x = rng.uniform(-1.5, 1.5, ref.nx)
        want = ref.derivatives(0.3, x).view(np.uint64)
        for name, lib in loaded.items():
            got = lib.derivatives(0.3, x).view(np.uint64)
            assert np.array_equal(got, want), (name, x)
