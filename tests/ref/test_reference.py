"""The reference (tests/ref/) against analytic facts, so that generated code can be judged by it.

Every expected value here is computed independently of tests/ref/dynamics.py: closed-form
equations of motion, conservation laws, the paper's printed kinematical equations (Eqs. 24, 29,
Table 4), or derivatives of positions and rotations by complex step.
"""

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import ref
from ref.sampling import random_state

MODELS = Path(__file__).resolve().parents[2] / "models"


def load(text, p=None):
    return ref.Reference(ref.read_string(text), p)


def rel_err(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b)))


# --- closed-form systems ------------------------------------------------------------------

def test_simple_pendulum():
    r = ref.load(MODELS / "pendulum" / "pendulum.xml")
    m, L, g = r.p
    rng = np.random.default_rng(0)
    for _ in range(20):
        q, u, T = rng.uniform(-3, 3), rng.uniform(-5, 5), rng.uniform(-2, 2)
        dx = r.derivatives(0.0, [q, u], [T])
        assert dx[0] == u
        assert dx[1] == pytest.approx(-g / L * np.sin(q) + T / (m * L * L), rel=1e-13, abs=1e-13)
        y = r.outputs(0.0, [q, u], [T])
        assert y == pytest.approx([q, u, -L * np.sin(q)], rel=1e-14, abs=1e-15)


DOUBLE_PLANAR = """
<model name="dp">
  <parameter name="m1" value="1.3"/> <parameter name="m2" value="0.7"/>
  <parameter name="c1" value="0.4"/> <parameter name="c2" value="0.35"/>
  <parameter name="L1" value="0.9"/>
  <parameter name="J1" value="0.05"/> <parameter name="J2" value="0.02"/>
  <parameter name="g" value="9.81"/>
  <gravity vector="-g*N.z"/>
  <body name="a" parent="N" mass="m1" cm="0, 0, -c1" inertia="0.3, J1, 0.2, 0, 0, 0">
    <rotation dofs="t1" axes="2"/>
  </body>
  <body name="b" parent="a" mass="m2" cm="0, 0, -c2" inertia="0.1, J2, 0.4, 0, 0, 0"
        joint="0, 0, -L1">
    <rotation dofs="t2" axes="2"/>
  </body>
</model>"""


def test_double_planar_pendulum():
    """Textbook Lagrange equations in absolute angles th1 = q1, th2 = q1 + q2."""
    r = load(DOUBLE_PLANAR)
    m1, m2, c1, c2, L1, J1, J2, g = r.p
    rng = np.random.default_rng(1)
    for _ in range(20):
        q1, q2, w1, w2 = rng.uniform(-2, 2, 4)
        th1, th2, d1, d2 = q1, q1 + q2, w1, w1 + w2
        M = np.array([[m1 * c1**2 + J1 + m2 * L1**2, m2 * L1 * c2 * np.cos(th1 - th2)],
                      [m2 * L1 * c2 * np.cos(th1 - th2), m2 * c2**2 + J2]])
        s12 = np.sin(th1 - th2)
        rhs = -np.array([m2 * L1 * c2 * s12 * d2**2 + (m1 * c1 + m2 * L1) * g * np.sin(th1),
                         -m2 * L1 * c2 * s12 * d1**2 + m2 * c2 * g * np.sin(th2)])
        dd1, dd2 = np.linalg.solve(M, rhs)
        dx = r.derivatives(0.0, [q1, q2, w1, w2])
        assert rel_err(dx, [w1, w2, dd1, dd2 - dd1]) < 1e-13


SLIDER = """
<model name="slider">
  <parameter name="m" value="2"/> <parameter name="k" value="50"/>
  <parameter name="c" value="3"/> <parameter name="L0" value="0.8"/>
  <point name="anchor" body="N" at="0, 0, 0"/>
  <body name="s" parent="N" mass="m" cm="0.1, 0, 0">
    <translation dof="x" direction="N.x + N.y + N.z"/>
  </body>
  <point name="hook" body="s" at="0, 0, 0"/>
  <lineforce name="spring" point1="anchor" point2="hook"
             magnitude="k*(length - L0) + c*length_rate"/>
</model>"""


