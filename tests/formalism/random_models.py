"""Seeded random model files (docs/model-format.md) for tests/formalism/test_random_models.py,
a comparison of generated code with the reference on one file, and a shrinker for failures.

`generate(seed)` returns the XML text of a valid model drawn from a fixed distribution:

* a tree of 1-6 bodies with random parents (N or any earlier body);
* joints with 0-3 translations along random constant directions (non-orthogonal, non-unit,
  sometimes axis-aligned, sometimes scaled by a parameter) in the unit vectors of the parent or
  of a frame kept parallel to it; 0, 1 or 3 rotations about random axis sequences (Tait-Bryan
  and Euler), sometimes with non-default rot/ref directions;
* body kinds: general (random mass, positive-definite inertia with products, cm offset),
  massless (mass 0, zero inertia; always given a massive child), rotor (one rotation, mass
  center on the axis, inertia symmetric about it: with no translation the formalism lumps it
  into its parent), ball (3 rotations about the mass center: fixed too), welded (no dofs:
  fixed), and welded-on-axis children of rotors (keep the rotor's composite on its axis, so a
  fixed body with children); now and then a direction is written in the unit vectors of a
  body defined later in the file whose axes stay parallel to the parent's;
* parameters in joints, mass centers, masses, named points and translation directions, one
  derived from another; a rotor's off-axis mass-center offset sometimes written as a parameter
  whose value in the file is 0;
* gravity sometimes; forces at <body>.cm, <body>.origin and named points, with and without a
  reaction body (N or any body); moments with and without reactions; spring-damper line forces
  (length, length_rate) between points of different bodies or N; inputs, sin(t), coordinates,
  speeds, vel()/pos()/angvel() in loads; if() forces;
* outputs of coordinates, speeds, positions, velocities and angular velocities; `initial`
  values; sometimes a `small` declaration (the comparison then zeroes those states, where the
  truncation is exact).

A drawn model is kept only if it is well posed: at every state the comparison will use, the
reference's mass matrix in the speeds must have condition number at most COND_MAX (massless
bodies, or a translation of a child nearly along its massless parent's, can make it nearly
singular, and then rounding alone moves the derivatives by more than the tolerance). That test
uses the reference alone, never the generated code, so it cannot hide a generator bug; a
rejected draw is redrawn from the same seed (deterministically).

Command line (from the repository root):

    .venv/bin/python tests/formalism/random_models.py gen SEED            # print the model
    .venv/bin/python tests/formalism/random_models.py check SEED [KANEFMU] # compare
    .venv/bin/python tests/formalism/random_models.py shrink SEED [KANEFMU] [OUT.xml]
"""

import re
import sys
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

from formalism_util import ref  # noqa: E402
from ref import generated  # noqa: E402
from ref.sampling import random_state  # noqa: E402

COND_MAX = 1e5
AX = "xyz"


def _n(x):
    """A number as the model text writes it: 4 significant digits."""
    s = f"{x:.4g}"
    return "0" if s in ("0", "-0") else s


def _lin(coefs, frame):
    """c0*F.x + c1*F.y + c2*F.z with explicit signs, zero terms left out."""
    out = ""
    for c, a in zip(coefs, AX):
        if c == 0:
            continue
        mag = _n(abs(c))
        term = f"{frame}.{a}" if mag == "1" else f"{mag}*{frame}.{a}"
        if not out:
            out = ("-" if c < 0 else "") + term
        else:
            out += (" - " if c < 0 else " + ") + term
    return out or f"{frame}.x"


@dataclass
class _Body:
    name: str
    parent: int
    kind: str
    mass: str = "0"
    cm: list = field(default_factory=lambda: ["0", "0", "0"])
    inertia: list = field(default_factory=lambda: ["0"] * 6)
    joint: list = field(default_factory=lambda: ["0", "0", "0"])
    trans: list = field(default_factory=list)   # (dof, direction text)
    rot_dofs: list = field(default_factory=list)
    axes: list = field(default_factory=list)    # 1-based
    rot: str = None
    ref: str = None
    children: list = field(default_factory=list)
    line: int = None   # onaxis bodies: the keep_line they sit on


