#!/usr/bin/env python3
"""A humanoid-like tree of 30 bodies as URDF, for tests/bench/bench_scale_tree.py and
tests/formalism/test_humanoid_tree.py.

    .venv/bin/python tests/formalism/humanoid_tree.py [-o tree.urdf]

The pelvis is the root link (fixed to N); from it hang two legs of six hinges (hip yaw, roll,
pitch, knee, ankle pitch, roll) and rises a waist of two (yaw, pitch) carrying the chest, from
which a neck of two (yaw, pitch) carries the head and two arms of seven hinges (shoulder pitch,
roll, yaw, elbow, wrist yaw, pitch, roll): 30 links on 30 revolute joints. Every link has its
own mass, an offset mass center and a full inertia (products of inertia, principal axes turned);
the joint origins are offset along all three axes, some are turned by rpy angles (the shoulders,
the hip yaws) and some joint axes lie off the frame's axes (the hip yaws, the ankle rolls, the
wrist rolls, the neck pitch), so the three readers must all turn the link data into the axis.
The tilted axes are unit vectors of Pythagorean triples (0.28, 0.96), written exactly, so no
reader's normalisation changes them. Left and right differ (not mirror images) so nothing cancels. The values come from a numpy
generator seeded with SEED and are written with 6 significant digits: the file is the model,
and is the same at every run.

Joint names start with a two-digit number in depth-first order (j01_... to j30_...), so that
the file order, the depth-first order and the alphabetical order of the joints coincide: each
reader then numbers the degrees of freedom the same way (Pinocchio orders a link's children by
joint name, MuJoCo and kanefmu by the file). Joints are `revolute` with limits of +-pi (which
no reader enforces in forward dynamics: kanefmu ignores them, Pinocchio's aba does not apply
them, the benchmark turns MuJoCo's constraints off).
"""

import argparse
import sys

import numpy as np

SEED = 8

# (link, parent, joint origin xyz [m], origin rpy [rad], axis, mass [kg], size [m])
# size: the link's extent along its frame's axes (the inertia is a box's of that size, turned)
_SIDE = {"l": 1.0, "r": -1.0}