def test_lineforce_spring_damper():
    """A tension k (l - l0) + c l' on a slider: m x'' = -k (x - l0) - c x' (x > 0)."""
    r = load(SLIDER)
    m, k, c, L0 = r.p
    for x, v in [(1.0, 0.0), (0.3, -2.0), (2.5, 1.7)]:
        dx = r.derivatives(0.0, [x, v])
        assert dx[0] == v
        assert dx[1] == pytest.approx((-k * (x - L0) - c * v) / m, rel=1e-14)


FREE = """
<model name="free">
  <parameter name="g" value="9.81"/>
  {gravity}
  <body name="B" parent="N" mass="3.5" cm="{cm}" inertia="2.1, 3.2, 4.3, 0.31, -0.17, 0.23">
    {trans}
    <rotation dofs="a b c" axes="{axes}"/>
  </body>
  {child}
</model>"""

TRANS = """<translation dof="x" direction="N.x"/>
    <translation dof="y" direction="N.y"/>
    <translation dof="z" direction="N.z"/>"""

ROTOR = """<body name="R" parent="B" mass="1.2" cm="0, 0, 0.3" inertia="0.2, 0.2, 0.5, 0, 0, 0"
     joint="0.1, -0.2, 0.4"><rotation dofs="s" axes="3"/></body>"""


def free_body(axes="1 2 3", cm="0, 0, 0", trans="", gravity="", child=""):
    return load(FREE.format(axes=axes, cm=cm, trans=trans, gravity=gravity, child=child))


@pytest.mark.parametrize("axes", ["1 2 3", "3 1 3", "2 3 1", "3 2 1"])
def test_torque_free_euler_equations(axes):
    """u are body-axis angular velocity components, so I w' = -w x I w in body axes."""
    r = free_body(axes)
    inertia = r.bodies[0].inertia
    rng = np.random.default_rng(2)
    for _ in range(10):
        x = random_state(r, rng, 1.0, 2.0)
        w = x[3:]
        expected = np.linalg.solve(inertia, -np.cross(w, inertia @ w))
        assert rel_err(r.derivatives(0.0, x)[3:], expected) < 1e-13


def test_free_rigid_body_conservation():
    """Integrating the reference: angular momentum (in N) and energy stay constant."""
    r = free_body("1 2 3")
    x0 = np.array([0.1, -0.2, 0.3, 0.9, -0.4, 1.3])
    sol = solve_ivp(lambda t, x: r.derivatives(t, x), (0.0, 20.0), x0, method="DOP853",
                    rtol=1e-12, atol=1e-12, dense_output=False, t_eval=np.linspace(0, 20, 41))
    assert sol.success
    _, H0 = r.momentum(x0)
    E0 = r.kinetic_energy(x0)
    dH = max(np.linalg.norm(r.momentum(x)[1] - H0) for x in sol.y.T) / np.linalg.norm(H0)
    dE = max(abs(r.kinetic_energy(x) - E0) for x in sol.y.T) / E0
    # the body tumbles: the attitude angles move far from the start
    assert np.ptp(sol.y[0]) > 0.5
    assert dH < 1e-10
    assert dE < 1e-10


def test_free_fall_six_dof():
    """3 translations + 3 rotations under gravity only: the speeds are body-axis components of
    the mass center velocity and of the angular velocity, so u'_k = g.b_k + v.(w x b_k) and
    the rotation speeds follow the torque-free Euler equations."""
    r = free_body("1 2 3", cm="0.2, -0.1, 0.3", trans=TRANS, gravity='<gravity vector="-g*N.z"/>')
    inertia = r.bodies[0].inertia
    g = np.array([0, 0, -9.81])
    rng = np.random.default_rng(3)
    for _ in range(10):
        x = np.concatenate([rng.uniform(-1, 1, 6), rng.uniform(-2, 2, 6)])
        R = r.frames(x[:6])[0][0]
        v_body, w = x[6:9], x[9:]       # components in b1, b2, b3
        expected_t = R.T @ g + np.cross(v_body, w)  # v.(w x b_k) = (v x w)_k
        expected_r = np.linalg.solve(inertia, -np.cross(w, inertia @ w))
        dx = r.derivatives(0.0, x)
        assert rel_err(dx[6:9], expected_t) < 1e-13
        assert rel_err(dx[9:], expected_r) < 1e-13