class _Gen:
    def __init__(self, rng, bodies=(1, 6)):
        self.rng = rng
        self.nbodies = bodies  # (fewest, most) bodies of the tree
        self.params = []   # (name, value text, value)
        self.inputs = []   # (name, start)
        self.bodies = []
        self.points = []   # (name, body name, [3 texts])
        self.dofs = []
        self.loads = []    # ET elements
        self.outputs = []
        self.small = []
        self.initial = []
        self.gravity = None
        self.npoint = 0

    # --- helpers ------------------------------------------------------------------------
    def u(self, lo, hi):
        return float(self.rng.uniform(lo, hi))

    def coin(self, p):
        return bool(self.rng.random() < p)

    def pick(self, seq):
        return seq[int(self.rng.integers(len(seq)))]

    def param(self, base, text, value=None):
        name = f"{base}{len(self.params) + 1}"
        self.params.append((name, text, float(text) if value is None else value))
        return name

    def maybe_param(self, x, p=0.25, base="p"):
        """A number, or sometimes a parameter holding it (parameters used in geometry), now and
        then derived from an earlier parameter."""
        if x != 0 and self.coin(p):
            if self.params and self.coin(0.3):
                other, _, v = self.pick(self.params)
                f = self.pick([0.5, -0.25, 2.0])
                c = float(_n(x - f * v))
                return self.param(base, f"{_n(c)} + {_n(f)}*{other}", c + f * v)
            return self.param(base, _n(x))
        return _n(x)

    def body_names(self):
        return [b.name for b in self.bodies]

    def root(self, i):
        """Nearest body at or above i with a rotation (-1: N): frames with one root are parallel."""
        while i >= 0 and not self.bodies[i].axes:
            i = self.bodies[i].parent
        return i

    def carries(self, i, j):
        """Body j is body i or below it."""
        while j >= 0:
            if j == i:
                return True
            j = self.bodies[j].parent
        return False

    def parallel_frames(self, parent, before):
        """Frames whose axes stay parallel to `parent`'s: N and bodies before body `before`."""
        want = self.root(parent)
        names = ["N"] if want == -1 else []
        names += [b.name for j, b in enumerate(self.bodies[:before]) if self.root(j) == want]
        return names

    def frame_for(self, i):
        """The frame body i's joint directions are written in: mostly its parent's."""
        parent = self.bodies[i].parent
        if self.coin(0.25):
            return self.pick(self.parallel_frames(parent, i))
        return "N" if parent < 0 else self.bodies[parent].name

    def rand_inertia(self):
        while True:
            pr = self.rng.uniform(0.05, 1.2, 3)
            if all(pr[k] <= pr[(k + 1) % 3] + pr[(k + 2) % 3] for k in range(3)):
                break
        Q, _ = np.linalg.qr(self.rng.normal(size=(3, 3)))
        mat = Q @ np.diag(pr) @ Q.T
        if self.coin(0.2):  # principal axes = body axes
            mat = np.diag(pr)
        vals = [mat[0, 0], mat[1, 1], mat[2, 2], mat[0, 1], mat[0, 2], mat[1, 2]]
        return [_n(v) for v in vals]

    def directions(self, k, frame):
        """k independent translation directions in `frame`'s unit vectors."""
        mode = self.rng.random()
        if mode < 0.3:
            perm = self.rng.permutation(3)[:k]
            out = []
            for a in perm:
                s = self.pick([1.0, -1.0, 2.5, 0.4])
                out.append(_lin([s if j == a else 0 for j in range(3)], frame))
            return out
        while True:
            V = self.rng.uniform(-1.5, 1.5, (k, 3))
            V[np.abs(V) < 0.05] = 0.0
            n = np.linalg.norm(V, axis=1)
            if n.min() < 0.2:
                continue
            if np.linalg.svd(V / n[:, None], compute_uv=False).min() > 0.3:
                break
        out = [_lin(v, frame) for v in V]
        if self.coin(0.2):
            pn = self.param("s", _n(self.u(0.5, 2.0)))
            out[0] = f"{pn}*({out[0]})"
        return out

    # --- bodies -------------------------------------------------------------------------
    def draw_tree(self):
        nb = int(self.rng.integers(self.nbodies[0], self.nbodies[1] + 1))
        for i in range(nb):
            if i == 0 or self.coin(0.2):
                parent = -1
            elif self.coin(0.5):
                parent = i - 1
            else:
                parent = int(self.rng.integers(i))
            r = self.rng.random()
            fixed_parent = parent >= 0 and self.bodies[parent].kind in ("rotor", "ball", "onaxis")
            if fixed_parent and r < 0.5:
                kind = "onaxis" if r < 0.3 else "rotor"
            elif r < 0.5:
                kind = "general"
            elif r < 0.65:
                kind = "massless"
            elif r < 0.86:
                kind = "rotor"
            elif r < 0.93:
                kind = "ball"
            else:
                kind = "welded"
            b = _Body(f"b{i + 1}", parent, kind)
            self.bodies.append(b)
            if parent >= 0:
                self.bodies[parent].children.append(i)
        # a massless body needs a massive body below it: leaves become general
        for i in reversed(range(nb)):
            b = self.bodies[i]
            if b.kind == "massless" and not any(self.bodies[c].kind != "massless"
                                                for c in b.children):
                b.kind = "general"
        for i, b in enumerate(self.bodies):
            self.fill_body(i, b)
        # now and then a direction in the unit vectors of a body defined later whose axes stay
        # parallel to the parent's (docs: elements may refer to bodies defined anywhere)
        for i, b in enumerate(self.bodies):
            if not (b.trans or b.rot or b.ref) or not self.coin(0.3):
                continue
            want = self.root(b.parent)
            later = [j for j in range(i + 1, nb) if self.root(j) == want and
                     not self.carries(i, j)]
            if later:
                new = self.bodies[self.pick(later)].name
                sub = lambda t: re.sub(r"\b(N|b\d+)\.([xyz])\b", new + r".\2", t)  # noqa
                b.trans = [(d, sub(t)) for d, t in b.trans]
                b.rot = sub(b.rot) if b.rot else b.rot
                b.ref = sub(b.ref) if b.ref else b.ref
        if not self.dofs:
            b = self.bodies[0]
            b.kind = "general"
            self.fill_body(0, b)
            if not self.dofs:
                self.add_rotation(b, 1)

    def keep_line(self, parent):
        """Where a fixed child keeps `parent`'s composite mass center from moving: the index of
        the parent's rotation axis (rotors; on-axis bodies inherit their parent's), -1 for the
        point at the origin (ball joints), None when there is no such line."""
        if parent < 0:
            return None
        pb = self.bodies[parent]
        return {"rotor": pb.axes[0] - 1 if pb.axes else None, "ball": -1,
                "onaxis": pb.line}.get(pb.kind)

    def add_rotation(self, b, k):
        b.rot_dofs = [f"r{b.name[1:]}{'abc'[j]}" for j in range(k)]
        if k == 1:
            b.axes = [int(self.rng.integers(1, 4))]
        else:
            a1 = int(self.rng.integers(1, 4))
            a2 = self.pick([a for a in (1, 2, 3) if a != a1])
            a3 = self.pick([a for a in (1, 2, 3) if a != a2])
            b.axes = [a1, a2, a3]
        self.dofs += b.rot_dofs

    def draw_rot_ref(self, i, b):
        frame = self.frame_for(i)
        i1 = b.axes[0] - 1
        if not self.coin(0.4):
            return
        while True:
            drot = self.rng.uniform(-1, 1, 3)
            dref = self.rng.uniform(-1, 1, 3)
            which = self.rng.random()
            e = np.eye(3)
            r_eff = drot if which < 0.8 else e[i1]
            f_eff = dref if which < 0.5 or which >= 0.8 else e[(i1 + 1) % 3]
            c = np.cross(r_eff, f_eff)
            if np.linalg.norm(r_eff) > 0.3 and np.linalg.norm(c) > 0.3 * np.linalg.norm(r_eff) \
                    * np.linalg.norm(f_eff):
                break
        if which < 0.8:
            b.rot = _lin(drot, frame)
        if which < 0.5 or which >= 0.8:
            b.ref = _lin(dref, frame)

    def fill_body(self, i, b):
        rng = self.rng
        idx = b.name[1:]
        b.trans, b.rot_dofs, b.axes, b.rot, b.ref = [], [], [], None, None
        b.joint = [self.maybe_param(self.u(-0.8, 0.8), 0.15, "L") if self.coin(0.7) else "0"
                   for _ in range(3)]
        kind = b.kind
        line = self.keep_line(b.parent)
        if kind == "onaxis":
            # welded on the parent's axis (its frame is parallel to the parent's): the parent's
            # composite stays on its axis, so a fixed parent stays fixed with a child
            b.line = line
            b.joint, b.cm = ["0"] * 3, ["0"] * 3
            if line >= 0:
                b.joint[line] = _n(self.u(-0.6, 0.6))
                b.cm[line] = _n(self.u(-0.4, 0.4))
            b.mass = _n(self.u(0.2, 2.0))
            b.inertia = self.rand_inertia()
            return
        if kind == "ball":
            # 3 rotations about the mass center: fixed, lumped into the parent
            self.add_rotation(b, 3)
            self.draw_rot_ref(i, b)
            b.mass = self.maybe_param(self.u(0.2, 3.0), 0.2, "m")
            b.inertia = self.rand_inertia()
            b.cm = ["0"] * 3
            return
        if kind == "welded":
            b.mass = _n(self.u(0.2, 2.0))
            b.cm = [_n(self.u(-0.5, 0.5)) for _ in range(3)]
            b.inertia = self.rand_inertia()
            return
        # translations
        if kind == "rotor":
            nt = self.pick([0, 0, 0, 1, 3])
        else:
            nt = self.pick([0, 0, 0, 1, 1, 2, 3, 3])
        if nt:
            frame = self.frame_for(i)
            for k, d in enumerate(self.directions(nt, frame)):
                b.trans.append((f"t{idx}{'abc'[k]}", d))
                self.dofs.append(b.trans[-1][0])
        # rotations
        if kind == "rotor":
            nr = 1
        else:
            nr = self.pick([0, 1, 1, 3, 3]) if nt else self.pick([1, 1, 3])
        if nr:
            self.add_rotation(b, nr)
            self.draw_rot_ref(i, b)
        # inertia
        if kind == "massless":
            b.mass, b.cm, b.inertia = "0", ["0"] * 3, ["0"] * 6
            if self.coin(0.4):
                b.cm = [_n(self.u(-0.5, 0.5)) for _ in range(3)]  # irrelevant without mass
        elif kind == "rotor":
            a = b.axes[0] - 1
            b.mass = self.maybe_param(self.u(0.2, 2.0), 0.2, "m")
            b.cm = ["0"] * 3
            if not nt and line is not None and self.coin(0.5):
                # nested rotor: joint on the parent's axis, mass center at the joint
                b.joint = ["0"] * 3
                if line >= 0:
                    b.joint[line] = _n(self.u(-0.6, 0.6))
            elif self.coin(0.7):
                b.cm[a] = self.maybe_param(self.u(-0.5, 0.5), 0.2, "h")
            if self.coin(0.15):
                # an off-axis offset written as a parameter that is 0 in the file: on the axis
                # at the file's values, but not structurally (the FMU may change it)
                b.cm[(a + 1 + int(self.rng.integers(2))) % 3] = self.param("e", "0")
            it = self.u(0.1, 1.0)
            ia = self.u(0.05, 2 * it)
            b.inertia = [_n(it)] * 3 + ["0"] * 3
            b.inertia[a] = _n(ia)
        else:
            b.mass = self.maybe_param(self.u(0.2, 3.0), 0.2, "m")
            b.cm = [self.maybe_param(self.u(-0.6, 0.6), 0.15, "h") if self.coin(0.8) else "0"
                    for _ in range(3)]
            if self.coin(0.12):
                b.cm = ["0"] * 3                   # reference point at the origin
            b.inertia = self.rand_inertia()
            if self.coin(0.06):
                b.inertia = ["0"] * 6              # a point mass
        if b.parent >= 0 and not nt and self.coin(0.1):
            b.joint = list(self.bodies[b.parent].cm)  # joint at the parent's mass center

    # --- points and loads ---------------------------------------------------------------
    def point_on(self, body, named_p=0.4):
        """A point of `body` (-1 = N): <body>.cm, <body>.origin or a named point."""
        bname = "N" if body < 0 else self.bodies[body].name
        if self.coin(0.7 if body < 0 else named_p):
            self.npoint += 1
            name = f"P{self.npoint}"
            at = [self.maybe_param(self.u(-0.7, 0.7), 0.1, "a") for _ in range(3)]
            self.points.append((name, bname, at))
            return name
        if body < 0 or self.coin(0.5):
            return f"{bname}.origin"
        return f"{bname}.cm"

    def any_point(self):
        return self.point_on(int(self.rng.integers(-1, len(self.bodies))))

    def any_body(self):
        """A body for angvel(): now and then N."""
        return "N" if self.coin(0.08) else self.pick(self.body_names())

    def any_frame(self):
        return self.pick(["N"] + self.body_names())

    def state_leaf(self):
        d = self.pick(self.dofs)
        return f"{'q' if self.coin(0.5) else 'u'}_{d}"

    def scalar(self, depth=0):
        rng = self.rng
        r = rng.random()
        if depth >= 2 or r < 0.35:
            c = rng.random()
            if c < 0.3:
                return _n(self.u(-2, 2))
            if c < 0.45 and self.inputs:
                return self.pick(self.inputs)[0]
            if c < 0.55:
                return f"sin({_n(self.u(0.5, 3))}*t)"
            if c < 0.62 and self.params:
                return self.pick(self.params)[0]
            return self.state_leaf()
        if r < 0.5:
            return f"({self.scalar(depth + 1)} + {self.scalar(depth + 1)})"
        if r < 0.65:
            return f"{self.scalar(depth + 1)}*{self.scalar(depth + 1)}"
        if r < 0.75:
            return f"{self.pick(['sin', 'cos', 'atan'])}({self.scalar(depth + 1)})"
        if r < 0.83:
            cmp = self.pick([">", "<", ">=", "<="])
            return (f"if({self.state_leaf()} {cmp} {_n(self.u(-0.5, 0.5))}, "
                    f"{self.scalar(depth + 1)}, {self.scalar(depth + 1)})")
        if r < 0.93:
            return f"dot(vel({self.any_point()}), {self.any_frame()}.{self.pick(AX)})"
        if r < 0.97:
            return f"dot(angvel({self.any_body()}), {self.any_frame()}.{self.pick(AX)})"
        return f"dot(pos({self.any_point()}), {self.any_frame()}.{self.pick(AX)})"

    def vector(self):
        r = self.rng.random()
        if r < 0.1:
            return f"-{_n(self.u(0.1, 1))}*vel({self.any_point()})"
        if r < 0.15:
            return f"cross(angvel({self.any_body()}), {self.any_frame()}.{self.pick(AX)})"
        if r < 0.2:
            return f"{_n(self.u(0.1, 1))}*cross(pos({self.any_point()}), N.z)"
        terms = []
        for _ in range(int(self.rng.integers(1, 4))):
            terms.append(f"({self.scalar()})*{self.any_frame()}.{self.pick(AX)}")
        return " + ".join(terms)

    def reaction(self, body):
        r = self.rng.random()
        if r < 0.45:
            return None
        if r < 0.6:
            return "N"
        p = self.bodies[body].parent
        if r < 0.8 and p >= 0:
            return self.bodies[p].name
        return self.pick(["N"] + [n for j, n in enumerate(self.body_names()) if j != body])

    def draw_loads(self):
        rng = self.rng
        nb = len(self.bodies)
        for k in range(int(rng.integers(1, 7))):
            r = rng.random()
            if r < 0.4:
                b = int(rng.integers(nb))
                el = ET.Element("force", name=f"F{k + 1}", body=self.bodies[b].name,
                                point=self.point_on(b), vector=self.vector())
                rb = self.reaction(b)
                if rb:
                    el.set("reaction", rb)
            elif r < 0.65:
                b = int(rng.integers(nb))
                el = ET.Element("moment", name=f"M{k + 1}", body=self.bodies[b].name,
                                vector=self.vector())
                rb = self.reaction(b)
                if rb:
                    el.set("reaction", rb)
            elif r < 0.9:
                b1 = int(rng.integers(-1, nb))
                b2 = self.pick([j for j in range(-1, nb) if j != b1])
                kk = self.maybe_param(self.u(1, 30), 0.3, "k")
                cc = self.maybe_param(self.u(0, 3), 0.3, "c")
                L0 = _n(self.u(0.1, 1.0))
                mode = rng.random()
                if mode < 0.6:
                    mag = f"{kk}*(length - {L0}) + {cc}*length_rate"
                elif mode < 0.8:
                    mag = f"if(length > {L0}, {kk}*(length - {L0}), 0) + {cc}*length_rate"
                else:
                    mag = f"({self.scalar(1)})*length + {cc}*length_rate"
                el = ET.Element("lineforce", name=f"S{k + 1}", point1=self.point_on(b1),
                                point2=self.point_on(b2), magnitude=mag)
            else:
                # a spring-damper on one dof through an if(): stiffer on one side
                b = int(rng.integers(nb))
                bb = self.bodies[b]
                d = self.pick(self.dofs)
                fr = self.any_frame()
                vec = (f"if(q_{d} > {_n(self.u(-0.3, 0.3))}, -{_n(self.u(1, 10))}*q_{d}, "
                       f"-{_n(self.u(1, 10))}*q_{d} - u_{d})*{fr}.{self.pick(AX)}")
                if self.coin(0.5):
                    el = ET.Element("moment", name=f"M{k + 1}", body=bb.name, vector=vec)
                else:
                    el = ET.Element("force", name=f"F{k + 1}", body=bb.name,
                                    point=self.point_on(b), vector=vec)
                rb = self.reaction(b)
                if rb:
                    el.set("reaction", rb)
            self.loads.append(el)

    def draw_outputs(self):
        for k in range(int(self.rng.integers(1, 5))):
            r = self.rng.random()
            if r < 0.3:
                v = self.state_leaf()
            elif r < 0.5:
                v = f"mag(pos({self.any_point()}))"
            elif r < 0.7:
                v = f"dot(vel({self.any_point()}), {self.any_frame()}.{self.pick(AX)})"
            elif r < 0.85:
                v = f"dot(angvel({self.any_body()}), {self.any_frame()}.{self.pick(AX)})"
            else:
                v = self.scalar(1)
            self.outputs.append((f"y{k + 1}", v))

    def draw(self):
        rng = self.rng
        for k in range(int(rng.integers(0, 3))):
            self.inputs.append((f"in{k + 1}", _n(self.u(-1, 1))))
        self.draw_tree()
        if self.coin(0.5):
            gname = self.param("g", "9.81")
            if self.coin(0.6):
                self.gravity = f"-{gname}*N.z"
            else:
                self.gravity = f"{gname}*({_lin(rng.uniform(-1, 1, 3), 'N')})"
        self.draw_loads()
        self.draw_outputs()
        states = [f"q_{d}" for d in self.dofs] + [f"u_{d}" for d in self.dofs]
        if self.coin(0.15):
            self.small = [str(v) for v in rng.choice(
                states, size=min(len(states), int(rng.integers(1, 3))), replace=False)]
        for s in states:
            if self.coin(0.15):
                self.initial.append((s, _n(self.u(-1, 1))))

    def xml(self, name):
        root = ET.Element("model", name=name, description="random model (random_models.py)")
        for n, v, _ in self.params:
            ET.SubElement(root, "parameter", name=n, value=v)
        for n, s in self.inputs:
            ET.SubElement(root, "input", name=n, start=s)
        if self.gravity:
            ET.SubElement(root, "gravity", vector=self.gravity)
        for b in self.bodies:
            el = ET.SubElement(root, "body", name=b.name,
                               parent="N" if b.parent < 0 else self.bodies[b.parent].name,
                               mass=b.mass, cm=", ".join(b.cm), inertia=", ".join(b.inertia),
                               joint=", ".join(b.joint))
            for dof, d in b.trans:
                ET.SubElement(el, "translation", dof=dof, direction=d)
            if b.rot_dofs:
                r = ET.SubElement(el, "rotation", dofs=" ".join(b.rot_dofs),
                                  axes=" ".join(str(a) for a in b.axes))
                if b.rot:
                    r.set("rot", b.rot)
                if b.ref:
                    r.set("ref", b.ref)
        for n, bn, at in self.points:
            ET.SubElement(root, "point", name=n, body=bn, at=", ".join(at))
        for el in self.loads:
            root.append(el)
        if self.small:
            ET.SubElement(root, "small", names=" ".join(self.small))
        for n, v in self.initial:
            ET.SubElement(root, "initial", name=n, value=v)
        for n, v in self.outputs:
            ET.SubElement(root, "output", name=n, value=v)
        ET.indent(root)
        return ET.tostring(root, encoding="unicode") + "\n"


