"""The two formulations of u' (src/mb): Kane's mass matrix solved by LDL^T (formulate.c) and the
articulated-body algorithm (recursive.c), and the choice between them.

- On every shipped model the two generated codes agree with each other at 50 random states,
  |kane_i - recursive_i| <= 1e-10 * max(1, |kane_i|) (both are also checked against the
  reference in test_derivatives.py); satellite_small at states where its small coordinates are
  zero (each truncates to first order, at different stages, so they differ at second order).
- On random trees of 25 to 50 bodies (random_models.py) the recursive formulation agrees with
  the reference at the criterion of test_random_models.py.
- `kanefmu stats` reports the counts of both and the choice: the formulation with fewer
  operations (adds + multiplies + divides + functions), whose counts are the reported totals;
  KANEFMU_FORMULATION forces either; past MB_KANE_MAX_DOF speeds Kane's is not formed unless
  forced; an unknown value is an error.
- Where several subtrees hang from N (the humanoid tree of humanoid_tree.py), a mix of the two
  per subtree is kept when it is leaner than both (`mixed`, none for the shipped models).
"""

import json
import os
import subprocess
import zlib

import numpy as np
import pytest

import random_models as rm
from formalism_util import ALL, MODELS, Built, formulation_env, ref, sample, state_map

TOL = 1e-10
KANE_MAX_DOF = 40  # MB_KANE_MAX_DOF in src/mb/mb.h


@pytest.fixture(scope="module")
def built(kanefmu, tmp_path_factory):
    return Built(kanefmu, tmp_path_factory)


