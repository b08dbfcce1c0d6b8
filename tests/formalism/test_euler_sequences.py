"""Joints with Euler parameters (coordinates="euler") in every kind of rotation sequence, against
the independent reference (tests/ref): derivatives and outputs at 1e-10 at random states whose
parameters are scaled off the unit sphere, with the joint's angles used by a load and an output;
the same joints with angles give kf_margins |cos q2| (axes i j k) or |sin q2| (axes i j i); and
kf_project normalises the parameters once they drift past its tolerance.
(satellite_euler is compared with the other shipped models in test_derivatives.py.)"""

import numpy as np
import pytest

from formalism_util import ref, state_map
from ref import generated
from ref.sampling import random_state

SEQUENCES = ["1 2 3", "3 2 1", "2 3 1", "3 1 3", "1 2 1", "3 2 3"]
TOL = 1e-10


def model(axes, coordinates):
    extra = ' coordinates="euler"' if coordinates == "euler" else ""
    return f"""<model name="seq">
  <parameter name="k" value="3.5"/>
  <gravity vector="-9.81*N.z"/>
  <body name="b" parent="N" mass="2.5" cm="0.1, -0.2, 0.05" inertia="0.4, 0.7, 0.9, 0.05, -0.02, 0.03">
    <translation dof="x" direction="N.x"/>
    <translation dof="y" direction="N.y"/>
    <translation dof="z" direction="N.z"/>
    <rotation dofs="a c d" axes="{axes}"{extra}/>
  </body>
  <body name="arm" parent="b" mass="0.8" cm="0, 0, -0.3" inertia="0.02, 0.02, 0.01, 0, 0, 0" joint="0.2, 0, 0">
    <rotation dofs="h" axes="2"/>
  </body>
  <moment name="spring" body="b" vector="-k*(q_a*N.x + q_c*N.y + q_d*N.z)"/>
  <moment name="hinge" body="arm" vector="-k*q_h*b.y" reaction="b"/>
  <output name="a" unit="rad" value="q_a"/>
  <output name="c" unit="rad" value="q_c"/>
  <output name="d" unit="rad" value="q_d"/>
  <output name="tip" unit="m" value="dot(pos(arm.cm), N.z)"/>
</model>
"""


def build(kanefmu, tmp_path, axes, coordinates):
    path = tmp_path / f"seq_{axes.replace(' ', '')}_{coordinates}.xml"
    path.write_text(model(axes, coordinates))
    g = generated.build(path, kanefmu, tmp_path / path.stem)
    return g, ref.load(path)


def worst(gen, want):
    return float(np.max(np.abs(gen - want) / np.maximum(1.0, np.abs(want)), initial=0.0))


@pytest.mark.parametrize("axes", SEQUENCES)
def test_euler_joint_against_the_reference(kanefmu, tmp_path, axes):
    g, r = build(kanefmu, tmp_path, axes, "euler")
    assert g.state_names == r.state_names()
    assert g.nx == r.nx == 2 * r.n + 1
    assert g.state_names[3:7] == [f"q_b_e{k}" for k in range(4)]
    perm = state_map(g, r)
    assert np.allclose(g.x_start, r.x_start[perm], rtol=0, atol=1e-15)
    rng = np.random.default_rng(11)
    for _ in range(20):
        x = r.from_angles(random_state(r, rng, 1.0, 1.0))
        x[3:7] *= rng.uniform(0.5, 2.0)
        dg, dr = g.derivatives(0.0, x[perm], r.p), r.derivatives(0.0, x)[perm]
        yg, yr = g.outputs(0.0, x[perm], r.p), r.outputs(0.0, x)
        assert worst(dg, dr) <= TOL, (axes, x.tolist(), dg.tolist(), dr.tolist())
        assert worst(yg, yr) <= TOL, (axes, x.tolist(), yg.tolist(), yr.tolist())
        assert np.all(np.isfinite(g.margins(x[perm]))) and g.margins(x[perm]).size == 0


def test_projection_normalises_past_its_tolerance(kanefmu, tmp_path):
    g, r = build(kanefmu, tmp_path, "1 2 3", "euler")
    x = r.from_angles(random_state(r, np.random.default_rng(3), 1.0, 1.0))
    changed, y = g.project(x, 1e-6)
    assert changed == 0 and np.array_equal(y, x)
    x[3:7] *= 1.0 + 1e-3
    changed, y = g.project(x, 1e-6)
    assert changed == 1
    assert np.linalg.norm(y[3:7]) == pytest.approx(1.0, abs=1e-15)
    assert np.array_equal(np.delete(y, range(3, 7)), np.delete(x, range(3, 7)))
    assert np.allclose(y[3:7], x[3:7] / np.linalg.norm(x[3:7]), rtol=0, atol=1e-16)


@pytest.mark.parametrize("axes", ["1 2 3", "3 1 3"])
def test_angle_joint_margins(kanefmu, tmp_path, axes):
    g, r = build(kanefmu, tmp_path, axes, "angles")
    proper = axes.split()[0] == axes.split()[2]
    assert g.nx == 2 * r.n
    rng = np.random.default_rng(5)
    for q2 in (0.0, 0.3, np.pi / 2, -np.pi / 2, 2.0, np.pi):
        x = random_state(r, rng, 1.0, 1.0)
        x[r.dof_index["c"]] = q2
        want = abs(np.sin(q2)) if proper else abs(np.cos(q2))
        assert g.margins(x) == pytest.approx([want], abs=1e-15)
    changed, y = g.project(x, 1e-6)
    assert changed == 0 and np.array_equal(y, x)