# --- states and well-posedness (reference only) -----------------------------------------

N_STATES = 10
N_SMALL = 3   # states of the eps^2 convergence check, for models with `small`


def state_index(r, sname):
    return r.state_names().index(sname)


def states(model, seed, n=N_STATES, n_small=N_SMALL):
    """The comparison's states, a deterministic function of (model, seed): n tuples
    ("exact", p, r, x, inp, t) (the first half at the file's parameters, the rest with every
    parameter scaled by a random factor in [0.9, 1.1]; states named in `small` are 0), then,
    when the model has `small` states, n_small tuples ("small", p0, r0, x, inp, direction)."""
    rng = np.random.default_rng([seed, 7])
    p0 = ref.param_defaults(model)
    r0 = ref.Reference(model, p0)

    def sample(r):
        x = random_state(r, rng, 1.2, 2.0)
        for sname in model.small:
            x[state_index(r, sname)] = 0.0
        return x, rng.uniform(-2.0, 2.0, len(r.input_start))
    for k in range(n):
        p = p0 if k < (n + 1) // 2 else p0 * rng.uniform(0.9, 1.1, p0.size)
        r = r0 if p is p0 else ref.Reference(model, p)
        x, inp = sample(r)
        yield "exact", p, r, x, inp, float(rng.uniform(0.0, 10.0))
    if model.small:
        for _ in range(n_small):
            x, inp = sample(r0)
            yield "small", p0, r0, x, inp, rng.uniform(-1.0, 1.0, len(model.small))


