"""The branched 30-body tree of the scale benchmark (humanoid_tree.py, bench_scale_tree.py)
against the independent reference, with each formulation of u' and with the generator's choice
(the mixed one: Kane's for the legs, the articulated-body algorithm for the upper body).

kanefmu reads the URDF and writes the model it converted it to (`kanefmu eqs` -> model.xml);
the numpy reference of tests/ref derives that model on its own, and Pinocchio's aba reads the
URDF on its own. At 10 random states per formulation (angles in [-pi, pi], rates in [-2, 2],
joint torques in [-5, 5] N.m):

    |gen_i - ref_i| <= 1e-10 * max(1, |ref_i|)     for every component i of dx (tests/ref)
    |u'_gen - u'_pinocchio| <= 1e-10 * max(1, |u'|)  (Pinocchio, when installed)

the criterion of test_derivatives.py.
"""

import numpy as np
import pytest

import humanoid_tree
from formalism_util import FORMULATIONS, formulation_env, ref, state_map
from ref import generated

TOL = 1e-10
N_STATES = 10


@pytest.fixture(scope="module")
def urdf(tmp_path_factory):
    path = tmp_path_factory.mktemp("humanoid") / "humanoid30.urdf"
    path.write_text(humanoid_tree.urdf())
    return path


def test_the_tree_is_what_the_benchmark_says(urdf):
    """30 links on 30 revolute joints under a fixed pelvis, joints numbered depth-first"""
    names = humanoid_tree.joint_names()
    assert len(names) == 30 and names == sorted(names)
    text = urdf.read_text()
    assert text.count('type="revolute"') == 30 and text.count("<link ") == 31
    assert humanoid_tree.urdf() == text  # deterministic


@pytest.mark.parametrize("formulation", FORMULATIONS + (None,), ids=lambda f: f or "chosen")
def test_humanoid_tree_against_the_reference(formulation, urdf, kanefmu, tmp_path):
    with formulation_env(formulation):
        c = generated.generate(urdf, kanefmu, tmp_path / "gen")
    g = generated.Compiled(generated.compile_model(c, extra_flags=("-O0",)))  # quick to build
    r = ref.load(tmp_path / "gen" / "model.xml")
    assert r.n == 30
    perm = state_map(g, r)
    names = humanoid_tree.joint_names()
    assert g.state_names[:30] == [f"q_{j}" for j in names]
    assert g.input_names == [f"tau_{j}" for j in names]
    pin = None
    try:
        import pinocchio as pin

        pm = pin.buildModelFromUrdf(str(urdf))
        pd = pm.createData()
        assert list(pm.names)[1:] == names
    except ImportError:
        pass
    rng = np.random.default_rng(30)
    worst = worst_pin = 0.0
    for k in range(N_STATES):
        x = np.concatenate([rng.uniform(-np.pi, np.pi, 30), rng.uniform(-2.0, 2.0, 30)])
        tau = rng.uniform(-5.0, 5.0, 30)
        d_ref = r.derivatives(0.0, x, tau)[perm]
        d_gen = g.derivatives(0.0, x[perm], None, tau)
        e = float(np.max(np.abs(d_gen - d_ref) / np.maximum(1.0, np.abs(d_ref))))
        worst = max(worst, e)
        assert e <= TOL, f"state {k}: dx differs by {e:.3g}\nref {d_ref.tolist()}\ngen {d_gen.tolist()}"
        if pin is not None:
            a = pin.aba(pm, pd, x[:30], x[30:], tau)
            ep = float(np.max(np.abs(d_gen[30:] - a) / np.maximum(1.0, np.abs(a))))
            worst_pin = max(worst_pin, ep)
            assert ep <= TOL, f"state {k}: u' differs from Pinocchio's by {ep:.3g}"
    print(f"{formulation or 'chosen'}: worst relative difference {worst:.2e} (reference), "
          f"{worst_pin:.2e} (Pinocchio)")