def test_free_fall_composite_mass_center():
    """With a rotor whose mass center is on its axis (a fixed child), the translational speeds
    are those of the mass center of bus + rotor: in free fall it accelerates at exactly g,
    whatever the rotor and bus do."""
    r = free_body("1 2 3", cm="0.2, -0.1, 0.3", trans=TRANS, gravity='<gravity vector="-g*N.z"/>',
                  child=ROTOR)
    assert r.bodies[1].fixed and r.bodies[0].cmass == pytest.approx(3.5 + 1.2)
    g = np.array([0, 0, -9.81])
    rng = np.random.default_rng(4)
    for _ in range(10):
        x = np.concatenate([rng.uniform(-1, 1, 7), rng.uniform(-2, 2, 7)])
        R = r.frames(x[:7])[0][0]
        v_body, w = x[7:10], x[10:13]
        dx = r.derivatives(0.0, x, [])
        assert rel_err(dx[7:10], R.T @ g + np.cross(v_body, w)) < 1e-13


# --- speed definitions --------------------------------------------------------------------

def _cs_derivative(f, q, qd, h=1e-30):
    return f(np.asarray(q) + 1j * h * np.asarray(qd)).imag / h


def check_speed_definitions(r, rng, n_states=10):
    """u from q' matches the definitions, computed from positions and rotation matrices alone;
    q' from u inverts it."""
    n = r.n
    for _ in range(n_states):
        q = rng.uniform(-1, 1, n)
        qd = rng.uniform(-2, 2, n)
        u = r.speeds(q, qd)
        R = r.frames(q)[0]
        Rdot = np.array([_cs_derivative(lambda z: r.frames(z)[0][i], q, qd) for i in range(r.nb)])
        for i, (kind, b, k) in enumerate(r.kind):
            if kind == "qd":
                assert u[i] == qd[i]
            elif kind == "rot3":
                Wx = Rdot[b] @ R[b].T   # skew(omega) in N
                omega = np.array([Wx[2, 1], Wx[0, 2], Wx[1, 0]])
                assert u[i] == pytest.approx(omega @ R[b][:, k], rel=1e-13, abs=1e-13)
            else:
                ccm = r.bodies[b].ccm

                def pc(z, b=b, ccm=ccm):
                    R_, r_, _ = r.frames(z)
                    return r_[b] + R_[b] @ ccm
                vc = _cs_derivative(pc, q, qd)
                assert u[i] == pytest.approx(vc @ R[b][:, k], rel=1e-13, abs=1e-13)
        assert rel_err(r.qdot(q, u), qd) < 1e-12


def test_speed_definitions_satellite():
    check_speed_definitions(ref.load(MODELS / "satellite" / "satellite.xml"),
                            np.random.default_rng(5))


def test_speed_definitions_free_body_with_rotor():
    r = free_body("3 1 2", cm="0.2, -0.1, 0.3", trans=TRANS, child=ROTOR)
    check_speed_definitions(r, np.random.default_rng(6))