def well_posed(text, seed, n=N_STATES):
    """The reference reads the model, and at every state the comparison will use its mass
    matrix in the speeds has condition number <= COND_MAX and its derivatives are finite.

    Near-singular mass matrices (a massless body whose axis nearly lines up with its child's,
    a child translating almost along its massless parent's translation) make the derivatives
    sensitive to rounding: with cond(M) = 1e6 a one-ulp change of M and f moves u' by ~3e-9
    (relative), so no implementation could meet TOL there. This looks only at the reference."""
    try:
        m = ref.read_string(text)
        for kind, p, r, x, inp, extra in states(m, seed, n):
            if np.linalg.cond(r.kane_mass_matrix(x[:r.n])) > COND_MAX:
                return False
            if kind == "small":
                continue
            with np.errstate(all="ignore"):
                if not np.all(np.isfinite(r.derivatives(extra, x, inp))) or \
                        not np.all(np.isfinite(r.outputs(extra, x, inp))):
                    return False
    except (ref.ModelError, ref.ExprError, np.linalg.LinAlgError, ZeroDivisionError):
        return False
    return True


def generate(seed, max_tries=200, n=N_STATES, stats=None, bodies=None):
    """XML text of the random model for `seed` (the first well-posed draw). `stats`, a dict,
    receives the number of draws rejected. `bodies` = (fewest, most) bodies of the tree
    (default 1-6; larger trees draw from their own seed sequence)."""
    for attempt in range(max_tries):
        key = [seed, attempt] if bodies is None else [seed, attempt, *bodies]
        g = _Gen(np.random.default_rng(key), bodies or (1, 6))
        g.draw()
        text = g.xml(f"random_{seed}")
        if well_posed(text, seed, n):
            if stats is not None:
                stats["rejected"] = attempt
            return text
    raise RuntimeError(f"seed {seed}: no well-posed model in {max_tries} draws")


