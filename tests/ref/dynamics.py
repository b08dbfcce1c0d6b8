"""The numerical reference: state derivatives of a model file by spatial-vector Newton-Euler.

Method (independent of the generator's Kane/Sayers recursion and symbolic engine):

* Every joint is a chain of elementary 1-DOF joints (translations along directions fixed in the
  parent, then body-fixed rotations about the intermediate frames' axes), each with a motion
  vector S_j (6-vector [angular; linear at N's origin], N coordinates).
* Dynamics in the coordinate derivatives q': recursive Newton-Euler in N coordinates (bias
  forces C with q'' = 0, gravity as a base acceleration, every applied force and moment as an
  external spatial force on its body), the composite-rigid-body algorithm for the joint-space
  mass matrix M, then q'' = -M^-1 C.  Real bodies only: no lumping of inertia.
* The speeds are the formalism's (docs/model-format.md, paper "Speed Variables"): u = W(q) q'
  with W built from the motion vectors; q' = W^-1 u, and u' = W q'' + (dW/dt) q', the last
  term by complex-step differentiation of W along q' (exact to rounding: no subtraction).
  `udot_analytic` computes u' a second way (alpha . b_k, and a . b_k + v . (omega x b_k)) for
  the self-tests.
* A joint with Euler parameters (coordinates="euler") has the same speeds; its state holds four
  parameters e in place of the three angles. The reference takes the angles of e (scipy's
  Rotation, which normalises e), computes the angle model's derivatives, and gives e' as the
  time derivative of the parameters of those angles (the product of the three axis rotations,
  by complex step along the angle rates), scaled by |e| and signed as e: the generated e' is
  linear in e, and the attitude that of e/|e|.
"""

import numpy as np

from . import expr as ex
from .model import ModelError

_EYE = np.eye(3)
_CS_STEP = 1e-30  # complex step; any tiny h gives the same derivative to rounding


def _cross(a, b):
    """a x b over the last axis (np.cross is slow on 3-vectors)."""
    if a.ndim == 1 and b.ndim == 1:
        return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                         a[0] * b[1] - a[1] * b[0]])
    a, b = np.broadcast_arrays(a, b)
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _skew(c):
    z = 0.0 * c[0]
    return np.array([[z, -c[2], c[1]], [c[2], z, -c[0]], [-c[1], c[0], z]])


def _rotm(axis, angle):
    """Columns = the axes of a frame rotated by `angle` about its own axis `axis` (0..2)."""
    c, s = np.cos(angle), np.sin(angle)
    z, o = 0.0 * c, 1.0 + 0.0 * c
    if axis == 0:
        return np.array([[o, z, z], [z, c, -s], [z, s, c]])
    if axis == 1:
        return np.array([[c, z, s], [z, o, z], [-s, z, c]])
    return np.array([[c, -s, z], [s, c, z], [z, z, o]])


def quat_mul(a, b):
    """Hamilton product of quaternions (scalar first); complex entries allowed."""
    return np.array([a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                     a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                     a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                     a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]])


def quat_from_angles(axes, q):
    """Euler parameters (scalar first) of rotations by q[k] about the successive body axes
    axes[k] (0-based): the frame _rotm(a1, q1) @ _rotm(a2, q2) @ _rotm(a3, q3)."""
    e = np.array([1.0, 0.0, 0.0, 0.0], dtype=np.result_type(np.asarray(q), float))
    for a, qk in zip(axes, q):
        r = np.zeros(4, e.dtype)
        r[0], r[1 + a] = np.cos(qk / 2), np.sin(qk / 2)
        e = quat_mul(e, r)
    return e


def angles_from_quat(axes, e):
    """The angles of the sequence `axes` (0-based) of the attitude e/|e| (scipy's Rotation;
    the middle angle in [-pi/2, pi/2] for i j k, in [0, pi] for i j i)."""
    from scipy.spatial.transform import Rotation
    seq = "".join("XYZ"[a] for a in axes)
    return Rotation.from_quat([e[1], e[2], e[3], e[0]]).as_euler(seq)


