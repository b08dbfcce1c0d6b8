"""Reads a kanefmu model file (docs/model-format.md) into plain Python objects.

Only structure and names are resolved here; numbers that depend on parameters are evaluated by
`ref.dynamics.Reference`, which takes a parameter vector. Written for the reference only (it uses
xml.etree and tests/ref/expr.py, nothing of src/model/).
"""

from dataclasses import dataclass, field
import xml.etree.ElementTree as ET

from . import expr as ex


class ModelError(ValueError):
    pass


@dataclass
class Param:
    name: str
    expr: tuple


@dataclass
class Input:
    name: str
    start: float


@dataclass
class Dof:
    name: str
    body: int          # owning body
    rotation: bool     # False: translation
    slot: int          # position within its joint's translations or rotations


@dataclass
class Body:
    name: str
    parent: int                      # -1 = N
    mass: tuple
    cm: list                         # 3 scalar trees, body frame from body origin
    inertia: list                    # 6 trees: Ixx Iyy Izz Ixy Ixz Iyz
    joint: list                      # 3 trees, parent frame from parent origin
    trans: list = field(default_factory=list)   # [(dof index, direction tree)]
    rot_dofs: list = field(default_factory=list)
    rot_axes: list = field(default_factory=list)  # 0-based
    rot: tuple = None                # d_rot tree or None
    ref: tuple = None                # d_ref tree or None
    euler: bool = False              # coordinates="euler": four Euler parameters
    children: list = field(default_factory=list)


@dataclass
class PointDef:
    name: str
    body: int          # -1 = N
    at: object         # 3 trees in the body frame, or "origin" / "cm" for <body>.origin / .cm


@dataclass
class Load:
    kind: str          # "force", "moment", "lineforce"
    name: str
    body: int = -1     # force, moment
    point: str = None  # force: point name; lineforce: point1
    point2: str = None
    reaction: int = None  # None = no reaction; -1 = N
    expr: tuple = None


@dataclass
class Output:
    name: str
    expr: tuple


@dataclass
class Model:
    name: str
    params: list
    inputs: list
    bodies: list
    dofs: list
    points: dict       # name -> PointDef (named points only; origin/cm resolved on demand)
    loads: list
    outputs: list
    gravity: tuple     # vector tree or None
    small: list        # names as written (q_x / u_x)
    path: str = ""
    initial: list = field(default_factory=list)  # (q_x / u_x, constant tree) in file order

    def body_index(self, name):
        if name == "N":
            return -1
        for i, b in enumerate(self.bodies):
            if b.name == name:
                return i
        raise ModelError(f"no body named {name!r}")

    def point(self, name):
        """PointDef for a named point, <body>.origin or <body>.cm."""
        if name in self.points:
            return self.points[name]
        if "." in name:
            bname, what = name.rsplit(".", 1)
            if what in ("origin", "cm"):
                b = self.body_index(bname)
                if what == "cm" and b == -1:
                    raise ModelError("N has no mass center")
                return PointDef(name, b, what)
        raise ModelError(f"no point named {name!r}")

    def dof_index(self, name):
        for i, d in enumerate(self.dofs):
            if d.name == name:
                return i
        raise ModelError(f"no degree of freedom named {name!r}")


def _attr(el, name, default=None, required=False):
    v = el.get(name)
    if v is None:
        if required:
            raise ModelError(f"<{el.tag}> needs attribute {name!r}")
        return default
    return v


def _expr(text):
    return ex.parse(text)


_KNOWN = {
    "model": {"name", "description"},
    "parameter": {"name", "value", "unit", "description"},
    "input": {"name", "start", "unit", "description"},
    "gravity": {"vector"},
    "body": {"name", "parent", "mass", "cm", "inertia", "joint", "description"},
    "translation": {"dof", "direction"},
    "rotation": {"dofs", "axes", "rot", "ref", "coordinates"},
    "point": {"name", "body", "at", "description"},
    "force": {"name", "body", "point", "vector", "reaction", "description"},
    "lineforce": {"name", "point1", "point2", "magnitude", "description"},
    "moment": {"name", "body", "vector", "reaction", "description"},
    "small": {"names"},
    "initial": {"name", "value"},
    "nominal": {"name", "value"},  # a tolerance scale for the FMU: no part of the dynamics
    "output": {"name", "value", "unit", "description"},
    "experiment": {"start", "stop", "step", "tolerance"},
}