# --- comparison with the reference ------------------------------------------------------

# |gen - ref| <= TOL * max(1, |ref|) per component of dx and y: the two compute the same
# quantities by different algorithms in double precision, so they agree to rounding amplified
# by the conditioning of the mass matrix (<= COND_MAX at every compared state); the floor 1
# stops components that vanish from demanding relative accuracy they cannot have.
TOL = 1e-10


@dataclass
class Result:
    path: str
    worst: float = 0.0
    fail: str = ""           # first failure, with the numbers
    error: str = ""          # kanefmu or compiler error
    nstates: int = 0
    small_ratio: float = None

    @property
    def ok(self):
        return not self.fail and not self.error


def _rel(gen, want):
    return np.abs(gen - want) / np.maximum(1.0, np.abs(want))


def build(path, kanefmu, workdir):
    c = generated.generate(path, kanefmu, workdir)
    return generated.Compiled(generated.compile_model(c, extra_flags=["-O0"]))


def compare(path, kanefmu, workdir, n_states=N_STATES, seed=0, tol=TOL, ref_path=None):
    """Generated dx and y against the reference at the states of states(model, seed); with
    `small` states, the truncation must also converge to the full equations as eps^2. The
    reference reads ref_path when given (default: the same file)."""
    res = Result(str(path))
    model = ref.read_file(ref_path or path)
    try:
        g = build(path, kanefmu, workdir)
    except generated.GenerateError as e:
        res.error = str(e)
        return res
    r0 = ref.Reference(model)
    perm = generated.state_permutation(g.state_names, r0.state_names())
    if perm is None:
        res.error = f"state names differ: {g.state_names} vs {r0.state_names()}"
        return res
    perm = perm.astype(int)  # an empty permutation (no dofs) must still index
    if g.output_names != [o.name for o in model.outputs]:
        res.error = f"output names differ: {g.output_names}"
        return res
    if not np.allclose(g.x_start, r0.x_start[perm], rtol=1e-15, atol=0):
        res.fail = f"start states differ: gen {g.x_start.tolist()} ref {r0.x_start[perm].tolist()}"
        return res
    names = list(g.state_names)
    dnames = ["d" + sn for sn in names]
    ratios = []
    for k, (kind, p, r, x, inp, extra) in enumerate(states(model, seed, n_states)):
        if kind == "small":
            msg, ratio = _small_convergence(g, r, perm, model, x, inp, extra, tol)
            ratios.append(ratio)
            if msg:
                res.fail = msg
                return res
            continue
        t = extra
        d_ref = r.derivatives(t, x, inp)[perm]
        d_gen = g.derivatives(t, x[perm], p, inp)
        y_ref = r.outputs(t, x, inp)
        y_gen = g.outputs(t, x[perm], p, inp)
        ed, ey = _rel(d_gen, d_ref), _rel(y_gen, y_ref)
        res.worst = max(res.worst, float(ed.max(initial=0)), float(ey.max(initial=0)))
        res.nstates = k + 1
        bad = [(dnames[i], d_ref[i], d_gen[i], ed[i]) for i in range(g.nx) if not ed[i] <= tol]
        bad += [(g.output_names[i], y_ref[i], y_gen[i], ey[i]) for i in range(g.ny)
                if not ey[i] <= tol]
        if bad:
            lines = [f"state {k}: t = {t!r}", f"x ({' '.join(names)}) = {x[perm].tolist()}",
                     f"inputs = {inp.tolist()}", f"p = {p.tolist()}"]
            lines += [f"  {n}: ref {a!r} gen {b!r} (rel {e:.3g})" for n, a, b, e in bad]
            res.fail = "\n".join(lines)
            return res
    res.small_ratio = max(ratios) if ratios else None
    return res