def _crm(v, m):
    """Motion cross product v x m."""
    w, vl = v[:3], v[3:]
    return np.concatenate([_cross(w, m[:3]), _cross(w, m[3:]) + _cross(vl, m[:3])])


def _crf(v, f):
    """Force cross product v x* f."""
    w, vl = v[:3], v[3:]
    return np.concatenate([_cross(w, f[:3]) + _cross(vl, f[3:]), _cross(w, f[3:])])


def _unit(v, what):
    n = np.sqrt(v @ v)
    if not n > 0:
        raise ModelError(f"{what} is a zero vector")
    return v / n


def nominal_axes(i1, d_rot, d_ref):
    """Paper Table 3: columns b1, b2, b3 (parent coordinates) in the nominal configuration.
    d_rot and d_rot x d_ref are normalised, so d_ref need only not be parallel to d_rot."""
    i, j, k = i1, (i1 + 1) % 3, (i1 + 2) % 3
    b = [None] * 3
    b[i] = _unit(np.asarray(d_rot, float), "rot")
    b[k] = _unit(_cross(b[i], np.asarray(d_ref, float)), "rot x ref")
    b[j] = _cross(b[k], b[i])
    return np.column_stack(b)


class _ConstEnv:
    """Names available in parameter-only expressions; with `frames`, also the unit vectors of
    those frames, whose axes are all parallel to the frame the vector is expressed in."""

    def __init__(self, pmap, frames=(), what=""):
        self.pmap, self.frames, self.what = pmap, set(frames), what

    def name(self, text):
        if text in self.pmap:
            return self.pmap[text]
        head, _, ax = text.rpartition(".")
        if head in self.frames and ax in ("x", "y", "z"):
            return _EYE["xyz".index(ax)].copy()
        allowed = "parameters" + (f" and unit vectors of {sorted(self.frames)}" if self.frames
                                  else "")
        raise ModelError(f"{self.what}: {text!r} is not allowed here (only {allowed})")

    def pos(self, p):
        raise ModelError(f"{self.what}: pos() in a constant")

    vel = angvel = pos


def _const(tree, pmap, what):
    v = ex.compile_expr(tree)(_ConstEnv(pmap, (), what))
    if ex.is_vec(v):
        raise ModelError(f"{what}: a scalar is needed")
    return float(v)


def _const_vec(tree, pmap, frames, what):
    v = ex.compile_expr(tree)(_ConstEnv(pmap, frames, what))
    if not ex.is_vec(v):
        raise ModelError(f"{what}: a vector is needed")
    return np.asarray(v, float)


def param_defaults(model):
    """Parameter values as the file gives them (each may use earlier parameters)."""
    pmap = {}
    for p in model.params:
        pmap[p.name] = _const(p.expr, pmap, f"parameter {p.name}")
    return np.array([pmap[p.name] for p in model.params])


class _Body:
    pass


class _StateEnv:
    """Names and kinematic functions at one state."""

    def __init__(self, ref, t, q, qd, u, inp, R, r, V, local=None, coords=None):
        self.ref, self.t, self.q, self.qd, self.u, self.inp = ref, t, q, qd, u, inp
        self.R, self.r, self.V, self.local = R, r, V, local or {}
        self.coords = coords  # the state's coordinates (Euler parameters among them)

    def name(self, text):
        ref = self.ref
        if text in self.local:
            return self.local[text]
        if text == "t":
            return self.t
        if text in ref.pmap:
            return ref.pmap[text]
        if text in ref.input_index:
            return self.inp[ref.input_index[text]]
        if text in ref.euler_index and self.coords is not None:
            return self.coords[ref.euler_index[text]]
        if text[:2] in ("q_", "u_") and text[2:] in ref.dof_index:
            i = ref.dof_index[text[2:]]
            return self.q[i] if text[0] == "q" else self.u[i]
        if "." in text:
            head, tail = text.rsplit(".", 1)
            if tail in ("x", "y", "z") and (head == "N" or head in ref.body_index):
                k = "xyz".index(tail)
                return _EYE[k].copy() if head == "N" else self.R[ref.body_index[head]][:, k].copy()
        if text in ref.points or text.endswith(".origin") or text.endswith(".cm"):
            return ref.point(text)
        if text == "N" or text in ref.body_index:
            return ex.BodyRef(text, -1 if text == "N" else ref.body_index[text])
        raise ModelError(f"unknown name {text!r}")

    def pos(self, p):
        if p.body < 0:
            return p.at.copy()
        return self.r[p.body] + self.R[p.body] @ p.at

    def vel(self, p):
        if p.body < 0:
            return np.zeros(3)
        V = self.V[p.body]
        return V[3:] + _cross(V[:3], self.pos(p))

    def angvel(self, b):
        return np.zeros(3) if b.body < 0 else self.V[b.body][:3].copy()

    def kinetic(self):
        """1/2 V^T I V summed over the bodies (spatial velocities and inertias in N)."""
        ref = self.ref
        return sum(0.5 * self.V[i] @ ref.spatial_inertia(i, self.R, self.r) @ self.V[i]
                   for i in range(ref.nb))

    def gravity_potential(self):
        ref = self.ref
        return -sum(b.mass * (ref.g @ (self.r[i] + self.R[i] @ b.cm))
                    for i, b in enumerate(ref.bodies))