def test_paper_kinematical_equations():
    """The satellite bus: paper Eq. (29) (1-2-3 rotations) and Eq. (24) (translations with the
    composite mass center (0, 0, -P1), P1 = L2 MC / (MB + MC))."""
    r = ref.load(MODELS / "satellite" / "satellite.xml")
    pm = r.pmap
    # the clock mass center is L2 = LCz - hC below the bus mass center
    P1 = (pm["LCz"] - pm["hC"]) * pm["mC"] / (pm["mB"] + pm["mC"])
    rng = np.random.default_rng(7)
    for _ in range(10):
        x = rng.uniform(-1, 1, 20)
        q, u = x[:10], x[10:]
        C = {i: np.cos(q[i - 1]) for i in range(4, 7)}
        S = {i: np.sin(q[i - 1]) for i in range(4, 7)}
        u1, u2, u3, u4, u5, u6 = u[:6]
        q4d = (u4 * C[6] - u5 * S[6]) / C[5]
        q5d = u5 * C[6] + u4 * S[6]
        q6d = u6 - q4d * S[5]
        Z1, Z2 = P1 * u5 + u1, P1 * u4 - u2
        q1d = C[5] * (Z1 * C[6] + Z2 * S[6]) + u3 * S[5]
        q2d = -(Z2 * (C[6] * C[4] - S[6] * S[4] * S[5]) - Z1 * (C[6] * S[5] * S[4] + C[4] * S[6])
                + u3 * C[5] * S[4])
        q3d = u3 * C[5] * C[4] + Z1 * (-C[6] * C[4] * S[5] + S[6] * S[4]) \
            - Z2 * (C[4] * S[5] * S[6] + C[6] * S[4])
        expected = [q1d, q2d, q3d, q4d, q5d, q6d, *u[6:]]
        assert rel_err(r.qdot(q, u), expected) < 1e-13


# Table 4: second rotation axis in the basis of B, for (i3, i2) -> (coefficient, axis) pairs,
# with C3, S3 the cosine and sine of the third angle
TABLE4 = {(1, 2): [("C", 2), ("-S", 3)], (1, 3): [("S", 2), ("C", 3)],
          (2, 1): [("C", 1), ("S", 3)], (2, 3): [("-S", 1), ("C", 3)],
          (3, 1): [("C", 1), ("-S", 2)], (3, 2): [("S", 1), ("C", 2)]}


@pytest.mark.parametrize("i2, i3", [(2, 1), (3, 1), (1, 2), (3, 2), (1, 3), (2, 3)])
def test_table4_second_rotation_axis(i2, i3):
    i1 = i3 if i3 != i2 else 1  # any first axis other than i2 works; take i1 = i3 (Euler type)
    r = free_body(f"{i1} {i2} {i3}")
    rng = np.random.default_rng(8)
    for _ in range(5):
        q = rng.uniform(-1, 1, 3)
        R, _, S = r.frames(q)
        c3, s3 = np.cos(q[2]), np.sin(q[2])
        coef = {"C": c3, "S": s3, "-S": -s3}
        expected = sum(coef[c] * R[0][:, a - 1] for c, a in TABLE4[(i3, i2)])
        assert np.allclose(S[1, :3], expected, rtol=0, atol=1e-15)
        assert np.allclose(S[0, :3], r.bodies[0].R0[:, i1 - 1], atol=1e-15)  # d_rot, fixed in N
        assert np.allclose(S[2, :3], R[0][:, i3 - 1], atol=1e-15)            # b_i3


def test_table3_nominal_axes():
    rng = np.random.default_rng(9)
    for i1 in range(3):
        assert np.array_equal(ref.nominal_axes(i1, np.eye(3)[i1], np.eye(3)[(i1 + 1) % 3]),
                              np.eye(3))
        for _ in range(5):
            d_rot, d_ref = rng.normal(size=3), rng.normal(size=3)
            B = ref.nominal_axes(i1, d_rot, d_ref)
            assert np.allclose(B.T @ B, np.eye(3), atol=1e-15) and np.linalg.det(B) > 0
            assert np.allclose(B[:, i1], d_rot / np.linalg.norm(d_rot), atol=1e-15)
            k = (i1 + 2) % 3
            c = np.cross(d_rot, d_ref)
            assert np.allclose(B[:, k], c / np.linalg.norm(c), atol=1e-15)
            # d_ref lies in the plane of b_i1 and b_(i1 mod 3 + 1), on the positive side
            assert abs(d_ref @ B[:, k]) < 1e-14 and d_ref @ B[:, (i1 + 1) % 3] > 0