def stats(kanefmu, path, formulation=None):
    with formulation_env(formulation):
        r = subprocess.run([str(kanefmu), "stats", str(path)], capture_output=True, text=True,
                           timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def chain(tmp_path, n):
    path = tmp_path / f"chain{n}.xml"
    subprocess.run(["python3", str(MODELS / "chain" / "chain.py"), str(n), "-o", str(path)],
                   check=True, timeout=60)
    return path


@pytest.mark.parametrize("name", list(ALL))
def test_formulations_agree(name, built):
    gk, gr = built(name, "kane"), built(name, "recursive")
    model = ref.read_file(ALL[name])
    r = ref.Reference(model, ref.param_defaults(model))
    perm = state_map(gk, r)
    rng = np.random.default_rng(zlib.crc32(name.encode()) + 1)
    worst = 0.0
    for k in range(50):
        p = r.p * (rng.uniform(0.9, 1.1, r.p.size) if k % 2 else 1.0)
        x, inp = sample(name, r, rng)
        if name == "satellite_small":
            # the two truncate to first order at different stages: equal where exact
            for d in ("phi", "theta", "psi", "E", "F"):
                x[r.dof_index[d]] = 0.0
        t = rng.uniform(0.0, 10.0)
        dk = gk.derivatives(t, x[perm], p, inp)
        dr = gr.derivatives(t, x[perm], p, inp)
        e = float(np.max(np.abs(dk - dr) / np.maximum(1.0, np.abs(dk)), initial=0.0))
        worst = max(worst, e)
        assert e <= TOL, f"{name} state {k}: kane {dk.tolist()}\nrecursive {dr.tolist()}"
    print(f"{name}: kane vs recursive worst relative difference {worst:.2e}")


LARGE_SEEDS = range(*(int(v) for v in os.environ.get("KANEFMU_LARGE_SEEDS", "0:3").split(":")))


@pytest.mark.parametrize("seed", LARGE_SEEDS, ids=lambda s: f"large_{s}")
def test_large_random_tree(seed, kanefmu, tmp_path, monkeypatch):
    """A random tree of 25-50 bodies, recursive formulation, against the reference."""
    monkeypatch.setenv("KANEFMU_FORMULATION", "recursive")
    text = rm.generate(seed, bodies=(25, 50))
    nb = text.count("<body ")
    assert 25 <= nb <= 50
    path = tmp_path / f"large_{seed}.xml"
    path.write_text(text)
    res = rm.compare(path, kanefmu, tmp_path / "gen", 10, seed, rm.TOL)
    assert not res.error, res.error
    assert not res.fail, f"seed {seed} ({nb} bodies):\n{res.fail}"
    assert res.nstates >= 1
    print(f"large seed {seed}: {nb} bodies, worst relative difference {res.worst:.2e}")


def _total(c):
    return c["adds"] + c["muls_divs_funs"]


@pytest.mark.parametrize("name", list(ALL))
def test_stats_report_both_and_choose_the_leaner(name, kanefmu):
    s = stats(kanefmu, ALL[name])
    k, r = s["kane"], s["recursive"]
    assert k is not None and r is not None
    assert s["mixed"] is None  # one subtree under N: nothing to mix
    want = "recursive" if _total(r) < _total(k) else "kane"
    assert s["formulation"] == want
    assert (s["adds"], s["muls_divs_funs"]) == (s[want]["adds"], s[want]["muls_divs_funs"])
    for f in ("kane", "recursive"):
        forced = stats(kanefmu, ALL[name], f)
        assert forced["formulation"] == f
        assert (forced["adds"], forced["muls_divs_funs"]) == (s[f]["adds"], s[f]["muls_divs_funs"])


def test_mixed_on_the_humanoid_tree(kanefmu, tmp_path):
    """Three subtrees hang from the fixed pelvis of humanoid_tree.py: the generator counts every
    assignment of the two formulations to them and takes the leanest mix (Kane's for the legs)
    when it beats both; KANEFMU_FORMULATION still forces a pure one. (Its derivatives are
    checked in test_humanoid_tree.py.)"""
    import humanoid_tree

    path = tmp_path / "humanoid30.urdf"
    path.write_text(humanoid_tree.urdf())
    s = stats(kanefmu, path)
    assert s["formulation"] == "mixed"
    x = s["mixed"]
    assert _total(x) < min(_total(s["kane"]), _total(s["recursive"])), s
    assert (s["adds"], s["muls_divs_funs"]) == (x["adds"], x["muls_divs_funs"])
    # the README's counts, as ceilings
    for key, (adds, mdf) in (("mixed", (4475, 5883)), ("recursive", (4783, 6131)),
                             ("kane", (6173, 8419))):
        assert s[key]["adds"] <= adds and s[key]["muls_divs_funs"] <= mdf, (key, s[key])
    for f in ("kane", "recursive"):
        forced = stats(kanefmu, path, f)
        assert forced["formulation"] == f and forced["mixed"] is None
    r = subprocess.run([str(kanefmu), "eqs", str(path), "-o", str(tmp_path / "e")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    listing = (tmp_path / "e" / "equations.txt").read_text()
    assert ("by the formulation named at its first body: l_hip_yaw kane r_hip_yaw kane "
            "waist_yaw recursive") in listing


def test_choice_on_chains(kanefmu, tmp_path):
    """The spacecraft is leaner with Kane's equations, a 10-link chain recursively; past
    KANE_MAX_DOF speeds Kane's are only formed when forced."""
    assert stats(kanefmu, ALL["satellite"])["formulation"] == "kane"
    assert stats(kanefmu, chain(tmp_path, 10))["formulation"] == "recursive"
    big = chain(tmp_path, KANE_MAX_DOF + 1)
    s = stats(kanefmu, big)
    assert s["kane"] is None and s["formulation"] == "recursive"
    f = stats(kanefmu, big, "kane")
    assert f["formulation"] == "kane" and f["recursive"] is None
    assert _total(f["kane"]) > 5 * _total(s["recursive"])


def test_satellite_counts_not_worse(kanefmu):
    """The spacecraft keeps its Kane counts (Table 11 comparison, bench_formalism.py)."""
    for name, adds, mdf in (("satellite", 449, 651), ("satellite_small", 379, 501)):
        s = stats(kanefmu, ALL[name])
        assert s["adds"] <= adds and s["muls_divs_funs"] <= mdf, (name, s)


def test_unknown_formulation_is_an_error(kanefmu, tmp_path):
    with formulation_env("fast"):
        r = subprocess.run([str(kanefmu), "eqs", str(ALL["pendulum"]), "-o", str(tmp_path / "o")],
                           capture_output=True, text=True, timeout=60)
    assert r.returncode != 0
    assert "KANEFMU_FORMULATION" in r.stderr and "'fast'" in r.stderr
    assert not (tmp_path / "o" / "model.c").exists()


def test_chain_ops_linear_and_within_the_aba_formula(kanefmu, tmp_path):
    """The chain's counts (adds, mul+div+fun) stay within Featherstone's articulated-body
    formula (205n-248 adds, 224n-259 multiplies) and grow linearly (README)."""
    counts = {}
    for n in (10, 30, 60):
        s = stats(kanefmu, chain(tmp_path, n))
        assert s["formulation"] == "recursive"
        assert s["adds"] <= 205 * n - 248 and s["muls_divs_funs"] <= 224 * n - 259, (n, s)
        counts[n] = s["adds"] + s["muls_divs_funs"]
    # twice the links, at most 2.1 times the operations
    assert counts[60] <= 2.1 * counts[30], counts