class Reference:
    """The reference for one model at one parameter vector p (file order; default: the file's
    values)."""

    def __init__(self, model, p=None):
        self.model = model
        m = model
        self.n = len(m.dofs)
        self.p = param_defaults(m) if p is None else np.asarray(p, float).copy()
        if len(self.p) != len(m.params):
            raise ValueError("wrong number of parameters")
        self.pmap = {pp.name: float(v) for pp, v in zip(m.params, self.p)}
        self.input_index = {inp.name: i for i, inp in enumerate(m.inputs)}
        self.input_start = np.array([inp.start for inp in m.inputs], float)
        self.dof_index = {d.name: i for i, d in enumerate(m.dofs)}
        self.body_index = {b.name: i for i, b in enumerate(m.bodies)}
        self.points = m.points
        self._point_cache = {}
        self.nb = len(m.bodies)
        self._orientation_roots()
        self.bodies = []
        for i, b in enumerate(m.bodies):
            self.bodies.append(self._body_constants(i, b))
        g = np.zeros(3)
        if m.gravity is not None:
            g = _const_vec(m.gravity, self.pmap, self._parallel(-1, None), "gravity")
        self.g = g
        self._composites()
        self._speed_kinds()
        self._coordinates()
        # start values: <initial>, evaluated with the parameters, else 0 (angles of Euler joints)
        names = self.angle_state_names()
        xa = np.zeros(2 * self.n)
        for sname, tree in m.initial:
            xa[names.index(sname)] = _const(tree, self.pmap, f"initial {sname}")
        self.x_start = self.from_angles(xa)
        self.loads = [(ld, ex.compile_expr(ld.expr)) for ld in m.loads]
        self._outputs = [(o.name, ex.compile_expr(o.expr)) for o in m.outputs]
        for ld in m.loads:  # resolve points now, so errors show at construction
            if ld.point:
                self.point(ld.point)
            if ld.point2:
                self.point(ld.point2)

    # --- coordinates: angles, or Euler parameters ------------------------------------------

    def _coordinates(self):
        """The state's coordinates in the generator's order: one per dof, the four Euler
        parameters q_<body>_e0..e3 in place of an Euler joint's three angles."""
        m = self.model
        self.euler = [i for i, b in enumerate(m.bodies) if b.euler]
        self.coord_names, self.coord_of, self.euler_coords = [], [], {}
        for i, d in enumerate(m.dofs):
            b = m.bodies[d.body]
            if b.euler and d.rotation:
                if d.slot == 0:
                    self.euler_coords[d.body] = list(range(len(self.coord_names),
                                                           len(self.coord_names) + 4))
                    for k in range(4):
                        self.coord_names.append(f"q_{b.name}_e{k}")
                        self.coord_of.append(None)
            else:
                self.coord_names.append(f"q_{d.name}")
                self.coord_of.append(i)
        self.euler_index = {nm: k for k, nm in enumerate(self.coord_names)
                            if self.coord_of[k] is None}
        self.nq = len(self.coord_names)
        self.nx = self.nq + self.n

    def from_angles(self, xa):
        """A state (coordinates, u) from one with every joint's angles (q, u)."""
        xa = np.asarray(xa, float)
        if not self.euler:
            return xa.copy()
        q = np.array([xa[i] if i is not None else 0.0 for i in self.coord_of])
        for bi, ks in self.euler_coords.items():
            b = self.bodies[bi]
            q[ks] = quat_from_angles(b.axes, xa[b.rot_dofs])
        return np.concatenate([q, xa[self.n:]])

    def to_angles(self, x):
        """The state with every joint's angles, from one in the coordinates (x itself when no
        joint has Euler parameters)."""
        x = np.asarray(x, float)
        if not self.euler or len(x) != self.nx:
            return x
        qa = np.zeros(self.n)
        for k, i in enumerate(self.coord_of):
            if i is not None:
                qa[i] = x[k]
        for bi, ks in self.euler_coords.items():
            b = self.bodies[bi]
            qa[b.rot_dofs] = angles_from_quat(b.axes, x[ks])
        return np.concatenate([qa, x[self.nq:]])

    # --- constants ------------------------------------------------------------------------

    def _orientation_roots(self):
        """Frames joined through bodies without rotations have parallel axes: root[i] is the
        nearest body at or above i that rotates relative to its parent (-1: N)."""
        bs = self.model.bodies
        self.root = []
        for b in bs:
            self.root.append(len(self.root) if b.rot_axes else
                             (-1 if b.parent < 0 else self.root[b.parent]))

    def _parallel(self, frame, exclude):
        """Names of the frames whose axes are parallel to `frame`'s (-1 = N), leaving out body
        `exclude` and the bodies it carries."""
        bs = self.model.bodies
        want = -1 if frame < 0 else self.root[frame]

        def carried(i):
            while i >= 0:
                if i == exclude:
                    return True
                i = bs[i].parent
            return False
        names = ["N"] if want == -1 else []
        names += [b.name for i, b in enumerate(bs) if self.root[i] == want and not carried(i)]
        return names

    def _body_constants(self, i, b):
        pm = self.pmap
        o = _Body()
        o.name, o.parent = b.name, b.parent
        o.mass = _const(b.mass, pm, f"{b.name}.mass")
        o.cm = np.array([_const(e, pm, f"{b.name}.cm") for e in b.cm])
        ixx, iyy, izz, ixy, ixz, iyz = [_const(e, pm, f"{b.name}.inertia") for e in b.inertia]
        o.inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        o.joint = np.array([_const(e, pm, f"{b.name}.joint") for e in b.joint])
        if o.mass < 0:
            raise ModelError(f"{b.name}: negative mass")
        ev = np.linalg.eigvalsh(o.inertia)
        if ev.min() < -1e-9 * np.abs(ev).max():
            raise ModelError(f"{b.name}: inertia matrix is not positive semi-definite")
        frames = self._parallel(b.parent, i)
        o.trans = [(dof, _unit(_const_vec(d, pm, frames, f"{b.name} translation direction"),
                               f"{b.name} translation direction")) for dof, d in b.trans]
        if o.trans and np.linalg.svd(np.array([d for _, d in o.trans]), compute_uv=False).min() \
                < 1e-9:
            raise ModelError(f"{b.name}: translation directions are not independent")
        o.rot_dofs, o.axes = list(b.rot_dofs), list(b.rot_axes)
        o.R0 = _EYE.copy()
        if o.axes:
            i1 = o.axes[0]
            d_rot = (_const_vec(b.rot, pm, frames, f"{b.name} rot") if b.rot is not None
                     else _EYE[i1])
            d_ref = (_const_vec(b.ref, pm, frames, f"{b.name} ref") if b.ref is not None
                     else _EYE[(i1 + 1) % 3])
            c = _cross(d_rot, d_ref)
            if not np.sqrt(c @ c) > 1e-9 * np.sqrt((d_rot @ d_rot) * (d_ref @ d_ref)):
                raise ModelError(f"{b.name}: rot and ref are parallel")
            o.R0 = nominal_axes(i1, d_rot, d_ref)
        elif b.rot is not None or b.ref is not None:
            raise ModelError(f"{b.name}: rot/ref without rotation")
        o.own = [d for d, _ in o.trans] + o.rot_dofs
        o.path = (self.bodies[b.parent].path if b.parent >= 0 else []) + o.own
        o.children = list(b.children)
        return o

    def point(self, name):
        """ex.Point for a named point, <body>.origin or <body>.cm."""
        if name in self._point_cache:
            return self._point_cache[name]
        pd = self.model.point(name)
        if isinstance(pd.at, str):
            at = np.zeros(3) if pd.at == "origin" else self.bodies[pd.body].cm.copy()
        else:
            at = np.array([_const(e, self.pmap, f"point {name}") for e in pd.at])
        pt = ex.Point(name, pd.body, at)
        self._point_cache[name] = pt
        return pt

    def _structural_fixed(self):
        """Which bodies are fixed whatever the (tunable) parameter values: the same composite
        recursion at perturbed parameters, so that a coordinate written as a parameter that
        happens to be 0 does not count as zero, as the generator (and an FMU whose parameters can
        be changed) must see it. Falls back to the given values if the perturbed model is
        invalid."""
        saved_pmap, saved_bodies = self.pmap, self.bodies
        try:
            self.pmap = {k: (v * (1.1 + 0.0137 * i) if v != 0 else 0.0113 * (i + 1))
                         for i, (k, v) in enumerate(saved_pmap.items())}
            self.bodies = []
            for i, b in enumerate(self.model.bodies):
                self.bodies.append(self._body_constants(i, b))
            self._composites_with(None)
            return [b.fixed for b in self.bodies]
        except ModelError:
            return None
        finally:
            self.pmap, self.bodies = saved_pmap, saved_bodies

    def _composites(self):
        """Composite bodies: B lumped with its fixed children (recursively); a child is fixed when
        its (composite) mass center does not move relative to its parent for every value of the
        parameters."""
        self._composites_with(self._structural_fixed())

    def _composites_with(self, fixed):
        B = self.bodies
        for i in reversed(range(self.nb)):
            b = B[i]
            m, mc = b.mass, b.mass * b.cm
            for c in b.children:
                if B[c].fixed:
                    cb = B[c]
                    m = m + cb.cmass
                    mc = mc + cb.cmass * (cb.joint + cb.R0 @ cb.ccm)
            b.cmass = m
            b.ccm = mc / m if m > 0 else b.cm.copy()
            tol = 1e-12 * (1.0 + np.abs(b.ccm).max())
            if b.trans:
                b.fixed = False
            elif not b.axes:
                b.fixed = True
            elif len(b.axes) == 1:
                off = [k for k in range(3) if k != b.axes[0]]
                b.fixed = bool(np.all(np.abs(b.ccm[off]) <= tol))
            else:
                b.fixed = bool(np.all(np.abs(b.ccm) <= tol))
            if fixed is not None:
                b.fixed = fixed[i]

    def _speed_kinds(self):
        self.kind = []
        for d in self.model.dofs:
            b = self.bodies[d.body]
            if not d.rotation and len(b.trans) == 3:
                self.kind.append(("trans3", d.body, d.slot))
            elif d.rotation and len(b.axes) == 3:
                self.kind.append(("rot3", d.body, d.slot))
            else:
                self.kind.append(("qd", d.body, d.slot))

    # --- kinematics -----------------------------------------------------------------------

    def frames(self, q):
        """Per body: rotation R (columns = body axes in N), origin r (N); per DOF: motion vector S
        (N coordinates, linear part at N's origin). Complex q is allowed (complex step)."""
        q = np.asarray(q)
        dt = complex if np.iscomplexobj(q) else float
        R = np.empty((self.nb, 3, 3), dt)
        r = np.empty((self.nb, 3), dt)
        S = np.zeros((self.n, 6), dt)
        for i, b in enumerate(self.bodies):
            Rp, rp = (_EYE, np.zeros(3)) if b.parent < 0 else (R[b.parent], r[b.parent])
            o = rp + Rp @ b.joint
            for dof, d in b.trans:
                dw = Rp @ d
                S[dof, 3:] = dw
                o = o + q[dof] * dw
            Rb = Rp @ b.R0
            for dof, ax in zip(b.rot_dofs, b.axes):
                a = Rb[:, ax]
                S[dof, :3] = a
                S[dof, 3:] = _cross(o, a)
                Rb = Rb @ _rotm(ax, q[dof])
            R[i], r[i] = Rb, o
        return R, r, S

    def velocities(self, S, qd):
        """Spatial velocity of every body (N coordinates, linear part at N's origin)."""
        V = np.zeros((self.nb, 6), np.result_type(S, qd))
        for i, b in enumerate(self.bodies):
            v = V[b.parent].copy() if b.parent >= 0 else np.zeros(6, V.dtype)
            for dof in b.own:
                v = v + S[dof] * qd[dof]
            V[i] = v
        return V

    def speed_matrix(self, q, fr=None):
        """W(q) with u = W q' (the formalism's speed definitions)."""
        R, r, S = self.frames(q) if fr is None else fr
        W = np.zeros((self.n, self.n), S.dtype)
        for i, (kind, bi, k) in enumerate(self.kind):
            if kind == "qd":
                W[i, i] = 1.0
                continue
            b = self.bodies[bi]
            e = R[bi][:, k]
            Sp = S[b.path]
            if kind == "rot3":
                W[i, b.path] = Sp[:, :3] @ e
            else:
                pc = r[bi] + R[bi] @ b.ccm
                W[i, b.path] = (Sp[:, 3:] + _cross(Sp[:, :3], pc)) @ e
        return W

    def speeds(self, q, qd):
        return self.speed_matrix(q) @ np.asarray(qd)

    def qdot(self, q, u):
        return np.linalg.solve(self.speed_matrix(q), np.asarray(u, float))

    def wdot_qd(self, q, qd):
        """(dW/dt) q' by complex step along q'."""
        qc = np.asarray(q, float) + 1j * _CS_STEP * np.asarray(qd, float)
        return (self.speed_matrix(qc) @ np.asarray(qd, float)).imag / _CS_STEP

    # --- dynamics -------------------------------------------------------------------------

    def spatial_inertia(self, i, R, r):
        b = self.bodies[i]
        c = r[i] + R[i] @ b.cm
        Ic = R[i] @ b.inertia @ R[i].T
        C = _skew(c)
        I6 = np.zeros((6, 6))
        I6[:3, :3] = Ic + b.mass * C @ C.T
        I6[:3, 3:] = b.mass * C
        I6[3:, :3] = b.mass * C.T
        I6[3:, 3:] = b.mass * _EYE
        return I6

    def mass_matrix(self, q, fr=None):
        """Joint-space mass matrix (in q'') by the composite-rigid-body algorithm."""
        R, r, S = self.frames(q) if fr is None else fr
        Ic = [self.spatial_inertia(i, R, r) for i in range(self.nb)]
        for i in reversed(range(self.nb)):
            p = self.bodies[i].parent
            if p >= 0:
                Ic[p] = Ic[p] + Ic[i]
        M = np.zeros((self.n, self.n))
        for i, b in enumerate(self.bodies):
            for a in b.own:
                F = Ic[i] @ S[a]
                for c in b.path:
                    M[a, c] = M[c, a] = S[c] @ F
        return M

    def rnea(self, fr, qd, qdd, fext):
        """Joint forces for given q', q'' and external spatial forces (gravity included).
        Also returns the spatial velocities and accelerations."""
        R, r, S = fr
        V = np.zeros((self.nb, 6))
        A = np.zeros((self.nb, 6))
        F = np.zeros((self.nb, 6))
        a0 = np.concatenate([np.zeros(3), -self.g])
        for i, b in enumerate(self.bodies):
            v = V[b.parent].copy() if b.parent >= 0 else np.zeros(6)
            a = A[b.parent].copy() if b.parent >= 0 else a0.copy()
            for dof in b.own:
                s = S[dof]
                v = v + s * qd[dof]
                a = a + s * qdd[dof] + _crm(v, s) * qd[dof]
            V[i], A[i] = v, a
            I6 = self.spatial_inertia(i, R, r)
            F[i] = I6 @ a + _crf(v, I6 @ v) - fext[i]
        tau = np.zeros(self.n)
        for i in reversed(range(self.nb)):
            b = self.bodies[i]
            for dof in b.own:
                tau[dof] = S[dof] @ F[i]
            if b.parent >= 0:
                F[b.parent] += F[i]
        return tau, V, A

    def _inputs(self, inp):
        return self.input_start.copy() if inp is None else np.asarray(inp, float)

    def external_forces(self, t, q, qd, u, inp, fr, V):
        """Applied forces and moments as spatial forces [moment about N's origin; force]."""
        R, r, _ = fr
        fext = np.zeros((self.nb, 6))
        env = _StateEnv(self, t, q, qd, u, inp, R, r, V)

        def add(body, moment, force, at=None):
            if body < 0:
                return
            mom = moment.copy()
            if at is not None:
                mom = mom + _cross(at, force)
            fext[body, :3] += mom
            fext[body, 3:] += force

        z = np.zeros(3)
        for ld, f in self.loads:
            if ld.kind == "lineforce":
                p1, p2 = self.point(ld.point), self.point(ld.point2)
                x1, x2 = env.pos(p1), env.pos(p2)
                d = x2 - x1
                L = np.sqrt(d @ d)
                e = d / L
                Ldot = e @ (env.vel(p2) - env.vel(p1))
                env.local = {"length": L, "length_rate": Ldot}
                T = f(env)
                env.local = {}
                if ex.is_vec(T):
                    raise ModelError(f"lineforce {ld.name}: the magnitude must be a scalar")
                add(p1.body, z, T * e, x1)
                add(p2.body, z, -T * e, x2)
                continue
            val = f(env)
            if not ex.is_vec(val):
                raise ModelError(f"{ld.kind} {ld.name}: a vector is needed")
            if ld.kind == "force":
                x = env.pos(self.point(ld.point))
                add(ld.body, z, val, x)
                if ld.reaction is not None:
                    add(ld.reaction, z, -val, x)
            else:
                add(ld.body, val, z)
                if ld.reaction is not None:
                    add(ld.reaction, -val, z)
        return fext

    def accelerations(self, t, x, inp=None):
        """q, q', q'', the frames and the speed matrix at a state."""
        x = np.asarray(x, float)
        q, u = x[:self.n], x[self.n:]
        inp = self._inputs(inp)
        fr = self.frames(q)
        W = self.speed_matrix(q, fr)
        qd = np.linalg.solve(W, u)
        V = self.velocities(fr[2], qd)
        fext = self.external_forces(t, q, qd, u, inp, fr, V)
        C, _, _ = self.rnea(fr, qd, np.zeros(self.n), fext)
        M = self.mass_matrix(q, fr)
        qdd = np.linalg.solve(M, -C)
        return q, qd, qdd, fr, W

    def derivatives(self, t, x, inp=None):
        """dx = (q', u') at state x = (q, u) (q the coordinates, Euler parameters among them)."""
        if self.euler and len(x) == self.nx:
            return self._euler_derivatives(t, np.asarray(x, float), inp)
        q, qd, qdd, fr, W = self.accelerations(t, x, inp)
        udot = W @ qdd + self.wdot_qd(q, qd)
        return np.concatenate([qd, udot])

    def _euler_derivatives(self, t, x, inp):
        xa = self.to_angles(x)
        da = self.derivatives(t, xa, inp)
        qd = da[:self.n]
        dq = np.array([qd[i] if i is not None else 0.0 for i in self.coord_of])
        for bi, ks in self.euler_coords.items():
            b = self.bodies[bi]
            e = x[ks]
            qa, qda = xa[b.rot_dofs], qd[b.rot_dofs]
            eh = quat_from_angles(b.axes, qa)
            sign = 1.0 if eh @ e >= 0 else -1.0
            de = quat_from_angles(b.axes, qa + 1j * _CS_STEP * qda).imag / _CS_STEP
            dq[ks] = sign * np.sqrt(e @ e) * de
        return np.concatenate([dq, da[self.n:]])

    def udot_analytic(self, t, x, inp=None):
        """u' from the body accelerations (a second, independent route to u')."""
        q, qd, qdd, fr, W = self.accelerations(t, x, inp)
        R, r, S = fr
        _, V, A = self.rnea(fr, qd, qdd, np.zeros((self.nb, 6)))
        ud = np.zeros(self.n)
        for i, (kind, bi, k) in enumerate(self.kind):
            if kind == "qd":
                ud[i] = qdd[i]
                continue
            e = R[bi][:, k]
            w, alpha = V[bi][:3], A[bi][:3]
            if kind == "rot3":
                ud[i] = alpha @ e
            else:
                p = r[bi] + R[bi] @ self.bodies[bi].ccm
                vp = V[bi][3:] + _cross(w, p)
                # rnea's base acceleration holds -g: add g back for the true acceleration
                ap = A[bi][3:] + _cross(alpha, p) + _cross(w, vp) + self.g
                ud[i] = ap @ e + vp @ _cross(w, e)
        return ud

    def kane_mass_matrix(self, q):
        """Mass matrix of the equations in u' (M_u = W^-T M W^-1)."""
        W = self.speed_matrix(q)
        Wi = np.linalg.inv(W)
        return Wi.T @ self.mass_matrix(q) @ Wi

    # --- outputs and energy ---------------------------------------------------------------

    def state_env(self, t, x, inp=None):
        x = np.asarray(x, float)
        coords = x[:self.nq] if self.euler and len(x) == self.nx else None
        x = self.to_angles(x)
        q, u = x[:self.n], x[self.n:]
        fr = self.frames(q)
        qd = np.linalg.solve(self.speed_matrix(q, fr), u)
        V = self.velocities(fr[2], qd)
        return _StateEnv(self, t, q, qd, u, self._inputs(inp), fr[0], fr[1], V, coords=coords)

    def outputs(self, t, x, inp=None):
        env = self.state_env(t, x, inp)
        y = []
        for name, f in self._outputs:
            v = f(env)
            if ex.is_vec(v) or isinstance(v, (ex.Point, ex.BodyRef)):
                raise ModelError(f"output {name}: a scalar is needed")
            y.append(float(v))
        return np.array(y)

    def evaluate(self, text, t, x, inp=None):
        """Any expression of the format at a state (tests)."""
        return ex.compile_expr(ex.parse(text))(self.state_env(t, x, inp))

    def kinetic_energy(self, x):
        env = self.state_env(0.0, x)
        T = 0.0
        for i in range(self.nb):
            I6 = self.spatial_inertia(i, env.R, env.r)
            T += 0.5 * env.V[i] @ I6 @ env.V[i]
        return T

    def gravity_potential(self, x):
        q = self.to_angles(x)[:self.n]
        R, r, _ = self.frames(q)
        return -sum(b.mass * (self.g @ (r[i] + R[i] @ b.cm)) for i, b in enumerate(self.bodies))

    def momentum(self, x):
        """Linear momentum and angular momentum about N's origin (N coordinates)."""
        env = self.state_env(0.0, x)
        h = np.zeros(6)
        for i in range(self.nb):
            h += self.spatial_inertia(i, env.R, env.r) @ env.V[i]
        return h[3:], h[:3]

    # --- names ----------------------------------------------------------------------------

    def state_names(self):
        """The states as the generator lays them out: the coordinates, then the speeds."""
        return self.coord_names + [f"u_{d.name}" for d in self.model.dofs]

    def angle_state_names(self):
        """The states with every joint's angles: q_<dof>, then u_<dof>."""
        m = self.model
        return [f"q_{d.name}" for d in m.dofs] + [f"u_{d.name}" for d in m.dofs]