def _small_convergence(g, r, perm, model, x, inp, direction, tol):
    """With the small states of size eps the generated equations differ from the full ones by
    O(eps^2): the difference at eps = 1e-4 is at most 1/30 of that at 1e-3 (or within tol)."""
    errs = []
    for eps in (1e-3, 1e-4):
        xe = x.copy()
        for sname, c in zip(model.small, direction):
            xe[state_index(r, sname)] = eps * c
        errs.append(float(_rel(g.derivatives(0.0, xe[perm], r.p, inp),
                               r.derivatives(0.0, xe, inp)[perm]).max(initial=0)))
    if not errs[1] <= max(errs[0] / 30.0, tol):
        return f"small {model.small}: no eps^2 convergence: {errs}\nx = {x.tolist()}", None
    return "", errs[1] / max(errs[0], 1e-300)


# --- shrinking --------------------------------------------------------------------------

def _names_in(text):
    return set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", text or ""))


def _refs(el):
    s = set()
    for v in el.attrib.values():
        s |= _names_in(v)
    for sub in el:
        s |= _refs(sub)
    return s


def _defines(el):
    """Names (and name prefixes, for bodies) an element defines."""
    tag = el.tag
    if tag == "body":
        out = {el.get("name")}
        for sub in el:
            if sub.tag == "translation":
                out |= {"q_" + sub.get("dof"), "u_" + sub.get("dof")}
            else:
                for d in sub.get("dofs").split():
                    out |= {"q_" + d, "u_" + d}
        return out
    if tag in ("parameter", "input", "point"):
        return {el.get("name")}
    return set()


