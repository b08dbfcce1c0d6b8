"""Long generated functions are split into pieces (src/emit/cgen.c, sym_tape_print_c_range):
every function of model.c stays bounded, values cross pieces through a scratch array, and the
split code computes what the whole does. The derivatives of split code are checked against the
reference in test_derivatives.py (chain10's kf_derivatives has four pieces); here the tangent
(Jacobian) code, split the same way, is checked against central differences of the derivatives.
"""

import re

import numpy as np
import pytest

import random_models as rm
from formalism_util import ALL, FORMULATIONS, Built, ref, sample, state_map
from ref import generated

PIECE_STMTS = 400  # src/emit/cgen.c


@pytest.fixture(scope="module")
def built(kanefmu, tmp_path_factory):
    return Built(kanefmu, tmp_path_factory)


def function_sizes(text):
    """{name: statements} for every function defined in a model.c"""
    sizes, name, n = {}, None, 0
    for line in text.splitlines():
        m = re.match(r"^(?:[A-Z_]+ )*(?:static )?(?:[A-Z_]+ )*(?:void|int) (\w+)\(.*\{$", line)
        if m:
            name, n = m.group(1), 0
        elif line == "}" and name:
            sizes[name] = n
            name = None
        elif name and line.rstrip().endswith(";"):
            n += 1
    return sizes


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_functions_are_bounded(formulation, built):
    g = built("chain10", formulation)
    sizes = function_sizes((g.path.parent / "model.c").read_text())
    assert "kf_derivatives_part1" in sizes and "tangent_derivatives_part1" in sizes, sorted(sizes)
    # a piece has PIECE_STMTS statements, plus one store per value a later piece reads
    worst = max(sizes.items(), key=lambda kv: kv[1])
    assert worst[1] <= 2 * PIECE_STMTS + 10, worst


def fd_jacobian(g, t, x, p, inp):
    J = np.zeros((g.nx, g.nx))
    for j in range(g.nx):
        h = 1e-6 * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        J[:, j] = (g.derivatives(t, xp, p, inp) - g.derivatives(t, xm, p, inp)) / (2 * h)
    return J


def check_jacobian(g, states):
    worst = 0.0
    for t, x, p, inp in states:
        A, _ = g.jac_derivatives(t, x, p, inp)
        F = fd_jacobian(g, t, x, p, inp)
        scale = max(1.0, float(np.max(np.abs(A))))
        e = float(np.max(np.abs(A - F))) / scale
        worst = max(worst, e)
        assert e <= 1e-6, f"Jacobian differs from central differences by {e:.3g} (relative)"
    return worst


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("name", ["chain10", "car", "satellite"])
def test_split_jacobian(name, formulation, built):
    g = built(name, formulation)
    r = ref.Reference(ref.read_file(ALL[name]))
    perm = state_map(g, r)
    rng = np.random.default_rng(5)
    states = []
    for _ in range(3):
        x, inp = sample(name, r, rng)
        states.append((0.3, x[perm], r.p, inp))
    print(f"{name} {formulation}: worst {check_jacobian(g, states):.2e}")


def test_split_jacobian_large_tree(kanefmu, tmp_path, monkeypatch):
    monkeypatch.setenv("KANEFMU_FORMULATION", "recursive")
    path = tmp_path / "large.xml"
    path.write_text(rm.generate(7, bodies=(30, 40)))
    g = rm.build(path, kanefmu, tmp_path / "gen")
    sizes = function_sizes((tmp_path / "gen" / "model.c").read_text())
    assert any(k.startswith("tangent_derivatives_part") for k in sizes)
    x = np.random.default_rng(7).uniform(-0.5, 0.5, g.nx)
    check_jacobian(g, [(0.1, x, g.p_start, g.in_start)])


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_split_code_compiles_without_warnings(formulation, built, tmp_path):
    """the pieces use every parameter or say they do not (warnings as errors, as the FMU
    tests compile)"""
    import subprocess

    c = built("chain10", formulation).path.parent / "model.c"
    r = subprocess.run(["cc", "-std=c11", "-O0", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
                        "-I", str(generated.TEMPLATES), "-c", str(c), "-o",
                        str(tmp_path / "m.o")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