def _links():
    out = []

    def add(name, parent, xyz, rpy, axis, mass, size):
        out.append((name, parent, xyz, rpy, axis, mass, size))

    for s, sg in _SIDE.items():
        add(f"{s}_hip_yaw", "pelvis", (0.0, 0.09 * sg, -0.06), (0.0, 0.12, 0.0),
            (0.0, -0.28 * sg, 0.96), 1.2, (0.08, 0.08, 0.06))
        add(f"{s}_hip_roll", f"{s}_hip_yaw", (0.01, 0.0, -0.07), (0, 0, 0), (1, 0, 0), 1.4,
            (0.1, 0.08, 0.08))
        add(f"{s}_hip_pitch", f"{s}_hip_roll", (0.0, 0.02 * sg, -0.03), (0, 0, 0), (0, 1, 0), 4.5,
            (0.12, 0.12, 0.4))
        add(f"{s}_knee", f"{s}_hip_pitch", (0.015, 0.0, -0.42), (0, 0, 0), (0, 1, 0), 3.1,
            (0.1, 0.1, 0.4))
        add(f"{s}_ankle_pitch", f"{s}_knee", (-0.01, 0.005 * sg, -0.41), (0, 0, 0), (0, 1, 0),
            0.6, (0.06, 0.06, 0.05))
        add(f"{s}_ankle_roll", f"{s}_ankle_pitch", (0.02, 0.0, -0.04), (0, 0, 0),
            (0.96, 0.0, 0.28), 1.1, (0.22, 0.1, 0.05))
    add("waist_yaw", "pelvis", (-0.02, 0.0, 0.1), (0, 0, 0), (0, 0, 1), 2.0, (0.2, 0.25, 0.1))
    add("chest", "waist_yaw", (0.0, 0.0, 0.12), (0, 0, 0), (0, 1, 0), 12.0, (0.25, 0.35, 0.4))
    add("neck", "chest", (0.01, 0.0, 0.35), (0, 0, 0), (0, 0, 1), 0.8, (0.06, 0.06, 0.1))
    add("head", "neck", (0.0, 0.0, 0.08), (0, 0, 0), (0.28, 0.96, 0.0), 3.5, (0.18, 0.16, 0.22))
    for s, sg in _SIDE.items():
        add(f"{s}_shoulder_pitch", "chest", (0.0, 0.2 * sg, 0.28), (0.25 * sg, 0.0, 0.0),
            (0, 1, 0), 1.0, (0.08, 0.08, 0.08))
        add(f"{s}_shoulder_roll", f"{s}_shoulder_pitch", (0.0, 0.05 * sg, 0.0), (0, 0, 0),
            (1, 0, 0), 0.9, (0.08, 0.08, 0.1))
        add(f"{s}_upper_arm", f"{s}_shoulder_roll", (0.0, 0.0, -0.1), (0, 0, 0), (0, 0, 1), 1.8,
            (0.07, 0.07, 0.28))
        add(f"{s}_forearm", f"{s}_upper_arm", (0.02, 0.0, -0.2), (0, 0, 0), (0, 1, 0), 1.2,
            (0.06, 0.06, 0.25))
        add(f"{s}_wrist_yaw", f"{s}_forearm", (0.0, 0.0, -0.22), (0, 0, 0), (0, 0, 1), 0.4,
            (0.05, 0.05, 0.05))
        add(f"{s}_wrist_pitch", f"{s}_wrist_yaw", (0.0, 0.0, -0.03), (0, 0, 0), (0, 1, 0), 0.3,
            (0.05, 0.05, 0.04))
        add(f"{s}_hand", f"{s}_wrist_pitch", (0.0, 0.0, -0.04), (0.0, 0.0, 0.3 * sg),
            (0.96, 0.0, -0.28), 0.5, (0.1, 0.04, 0.12))
    return out


def _order(links):
    """depth-first pre-order from the pelvis, children in the order listed"""
    kids = {}
    for ln in links:
        kids.setdefault(ln[1], []).append(ln)
    out = []

    def walk(parent):
        for ln in kids.get(parent, []):
            out.append(ln)
            walk(ln[0])

    walk("pelvis")
    return out


def _rotation(rng):
    a = rng.normal(size=(3, 3))
    q, r = np.linalg.qr(a)
    return q * np.sign(np.diag(r))


def _n(x):
    s = f"{x:.6g}"
    return "0" if s in ("0", "-0") else s


def _inertial(rng, mass, size):
    """(mass, mass center, rpy of the principal axes, principal moments) as text"""
    # a box of about that size (varied per axis): a physical inertia (triangle inequality)
    sx, sy, sz = np.array(size) * rng.uniform(0.85, 1.15, 3)
    d = mass / 12.0 * np.array([sy * sy + sz * sz, sx * sx + sz * sz, sx * sx + sy * sy])
    # principal axes turned off the link frame by the rpy angles of the <inertial> origin: in
    # the link frame the inertia has products
    rpy = rng.uniform(-0.5, 0.5, 3)
    c = rng.uniform(-0.25, 0.25, 3) * np.array(size)
    m = mass * rng.uniform(0.9, 1.1)
    return _n(m), [_n(v) for v in c], [_n(v) for v in rpy], [_n(v) for v in d]


def tree():
    """The links as text, depth-first: dicts of name, parent, joint, xyz, rpy, axis (joint
    origin and axis) and mass, com, irpy, diag (inertial); the pelvis first, without a joint."""
    rng = np.random.default_rng(SEED)
    m, c, r, d = _inertial(rng, 8.0, (0.2, 0.3, 0.15))
    out = [dict(name="pelvis", parent=None, mass=m, com=c, irpy=r, diag=d)]
    links = _order(_links())
    assert len(links) == 30
    for k, (name, parent, xyz, rpy, axis, mass, size) in enumerate(links, 1):
        m, c, r, d = _inertial(rng, mass, size)
        out.append(dict(name=name, parent=parent, joint=f"j{k:02d}_{name}",
                        xyz=[_n(v) for v in xyz], rpy=[_n(v) for v in rpy],
                        axis=[_n(v) for v in axis], mass=m, com=c, irpy=r, diag=d))
    return out