def _purge(root, gone):
    """Drops elements that refer to any of the names in `gone` (body names match B.x, B.cm)."""
    def uses(el):
        if el.tag == "small":
            return False
        r = _refs(el)
        if r & gone:
            return True
        for n in r:
            if "." in n and n.split(".")[0] in gone:
                return True
        return False
    changed = True
    while changed:
        changed = False
        for el in list(root):
            if el.tag in ("body", "parameter") and uses(el):
                return False  # geometry depends on it: not removable this way
            if uses(el):
                root.remove(el)
                gone |= _defines(el)
                changed = True
        sm = root.find("small")
        if sm is not None:
            keep = [n for n in sm.get("names").split() if n not in gone]
            if keep:
                sm.set("names", " ".join(keep))
            else:
                root.remove(sm)
    return True


def _body_children(root, name):
    return [b for b in root.findall("body") if b.get("parent") == name]


def _candidates(text):
    """Smaller variants of a model text, most promising first."""
    root = ET.fromstring(text)
    out = []

    def variant(fn):
        r = ET.fromstring(text)
        try:
            if fn(r) is False:
                return
        except (ValueError, KeyError, AttributeError):
            return
        for e in r.iter():
            if not len(e):
                e.text = None  # no blank body left where the last child was removed
        ET.indent(r)
        s = ET.tostring(r, encoding="unicode") + "\n"
        if s != text:
            out.append(s)

    bodies = [b.get("name") for b in root.findall("body")]
    # remove a leaf body and everything that uses it
    for bn in reversed(bodies):
        def rm_body(r, bn=bn):
            el = next(b for b in r.findall("body") if b.get("name") == bn)
            if _body_children(r, bn):
                return False
            r.remove(el)
            return _purge(r, _defines(el) | {bn} | {p.get("name") for p in r.findall("point")
                                                     if p.get("body") == bn})
        variant(rm_body)
    # remove a body with children: they move to its parent (joint points shift)
    for bn in bodies:
        def splice(r, bn=bn):
            el = next(b for b in r.findall("body") if b.get("name") == bn)
            kids = _body_children(r, bn)
            if not kids:
                return False
            for k in kids:
                k.set("parent", el.get("parent"))
            r.remove(el)
            return _purge(r, _defines(el) | {bn} | {p.get("name") for p in r.findall("point")
                                                     if p.get("body") == bn})
        variant(splice)
    for i, el in enumerate(root):
        if el.tag in ("force", "moment", "lineforce", "output", "gravity", "initial", "small"):
            variant(lambda r, i=i: r.remove(r[i]))
    for i, el in enumerate(root):
        if el.tag in ("force", "moment"):
            if el.get("reaction"):
                variant(lambda r, i=i: r[i].attrib.pop("reaction"))
            if el.get("vector") not in ("N.x", "N.y", "N.z"):
                for a in AX:
                    variant(lambda r, i=i, a=a: r[i].set("vector", f"N.{a}"))
                    variant(lambda r, i=i, a=a, b=el.get("body"): r[i].set("vector", f"{b}.{a}"))
        if el.tag == "lineforce" and el.get("magnitude") != "1":
            variant(lambda r, i=i: r[i].set("magnitude", "1"))
            variant(lambda r, i=i: r[i].set("magnitude", "length"))
            variant(lambda r, i=i: r[i].set("magnitude", "length_rate"))
        if el.tag == "output" and el.get("value") != "0":
            variant(lambda r, i=i: r[i].set("value", "0"))
    for i, el in enumerate(root):
        if el.tag != "body":
            continue
        subs = list(el)
        for j, sub in enumerate(subs):
            def rm_sub(r, i=i, j=j):
                b = r[i]
                s = b[j]
                gone = _defines(b)
                b.remove(s)
                gone -= _defines(b)
                return _purge(r, gone)
            variant(rm_sub)
            if sub.tag == "rotation":
                if len(sub.get("dofs").split()) == 3:
                    for keep in range(3):
                        def one_rot(r, i=i, j=j, keep=keep):
                            s = r[i][j]
                            ds, ax = s.get("dofs").split(), s.get("axes").split()
                            gone = {"q_" + d for d in ds} | {"u_" + d for d in ds}
                            s.set("dofs", ds[keep])
                            s.set("axes", ax[keep])
                            gone -= {"q_" + ds[keep], "u_" + ds[keep]}
                            return _purge(r, gone)
                        variant(one_rot)
                for a in ("rot", "ref"):
                    if sub.get(a):
                        variant(lambda r, i=i, j=j, a=a: r[i][j].attrib.pop(a))
            if sub.tag == "translation" and sub.get("direction").count(".") > 1:
                d = sub.get("direction")
                fr = re.findall(r"([A-Za-z_][A-Za-z0-9_]*)\.[xyz]", d)[0]
                for a in AX:
                    variant(lambda r, i=i, j=j, fr=fr, a=a: r[i][j].set("direction", f"{fr}.{a}"))
        for attr, zero in (("cm", "0, 0, 0"), ("joint", "0, 0, 0")):
            if el.get(attr) != zero:
                variant(lambda r, i=i, attr=attr, zero=zero: r[i].set(attr, zero))
        inert = el.get("inertia", "").split(",")
        if len(inert) == 6 and any(v.strip() != "0" for v in inert[3:]):
            variant(lambda r, i=i, d=inert: r[i].set("inertia", ", ".join(
                [v.strip() for v in d[:3]] + ["0"] * 3)))
        if len(inert) == 6 and any(v.strip() != "0" for v in inert[:3]) and el.get("mass") != "0":
            variant(lambda r, i=i: r[i].set("inertia", "0.1, 0.1, 0.1, 0, 0, 0"))
    # unused parameters, inputs, points
    used = set()
    for el in root:
        if el.tag not in ("parameter", "input", "point"):
            used |= _refs(el)
        elif el.tag == "parameter":
            used |= _refs(el) - {el.get("name")}
    for i, el in enumerate(root):
        if el.tag in ("parameter", "input", "point") and el.get("name") not in used:
            variant(lambda r, i=i: r.remove(r[i]))
    return out


