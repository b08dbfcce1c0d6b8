"""What the URDF reader does beyond the robots of test_pinocchio.py, each against Pinocchio on a
small robot written here: a floating joint with a rotated origin, a joint axis that is none of the
frame's axes, a negative axis, fixed joints lumped into their parent, a rotated prismatic joint,
damping and smoothed Coulomb friction, <mimic> as its own DOF, a given gravity, link poses as
outputs; rpy rounding to multiples of pi/2 (docs/urdf.md)."""

import re
import subprocess

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from ref import generated  # noqa: E402
from test_pinocchio import euler123_rates, rx, ry, rz  # noqa: E402

INERTIAL = """<inertial><origin xyz="{c}" rpy="{r}"/><mass value="{m}"/>
      <inertia ixx="{i[0]}" iyy="{i[1]}" izz="{i[2]}" ixy="{i[3]}" ixz="{i[4]}" iyz="{i[5]}"/></inertial>"""


def inertial(m, c, r, i):
    return INERTIAL.format(m=m, c=c, r=r, i=i)


SINK = f"""<?xml version="1.0"?>
<robot name="sink">
  <link name="world"/>
  <link name="torso">{inertial(3.0, "0.05 -0.02 0.1", "0.1 0.2 0.3", (0.3, 0.25, 0.2, 0.01, -0.02, 0.015))}</link>
  <link name="a">{inertial(1.2, "0.1 0.02 -0.03", "0 0 0", (0.02, 0.03, 0.025, 0.001, 0, -0.002))}</link>
  <link name="a_tip">{inertial(0.4, "0.02 0 0.05", "0.5 0 0", (0.004, 0.005, 0.003, 0, 0.0005, 0))}</link>
  <link name="b">{inertial(0.8, "0 0.1 0", "0 0 0", (0.01, 0.004, 0.01, 0, 0, 0))}</link>
  <link name="c">{inertial(0.3, "0.01 0.01 0.02", "0 0 0", (0.001, 0.002, 0.0015, 0, 0, 0))}</link>
  <link name="d">{inertial(0.2, "0 0 0.03", "0 0 0", (0.0008, 0.0008, 0.0003, 0, 0, 0))}</link>
  <joint name="free" type="floating">
    <origin xyz="0.1 0 0.5" rpy="0.3 0 0.2"/>
    <parent link="world"/><child link="torso"/>
  </joint>
  <joint name="j_gen" type="revolute">
    <origin xyz="0.1 0.05 0.2" rpy="0.4 -0.2 1.1"/>
    <parent link="torso"/><child link="a"/><axis xyz="0.3 -0.5 0.81"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>
  <joint name="j_fixed" type="fixed">
    <origin xyz="0.2 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="a"/><child link="a_tip"/>
  </joint>
  <joint name="j_cont" type="continuous">
    <origin xyz="0 0.1 0.05" rpy="0 0 0.7"/>
    <parent link="a_tip"/><child link="b"/><axis xyz="0 -1 0"/>
    <dynamics damping="0.2" friction="0.1"/>
  </joint>
  <joint name="j_slide" type="prismatic">
    <origin xyz="0 0.2 0" rpy="0 0.7 0"/>
    <parent link="b"/><child link="c"/><axis xyz="0 0 1"/>
    <dynamics damping="0.5"/><limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>
  <joint name="j-mimic" type="revolute">
    <origin xyz="0 -0.05 0"/>
    <parent link="b"/><child link="d"/><axis xyz="1 0 0"/>
    <mimic joint="j_cont" multiplier="2"/><limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>
</robot>
"""

GRAVITY = np.array([1.0, -2.0, -9.0])
FRICTION_SPEED = 0.05