def urdf() -> str:
    out = ['<?xml version="1.0"?>',
           "<!-- Generated by tests/formalism/humanoid_tree.py: a humanoid-like tree of 30 "
           "bodies. -->",
           '<robot name="humanoid30">']
    for ln in tree():
        d = ln["diag"]
        out += [f'  <link name="{ln["name"]}">', "    <inertial>",
                f'      <origin xyz="{" ".join(ln["com"])}" rpy="{" ".join(ln["irpy"])}"/>',
                f'      <mass value="{ln["mass"]}"/>',
                f'      <inertia ixx="{d[0]}" ixy="0" ixz="0" iyy="{d[1]}" iyz="0" '
                f'izz="{d[2]}"/>', "    </inertial>", "  </link>"]
        if ln["parent"] is None:
            continue
        out += [f'  <joint name="{ln["joint"]}" type="revolute">',
                f'    <parent link="{ln["parent"]}"/>', f'    <child link="{ln["name"]}"/>',
                f'    <origin xyz="{" ".join(ln["xyz"])}" rpy="{" ".join(ln["rpy"])}"/>',
                f'    <axis xyz="{" ".join(ln["axis"])}"/>',
                '    <limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/>',
                "  </joint>"]
    out.append("</robot>")
    return "\n".join(out) + "\n"


def mjcf() -> str:
    """The same tree in MuJoCo's MJCF, transliterated: MuJoCo 3.3.7's URDF import drops the
    rotation of <inertial><origin rpy> (google-deepmind/mujoco#3559), and given a full inertia
    matrix instead it diagonalises it to about 2e-7 only. Here the inertia is given as MuJoCo
    stores it (principal moments and the frame's angles), and eulerseq XYZ (rotations about the
    fixed x, y, z axes) is URDF's rpy. Contacts and constraints (the joint limits) are off."""
    links = tree()
    kids = {}
    for ln in links[1:]:
        kids.setdefault(ln["parent"], []).append(ln)
    out = ['<mujoco model="humanoid30">', '  <compiler angle="radian" eulerseq="XYZ"/>',
           '  <option gravity="0 0 -9.81">',
           '    <flag contact="disable" constraint="disable"/>', "  </option>", "  <worldbody>"]

    def body(ln, ind, joint):
        pos = f' pos="{" ".join(ln["xyz"])}" euler="{" ".join(ln["rpy"])}"' if joint else ""
        out.append(f'{ind}<body name="{ln["name"]}"{pos}>')
        if joint:
            out.append(f'{ind}  <joint name="{ln["joint"]}" type="hinge" '
                       f'axis="{" ".join(ln["axis"])}"/>')
        out.append(f'{ind}  <inertial pos="{" ".join(ln["com"])}" euler="{" ".join(ln["irpy"])}" '
                   f'mass="{ln["mass"]}" diaginertia="{" ".join(ln["diag"])}"/>')
        for k in kids.get(ln["name"], []):
            body(k, ind + "  ", True)
        out.append(f"{ind}</body>")

    body(links[0], "    ", False)
    out += ["  </worldbody>", "</mujoco>"]
    return "\n".join(out) + "\n"


def joint_names():
    return [ln["joint"] for ln in tree()[1:]]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output")
    ap.add_argument("--mjcf", action="store_true", help="write MuJoCo's MJCF instead")
    a = ap.parse_args(argv)
    text = mjcf() if a.mjcf else urdf()
    if a.output:
        with open(a.output, "w") as f:
            f.write(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