def shrink(text, fails, log=print):
    """Greedy: keep applying the first candidate variant that still fails until none does."""
    steps = 0
    while True:
        for cand in _candidates(text):
            if fails(cand):
                text = cand
                steps += 1
                log(f"shrink step {steps}: {len(text)} characters")
                break
        else:
            return text


def signature(res):
    """What kind of failure a Result is: "mismatch", "crash" (kanefmu killed by a signal), the
    first kanefmu error message without its file:line:col, or "" for none."""
    if res.fail:
        return "mismatch"
    if not res.error:
        return ""
    if re.search(r"exited with -\d+", res.error):
        return "crash"
    m = re.search(r"error: (.*)", res.error)
    return "error: " + (m.group(1) if m else res.error.splitlines()[0])


def check_text(text, kanefmu, n_states=N_STATES, seed=0, tol=TOL):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "m.xml"
        p.write_text(text)
        return compare(p, kanefmu, Path(d) / "gen", n_states, seed, tol)


def failing_predicate(kanefmu, want, n_states=N_STATES, seed=0, tol=TOL):
    """fails(text): the text is a well-posed model (to the reference) that fails the same way
    as the original (signature `want`)."""
    def fails(text):
        if not well_posed(text, seed, n_states):
            return False
        return signature(check_text(text, kanefmu, n_states, seed, tol)) == want
    return fails


def main(argv):
    root = HERE.parents[1]
    cmd, seed = argv[1], int(argv[2])
    kanefmu = Path(argv[3]) if len(argv) > 3 else root / "build-rand" / "src" / "kanefmu"
    text = generate(seed)
    if cmd == "gen":
        sys.stdout.write(text)
        return 0
    if cmd == "check":
        res = check_text(text, kanefmu, seed=seed)
        print(f"worst {res.worst:.3g}", res.fail or res.error or "ok")
        return 0 if res.ok else 1
    if cmd == "shrink":
        res = check_text(text, kanefmu, seed=seed)
        want = signature(res)
        if not want:
            print(f"seed {seed} does not fail", file=sys.stderr)
            return 1
        print(f"seed {seed} fails: {want}", file=sys.stderr)
        small = shrink(text, failing_predicate(kanefmu, want, seed=seed),
                       log=lambda msg: print(msg, file=sys.stderr))
        if len(argv) > 4:
            Path(argv[4]).write_text(small)
        sys.stdout.write(small)
        res = check_text(small, kanefmu, seed=seed)
        print(res.fail or res.error, file=sys.stderr)
        return 0
    raise SystemExit(f"unknown command {cmd}")


if __name__ == "__main__":
    sys.exit(main(sys.argv))