def _check_attrs(el):
    if el.tag not in _KNOWN:
        raise ModelError(f"unknown element <{el.tag}>")
    extra = set(el.attrib) - _KNOWN[el.tag]
    if extra:
        raise ModelError(f"<{el.tag}> has unknown attribute(s) {sorted(extra)}")


def read_string(text, path="<string>"):
    root = ET.fromstring(text)
    return _read(root, path)


def read_file(path):
    return _read(ET.parse(path).getroot(), str(path))


def _read(root, path):
    if root.tag != "model":
        raise ModelError("the root element must be <model>")
    _check_attrs(root)
    params, inputs, bodies, dofs, loads, outputs, small = [], [], [], [], [], [], []
    points = {}
    gravity = None
    initial = []
    experiment = False
    bnames = {}
    for el in root:
        _check_attrs(el)
        tag = el.tag
        if tag == "parameter":
            params.append(Param(_attr(el, "name", required=True),
                                _expr(_attr(el, "value", required=True))))
        elif tag == "input":
            inputs.append(Input(_attr(el, "name", required=True), float(_attr(el, "start", "0"))))
        elif tag == "gravity":
            if gravity is not None:
                raise ModelError("gravity given twice")
            gravity = _expr(_attr(el, "vector", required=True))
        elif tag == "body":
            name = _attr(el, "name", required=True)
            if name == "N" or name in bnames:
                raise ModelError(f"body name {name!r} used twice (or N)")
            pname = _attr(el, "parent", required=True)
            if pname != "N" and pname not in bnames:
                raise ModelError(f"body {name!r}: parent {pname!r} is not an earlier body")
            parent = -1 if pname == "N" else bnames[pname]
            b = Body(name, parent,
                     _expr(_attr(el, "mass", "0")),
                     ex.parse_list(_attr(el, "cm", "0,0,0"), 3),
                     ex.parse_list(_attr(el, "inertia", "0,0,0,0,0,0"), 6),
                     ex.parse_list(_attr(el, "joint", "0,0,0"), 3))
            idx = len(bodies)
            trans, rots = [], []
            for sub in el:
                _check_attrs(sub)
                if sub.tag == "translation":
                    trans.append(sub)
                elif sub.tag == "rotation":
                    rots.append(sub)
                else:
                    raise ModelError(f"<{sub.tag}> inside <body>")
            if len(trans) > 3 or len(rots) > 1:
                raise ModelError(f"body {name!r}: at most 3 translations and 1 rotation")
            # coordinates: translations (in file order), then rotations
            for k, t in enumerate(trans):
                dof = Dof(_attr(t, "dof", required=True), idx, False, k)
                b.trans.append((len(dofs), _expr(_attr(t, "direction", required=True))))
                dofs.append(dof)
            if rots:
                r = rots[0]
                names = _attr(r, "dofs", required=True).replace(",", " ").split()
                axes_text = _attr(r, "axes", required=True).replace(",", " ")
                axes = [int(a) - 1 for a in axes_text.split()]
                if len(names) not in (1, 3) or len(axes) != len(names):
                    raise ModelError(f"body {name!r}: rotation needs 1 or 3 dofs and as many axes")
                if any(a not in (0, 1, 2) for a in axes):
                    raise ModelError(f"body {name!r}: axes are 1, 2 or 3")
                if any(axes[i] == axes[i + 1] for i in range(len(axes) - 1)):
                    raise ModelError(f"body {name!r}: two consecutive rotations about one axis")
                for k, n in enumerate(names):
                    b.rot_dofs.append(len(dofs))
                    dofs.append(Dof(n, idx, True, k))
                b.rot_axes = axes
                coords = _attr(r, "coordinates", "angles")
                if coords not in ("angles", "euler") or (coords == "euler" and len(axes) != 3):
                    raise ModelError(f"body {name!r}: coordinates is 'angles', or 'euler' with 3 "
                                     "rotations")
                b.euler = coords == "euler"
                rot, ref = _attr(r, "rot"), _attr(r, "ref")
                b.rot = _expr(rot) if rot is not None else None
                b.ref = _expr(ref) if ref is not None else None
            bodies.append(b)
            bnames[name] = idx
            if parent >= 0:
                bodies[parent].children.append(idx)
        elif tag == "point":
            name = _attr(el, "name", required=True)
            if name in points:
                raise ModelError(f"point {name!r} defined twice")
            points[name] = PointDef(name, _attr(el, "body", required=True),
                                    ex.parse_list(_attr(el, "at", required=True), 3))
        elif tag == "force":
            loads.append(Load("force", _attr(el, "name", required=True),
                              body=_attr(el, "body", required=True),
                              point=_attr(el, "point", required=True),
                              reaction=_attr(el, "reaction"),
                              expr=_expr(_attr(el, "vector", required=True))))
        elif tag == "moment":
            loads.append(Load("moment", _attr(el, "name", required=True),
                              body=_attr(el, "body", required=True),
                              reaction=_attr(el, "reaction"),
                              expr=_expr(_attr(el, "vector", required=True))))
        elif tag == "lineforce":
            loads.append(Load("lineforce", _attr(el, "name", required=True),
                              point=_attr(el, "point1", required=True),
                              point2=_attr(el, "point2", required=True),
                              expr=_expr(_attr(el, "magnitude", required=True))))
        elif tag == "small":
            small.extend(_attr(el, "names", required=True).split())
        elif tag == "output":
            outputs.append(Output(_attr(el, "name", required=True),
                                  _expr(_attr(el, "value", required=True))))
        elif tag == "initial":
            initial.append((_attr(el, "name", required=True),
                            _expr(_attr(el, "value", required=True))))
        elif tag == "nominal":
            pass
        elif tag == "experiment":
            if experiment:
                raise ModelError("experiment given twice")
            experiment = True
    m = Model(_attr(root, "name", required=True), params, inputs, bodies, dofs, points, loads,
              outputs, gravity, small, path, initial)
    # resolve body names now that every body is known
    for p in m.points.values():
        p.body = m.body_index(p.body)
    for ld in loads:
        if ld.kind != "lineforce":
            ld.body = m.body_index(ld.body)
            if ld.body == -1:
                raise ModelError(f"{ld.kind} {ld.name!r} acts on N")
            if ld.reaction is not None:
                ld.reaction = m.body_index(ld.reaction)
        if ld.kind == "force":
            pt = m.point(ld.point)
            if pt.body != ld.body:
                raise ModelError(f"force {ld.name!r}: point {ld.point!r} is not fixed in its body")
        if ld.kind == "lineforce":
            m.point(ld.point)
            m.point(ld.point2)
    # one namespace for everything named (docs/model-format.md, "Names")
    seen = set()
    for n in [p.name for p in params] + [i.name for i in inputs] + [b.name for b in bodies] + \
             list(points) + [ld.name for ld in loads] + [o.name for o in outputs] + \
             [f"q_{d.name}" for d in dofs] + [f"u_{d.name}" for d in dofs]:
        if n in seen or n in ("N", "t", "length", "length_rate"):
            raise ModelError(f"name {n!r} defined twice or reserved")
        seen.add(n)
    states = {f"q_{d.name}" for d in dofs} | {f"u_{d.name}" for d in dofs}
    for s in small:
        if s not in states:
            raise ModelError(f"small: {s!r} is not a coordinate or speed")
    given = [n for n, _ in initial]
    for s in given:
        if s not in states:
            raise ModelError(f"initial: {s!r} is not a coordinate or speed")
        if given.count(s) > 1:
            raise ModelError(f"initial: {s!r} given twice")
    return m