def test_camera_axes():
    """satellite.xml: camera rot = -clock.x, ref = -clock.y gives d = (-c1, -c2, c3)."""
    r = ref.load(MODELS / "satellite" / "satellite.xml")
    assert np.array_equal(r.bodies[r.body_index["camera"]].R0, np.diag([-1.0, -1.0, 1.0]))


# --- both routes to u' agree, on every shipped model ------------------------------------

def shipped_models():
    return sorted(MODELS.glob("*/*.xml"))


@pytest.mark.parametrize("path", shipped_models(), ids=lambda p: p.stem)
def test_udot_complex_step_matches_analytic(path):
    r = ref.load(path)
    rng = np.random.default_rng(10)
    for _ in range(10):
        x = random_state(r, rng, 1.0, 2.0)
        inp = rng.uniform(-1, 1, len(r.input_start))
        dx = r.derivatives(0.3, x, inp)
        ua = r.udot_analytic(0.3, x, inp)
        assert rel_err(dx[r.n:], ua) < 1e-11


def test_internal_torques_conserve_momentum():
    """Satellite with both motors driven and the flexures damped: all torques are internal, so
    linear and angular momentum stay constant while the energy changes."""
    r = ref.load(MODELS / "satellite" / "satellite.xml")
    rng = np.random.default_rng(11)
    x0 = np.concatenate([rng.uniform(-0.5, 0.5, 10), rng.uniform(-0.5, 0.5, 10)])
    inp = np.array([3.0, -2.0])
    sol = solve_ivp(lambda t, x: r.derivatives(t, x, inp), (0.0, 2.0), x0, method="DOP853",
                    rtol=1e-12, atol=1e-12, t_eval=[0.5, 1.0, 2.0])
    assert sol.success
    P0, H0 = r.momentum(x0)
    for x in sol.y.T:
        P, H = r.momentum(x)
        assert np.linalg.norm(P - P0) < 1e-9 * np.linalg.norm(P0)
        assert np.linalg.norm(H - H0) < 1e-9 * np.linalg.norm(H0)
    assert abs(r.kinetic_energy(sol.y[:, -1]) - r.kinetic_energy(x0)) > 1e-3


FORCE_REACTION = """
<model name="fr">
  <input name="F"/>
  <body name="A" parent="N" mass="2" cm="0.1, 0.2, 0" inertia="1, 2, 3, 0.1, 0, 0">
    <translation dof="x" direction="N.x"/> <translation dof="y" direction="N.y"/>
    <translation dof="z" direction="N.z"/> <rotation dofs="a b c" axes="3 1 2"/>
  </body>
  <body name="B" parent="A" mass="1" cm="0.5, 0, 0" inertia="0.1, 0.2, 0.3, 0, 0, 0.05"
        joint="0.3, 0, 0">
    <rotation dofs="s" axes="2"/>
  </body>
  <point name="P" body="B" at="0.4, 0.1, -0.2"/>
  <force name="push" body="B" point="P" vector="F*(A.x + 2*B.z) + q_s*N.y" reaction="A"/>
</model>"""


def test_force_with_reaction_is_internal():
    """A force with its reaction on the other body at the same place changes no momentum: the
    rate of change of (linear, angular) momentum from the dynamics is zero."""
    r = load(FORCE_REACTION)
    rng = np.random.default_rng(12)
    for _ in range(5):
        x = np.concatenate([rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7)])
        dx = r.derivatives(0.0, x, [2.5])
        h = 1e-30
        # d/dt of the momenta along the motion, by complex step on the state (q, u)
        xc = x + 1j * h * dx

        def momenta(z):
            q, u = z[:7], z[7:]
            fr = r.frames(q)
            qd = np.linalg.solve(r.speed_matrix(q, fr), u)
            V = r.velocities(fr[2], qd)
            tot = np.zeros(6, complex)
            for i in range(r.nb):
                b = r.bodies[i]
                c = fr[1][i] + fr[0][i] @ b.cm
                vc = V[i][3:] + np.cross(V[i][:3], c)
                Ic = fr[0][i] @ b.inertia @ fr[0][i].T
                tot[3:] += b.mass * vc
                tot[:3] += Ic @ V[i][:3] + np.cross(c, b.mass * vc)
            return tot
        rate = momenta(xc).imag / h
        assert np.max(np.abs(rate)) < 1e-12