def eqs(kanefmu, urdf, out, *opts):
    out.mkdir(parents=True, exist_ok=True)
    r = subprocess.run([str(kanefmu), "eqs", str(urdf), "-o", str(out), *opts], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    return r


@pytest.fixture(scope="module")
def sink(kanefmu, tmp_path_factory):
    d = tmp_path_factory.mktemp("sink")
    urdf = d / "sink.urdf"
    urdf.write_text(SINK)
    r = eqs(kanefmu, urdf, d / "eqs", "--gravity", ",".join(map(str, GRAVITY)), "--friction-speed",
            str(FRICTION_SPEED), "--pose", "c")
    g = generated.Compiled(generated.compile_model(d / "eqs" / "model.c"))
    model = pin.buildModelFromUrdf(str(urdf))
    model.gravity.linear = GRAVITY
    return g, model, r.stderr


def test_notes_for_limits_and_mimic(sink):
    _, _, err = sink
    assert "warning: joint limits are ignored" in err
    assert "warning: joint 'j-mimic' mimics 'j_cont': modelled as a DOF of its own" in err


def test_sink_matches_pinocchio(sink):
    g, model, _ = sink
    data = model.createData()
    assert sorted(model.names) == sorted(["universe", "free", "j_gen", "j_cont", "j_slide", "j-mimic"])
    sidx = {n: i for i, n in enumerate(g.state_names)}
    iidx = {n: i for i, n in enumerate(g.input_names)}
    oidx = {n: i for i, n in enumerate(g.output_names)}
    assert sorted(iidx) == ["tau_j_cont", "tau_j_gen", "tau_j_mimic", "tau_j_slide"]
    rng = np.random.default_rng(7)
    c = model.inertias[1].lever  # torso's mass center: the floating speeds are its velocity
    worst = worst_pose = 0.0
    for _ in range(20):
        ang = np.array([rng.uniform(-3, 3), rng.uniform(-1.2, 1.2), rng.uniform(-3, 3)])
        R = rx(ang[0]) @ ry(ang[1]) @ rz(ang[2])
        q = pin.neutral(model)
        v = rng.uniform(-1.5, 1.5, model.nv)
        tau = np.zeros(model.nv)
        q[:3] = rng.uniform(-1, 1, 3)
        q[3:7] = pin.Quaternion(R).coeffs()
        x, inp = np.zeros(g.nx), np.zeros(g.ni)
        for k, ax in enumerate("xyz"):
            x[sidx[f"q_free_{ax}"]] = q[k]
            x[sidx[f"q_free_r{ax}"]] = ang[k]
            x[sidx[f"u_free_r{ax}"]] = v[3 + k]
        ut = v[:3] + np.cross(v[3:6], c)
        for k, ax in enumerate("xyz"):
            x[sidx[f"u_free_{ax}"]] = ut[k]
        for n in ["j_gen", "j_cont", "j_slide", "j-mimic"]:
            j = model.joints[model.getJointId(n)]
            d = n.replace("-", "_")
            th = rng.uniform(-3, 3) if n != "j_slide" else rng.uniform(-0.2, 0.2)
            if j.nq == 2:  # Pinocchio's continuous joint: (cos, sin) of the angle
                q[j.idx_q:j.idx_q + 2] = np.cos(th), np.sin(th)
            else:
                q[j.idx_q] = th
            tau[j.idx_v] = rng.uniform(-3, 3)
            x[sidx["q_" + d]], x[sidx["u_" + d]] = th, v[j.idx_v]
            inp[iidx["tau_" + d]] = tau[j.idx_v]
        assert model.damping[model.joints[model.getJointId("j_cont")].idx_v] == 0.2
        tau_eff = tau - model.damping * v - model.friction * v / np.sqrt(v**2 + FRICTION_SPEED**2)
        a = pin.aba(model, data, q, v, tau_eff)
        want = np.zeros(g.nx)
        for n in ["j_gen", "j_cont", "j_slide", "j-mimic"]:
            j = model.joints[model.getJointId(n)]
            d = n.replace("-", "_")
            want[sidx["q_" + d]], want[sidx["u_" + d]] = v[j.idx_v], a[j.idx_v]
        pdot, rates, udot_t = R @ v[:3], euler123_rates(ang, v[3:6]), a[:3] + np.cross(a[3:6], c)
        for k, ax in enumerate("xyz"):
            want[sidx[f"q_free_{ax}"]] = pdot[k]
            want[sidx[f"q_free_r{ax}"]] = rates[k]
            want[sidx[f"u_free_{ax}"]] = udot_t[k]
            want[sidx[f"u_free_r{ax}"]] = a[3 + k]
        got = g.derivatives(0.0, x, inp=inp)
        worst = max(worst, np.max(np.abs(got - want)) / np.max(np.abs(want)))
        # the pose of link c: its origin and axes in N
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        M = data.oMf[model.getFrameId("c")]
        y = g.outputs(0.0, x, inp=inp)
        pos = np.array([y[oidx[f"c_{ax}"]] for ax in "xyz"])
        rot = np.array([[y[oidx[f"c_R{i}{k}"]] for k in (1, 2, 3)] for i in (1, 2, 3)])
        worst_pose = max(worst_pose, np.max(np.abs(pos - M.translation)),
                         np.max(np.abs(rot - M.rotation)))
    print(f"sink: max relative error {worst:.2e}, pose {worst_pose:.2e}")
    assert worst <= 1e-10
    assert worst_pose <= 1e-12


def ops(kanefmu, tmp_path, text, *opts):
    tmp_path.mkdir(parents=True, exist_ok=True)
    urdf = tmp_path / "r.urdf"
    urdf.write_text(text)
    out = tmp_path / ("eqs" + "".join(re.sub(r"\W", "", o) for o in opts))
    eqs(kanefmu, urdf, out, "-q", *opts)
    listing = (out / "equations.txt").read_text()
    m = re.search(r"(\d+) adds, (\d+) multiplies", listing)
    # the code without the lines naming the file (its path and the GUID made from it)
    code = "\n".join(l for l in (out / "model.c").read_text().splitlines()
                     if "r.urdf" not in l and "guid" not in l.lower())
    return code, int(m.group(1)) + int(m.group(2))


ARM = """<?xml version="1.0"?>
<robot name="arm">
  <link name="l0"/>
""" + "".join(f"""  <link name="l{k}">{inertial(1, "0.1 0 0.02", "0 0 0", (0.01, 0.02, 0.015, 0, 0, 0))}</link>
  <joint name="j{k}" type="revolute"><origin xyz="0 0.1 0.3" rpy="{{r{k}}}"/>
    <parent link="l{k - 1}"/><child link="l{k}"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
""" for k in (1, 2, 3, 4)) + "</robot>\n"


def test_near_multiples_of_half_pi_are_rounded(kanefmu, tmp_path):
    four_digits = ARM.format(r1="1.5708 0 0", r2="0 -1.5708 0", r3="3.1416 0 0", r4="0 0 4.7124")
    exact = ARM.format(r1=f"{np.pi / 2} 0 0", r2=f"0 {-np.pi / 2} 0", r3=f"{np.pi} 0 0",
                       r4=f"0 0 {3 * np.pi / 2}")
    c_snap, n_snap = ops(kanefmu, tmp_path / "a", four_digits)
    c_raw, n_raw = ops(kanefmu, tmp_path / "b", four_digits, "--snap", "0")
    c_exact, n_exact = ops(kanefmu, tmp_path / "c", exact)
    # rounded: the equations of the exact angles, with fewer operations than the residues leave
    assert n_snap < n_raw, (n_snap, n_raw)
    assert n_snap == n_exact
    assert c_snap == c_exact


def test_other_angles_leave_the_equations_unchanged(kanefmu, tmp_path):
    text = ARM.format(r1="0.5 0 0", r2="0 -1.2 0", r3="1.5 0 0.3", r4="0 0 1.57")
    c_default, _ = ops(kanefmu, tmp_path / "a", text)
    c_off, _ = ops(kanefmu, tmp_path / "b", text, "--snap", "0")
    assert c_default == c_off


def test_the_converted_model_reads_back_to_the_same_code(kanefmu, tmp_path):
    """eqs of a URDF file writes the model it became (model.xml); that model gives the same code."""
    text = ARM.format(r1="0.5 0 0", r2="0 -1.2 0", r3="1.5708 0 0.3", r4="0 0 1.57")
    urdf = tmp_path / "r.urdf"
    urdf.write_text(text)
    eqs(kanefmu, urdf, tmp_path / "a", "-q")
    xml = tmp_path / "r.xml"
    xml.write_text((tmp_path / "a" / "model.xml").read_text())
    eqs(kanefmu, xml, tmp_path / "b", "-q")
    strip = lambda p: [l for l in p.read_text().splitlines() if "r.urdf" not in l and "r.xml" not in l  # noqa: E731
                       and "guid" not in l.lower()]
    assert strip(tmp_path / "a" / "model.c") == strip(tmp_path / "b" / "model.c")