# --- reader errors --------------------------------------------------------------------------

@pytest.mark.parametrize("text", [
    '<model name="a"><body name="b" parent="c"/></model>',                   # parent unknown
    '<model name="a"><body name="b" parent="N"><rotation dofs="p q" axes="1 2"/></body></model>',
    '<model name="a"><body name="b" parent="N"><rotation dofs="p" axes="4"/></body></model>',
    '<model name="a"><widget/></model>',
    '<model name="a"><body name="b" parent="N" colour="red"/></model>',
    '<model name="a"><parameter name="k" value="1"/><input name="k"/></model>',
    '<model name="a"><body name="b" parent="N"/><moment name="m" body="N" vector="N.x"/></model>',
    '<model name="a"><body name="b" parent="N"/><body name="c" parent="N"/>'
    '<force name="f" body="b" point="c.origin" vector="N.x"/></model>',      # point not on body
    '<model name="a"><small names="q_nothing"/></model>',
])
def test_reader_errors(text):
    with pytest.raises(ref.ModelError):
        ref.read_string(text)


def test_direction_must_be_fixed_in_parent():
    text = """<model name="a"><body name="b" parent="N"><rotation dofs="p" axes="1"/></body>
      <body name="c" parent="b"><translation dof="s" direction="N.x"/></body></model>"""
    with pytest.raises(ref.ModelError):
        ref.Reference(ref.read_string(text))


@pytest.mark.parametrize("text", [
    # a name used twice across kinds (one namespace)
    '<model name="a"><parameter name="b" value="1"/><body name="b" parent="N"/></model>',
    '<model name="a"><body name="b" parent="N"/><output name="b" value="1"/></model>',
    '<model name="a"><parameter name="t" value="1"/></model>',                # reserved
    '<model name="a"><body name="b" parent="N"><rotation dofs="p" axes="1"/></body>'
    '<initial name="q_p" value="1"/><initial name="q_p" value="2"/></model>',
    '<model name="a"><initial name="q_nothing" value="1"/></model>',
])
def test_reader_errors_names(text):
    with pytest.raises(ref.ModelError):
        ref.read_string(text)


@pytest.mark.parametrize("body", [
    '<body name="b" parent="N" mass="-1"/>',
    '<body name="b" parent="N" mass="1" inertia="1, 1, 1, 2, 0, 0"/>',          # not PSD
    '<body name="b" parent="N"><translation dof="s" direction="N.x"/>'
    '<translation dof="r" direction="2*N.x"/></body>',                          # dependent
    '<body name="b" parent="N"><rotation dofs="p" axes="1" rot="N.x" ref="-N.x"/></body>',
    '<body name="b" parent="N"><rotation dofs="p" axes="1" rot="b.x"/></body>',  # own axes
])
def test_joint_data_errors(body):
    with pytest.raises(ref.ModelError):
        ref.Reference(ref.read_string(f'<model name="a">{body}</model>'))


def test_parallel_frames_and_start_values():
    """Directions may use any frame parallel to the parent's (joined without rotations);
    <initial> sets start values with the parameters' values."""
    text = """<model name="a"><parameter name="k" value="2"/>
      <body name="s" parent="N" mass="1"><translation dof="x" direction="N.x"/></body>
      <body name="c" parent="s" mass="1"><rotation dofs="p" axes="1" rot="N.y" ref="s.z"/></body>
      <initial name="q_p" value="k/4"/> <initial name="u_x" value="-k"/></model>"""
    r = ref.Reference(ref.read_string(text))
    assert np.array_equal(r.bodies[1].R0[:, 0], [0, 1, 0])
    assert np.array_equal(r.x_start, [0.0, 0.5, -2.0, 0.0])
    for m in sorted(MODELS.glob("*/*.xml")):  # every shipped start value is read
        rr = ref.load(m)
        assert rr.x_start.shape == (rr.nx,)
