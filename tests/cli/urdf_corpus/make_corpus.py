#!/usr/bin/env python3
"""Writes the malformed-URDF corpus of tests/cli/test_urdf_corpus.py: one file per case and EXPECTED.

Each case is a URDF text with the marker @@ where the error must point, and text the message
must contain. The marker is removed; its line and column (1-based) are what the tool must print,
`file:line:col: error: ...`. The positions come from where the marker was put by hand, never
from the tool's output. Run it again after editing a case:

    python3 tests/cli/urdf_corpus/make_corpus.py
"""

from pathlib import Path

HERE = Path(__file__).resolve().parent

INERTIAL = ('<inertial><mass value="1"/>'
            '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>')


def link(name, inertial=INERTIAL):
    return f'  <link name="{name}">{inertial}</link>\n'


def joint(name, parent, child, type_="revolute", inner='<axis xyz="0 0 1"/>'):
    return (f'  <joint name="{name}" type="{type_}">\n'
            f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
            f'    {inner}\n  </joint>\n')


def robot(*parts):
    return '<?xml version="1.0"?>\n<robot name="r">\n' + "".join(parts) + "</robot>\n"


BASE = link("base", "")
OK_JOINT = joint("j1", "base", "l1")

CASES = [
    # ---- the tree ----------------------------------------------------------------------------
    ("tree_unknown_parent", robot(BASE, link("l1"), joint("j1", "@@basee", "l1")),
     "unknown parent link 'basee'"),
    ("tree_unknown_child", robot(BASE, link("l1"), joint("j1", "base", "@@l2")),
     "unknown child link 'l2'"),
    ("tree_two_roots", robot(BASE, link("l1"), "  @@<link name=\"stray\"/>\n", OK_JOINT),
     "two root links: 'stray' and 'base'"),
    ("tree_two_parents", robot(BASE, link("l1"), link("l2"), OK_JOINT, joint("j2", "l1", "l2"),
                               "  @@<joint name=\"j3\" type=\"revolute\"><parent link=\"base\"/>"
                               "<child link=\"l2\"/></joint>\n"),
     "link 'l2' is the child of joint 'j3' and of joint 'j2'"),
    ("tree_loop_detached", robot(BASE, link("l1"), link("l2"), joint("ja", "l1", "l2"),
                                 "  @@<joint name=\"jb\" type=\"revolute\"><parent link=\"l2\"/>"
                                 "<child link=\"l1\"/></joint>\n"),
     "link 'l1' is not connected to the root link 'base' (the joints form a loop)"),
    ("tree_loop_no_root", robot(link("a"), link("b"), joint("jab", "a", "b"),
                                "  @@<joint name=\"jba\" type=\"revolute\"><parent link=\"b\"/>"
                                "<child link=\"a\"/></joint>\n"),
     "the joints form a loop"),
    ("tree_self_joint", robot(BASE, link("l1"), OK_JOINT,
                              "  @@<joint name=\"js\" type=\"revolute\"><parent link=\"l1\"/>"
                              "<child link=\"l1\"/></joint>\n"),
     "joins link 'l1' to itself"),
    ("tree_no_links", '<?xml version="1.0"?>\n@@<robot name="r"/>\n', "the robot has no links"),
    # ---- joints ------------------------------------------------------------------------------
    ("joint_no_child", robot(BASE, link("l1"),
                             '  @@<joint name="j1" type="revolute"><parent link="base"/></joint>\n'),
     "joint 'j1' has no child link"),
    ("joint_no_parent", robot(BASE, link("l1"),
                              '  @@<joint name="j1" type="revolute"><child link="l1"/></joint>\n'),
     "joint 'j1' has no parent link"),
    ("joint_child_no_link", robot(BASE, link("l1"),
                                  '  <joint name="j1" type="revolute"><parent link="base"/>'
                                  '@@<child/></joint>\n'),
     "joint 'j1' has no child link"),
    ("joint_zero_axis", robot(BASE, link("l1"), joint("j1", "base", "l1", inner='<axis xyz="@@0 0 0"/>')),
     "joint 'j1': the axis is zero"),
    ("joint_zero_axis_prismatic", robot(BASE, link("l1"),
                                        joint("j1", "base", "l1", "prismatic", '<axis xyz="@@0 0 0"/>')),
     "the axis is zero"),
    ("joint_axis_two_numbers", robot(BASE, link("l1"), joint("j1", "base", "l1", inner='<axis xyz="@@1 0"/>')),
     "xyz of <axis> must be 3 finite numbers"),
    ("joint_axis_word", robot(BASE, link("l1"), joint("j1", "base", "l1", inner='<axis xyz="@@0 0 z"/>')),
     "xyz of <axis> must be 3 finite numbers"),
    ("joint_origin_four", robot(BASE, link("l1"),
                                joint("j1", "base", "l1", inner='<origin xyz="@@0 0 0 1"/>')),
     "xyz of <origin> must be 3 numbers"),
    ("joint_rpy_inf", robot(BASE, link("l1"), joint("j1", "base", "l1", inner='<origin rpy="@@0 inf 0"/>')),
     "rpy of <origin> must be 3 finite numbers"),
    ("joint_type_planar", robot(BASE, link("l1"), joint("j1", "base", "l1", "@@planar")),
     "type 'planar' is not supported"),
    ("joint_no_type", robot(BASE, link("l1"),
                            '  @@<joint name="j1"><parent link="base"/><child link="l1"/></joint>\n'),
     "joint 'j1' has no type"),
    ("joint_no_name", robot(BASE, link("l1"),
                            '  @@<joint type="fixed"><parent link="base"/><child link="l1"/></joint>\n'),
     "<joint> without a name"),
    ("joint_twice", robot(BASE, link("l1"), link("l2"), OK_JOINT,
                          '  <joint name="@@j1" type="revolute"><parent link="l1"/>'
                          '<child link="l2"/></joint>\n'),
     "joint 'j1' is defined twice (first at line 6)"),
    ("joint_mimic_unknown", robot(BASE, link("l1"),
                                  joint("j1", "base", "l1", inner='<mimic joint="@@j9"/>')),
     "joint 'j1' mimics unknown joint 'j9'"),
    ("joint_mimic_no_joint", robot(BASE, link("l1"), joint("j1", "base", "l1", inner="@@<mimic/>")),
     "<mimic> of joint 'j1' names no joint"),
    ("joint_damping_negative", robot(BASE, link("l1"),
                                     joint("j1", "base", "l1", inner='<dynamics damping="@@-1"/>')),
     "damping is negative"),
    ("joint_friction_negative", robot(BASE, link("l1"),
                                      joint("j1", "base", "l1", inner='<dynamics friction="@@-0.5"/>')),
     "friction is negative"),
    ("joint_moves_nothing", robot(BASE, link("l1", ""), "  @@" + OK_JOINT.lstrip()),
     "revolute joint 'j1' moves no mass or inertia"),
    ("joint_prismatic_no_mass", robot(BASE, link("l1", '<inertial><mass value="0"/><inertia ixx="1" '
                                                     'iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>'),
                                      "  @@" + joint("j1", "base", "l1", "prismatic").lstrip()),
     "prismatic joint 'j1' moves no mass"),
    # ---- links -------------------------------------------------------------------------------
    ("link_no_name", robot(BASE, "  @@<link/>\n"), "<link> without a name"),
    ("link_twice", robot(BASE, link("l1"), '  <link name="@@l1"/>\n', OK_JOINT),
     "link 'l1' is defined twice (first at line 4)"),
    ("link_mass_negative", robot(BASE, link("l1", '<inertial><mass value="@@-2"/><inertia ixx="1" iyy="1" '
                                                  'izz="1" ixy="0" ixz="0" iyz="0"/></inertial>'), OK_JOINT),
     "mass of link 'l1' is negative"),
    ("link_mass_nan", robot(BASE, link("l1", '<inertial><mass value="@@nan"/><inertia ixx="1" iyy="1" '
                                             'izz="1" ixy="0" ixz="0" iyz="0"/></inertial>'), OK_JOINT),
     "value of <mass> must be 1 finite number"),
    ("link_mass_no_value", robot(BASE, link("l1", '<inertial>@@<mass/><inertia ixx="1" iyy="1" '
                                                  'izz="1" ixy="0" ixz="0" iyz="0"/></inertial>'), OK_JOINT),
     "<mass> needs attribute 'value'"),
    ("link_no_mass", robot(BASE, link("l1", '@@<inertial><inertia ixx="1" iyy="1" izz="1" ixy="0" '
                                            'ixz="0" iyz="0"/></inertial>'), OK_JOINT),
     "<inertial> of link 'l1' has no <mass>"),
    ("link_no_inertia", robot(BASE, link("l1", '@@<inertial><mass value="1"/></inertial>'), OK_JOINT),
     "<inertial> of link 'l1' has no <inertia>"),
    ("link_inertia_missing_ixy", robot(BASE, link("l1", '<inertial><mass value="1"/>@@<inertia ixx="1" '
                                                        'iyy="1" izz="1" ixz="0" iyz="0"/></inertial>'),
                                       OK_JOINT),
     "<inertia> needs attribute 'ixy'"),
    ("link_inertia_negative", robot(BASE, link("l1", '<inertial><mass value="1"/>@@<inertia ixx="1" '
                                                     'iyy="1" izz="-1" ixy="0" ixz="0" iyz="0"/></inertial>'),
                                    OK_JOINT),
     "inertia of link 'l1' is not positive definite"),
    ("link_inertia_products", robot(BASE, link("l1", '<inertial><mass value="1"/>@@<inertia ixx="1" '
                                                     'iyy="1" izz="1" ixy="2" ixz="0" iyz="0"/></inertial>'),
                                    OK_JOINT),
     "is not positive definite"),
    ("link_inertia_word", robot(BASE, link("l1", '<inertial><mass value="1"/><inertia ixx="1" iyy="@@one" '
                                                 'izz="1" ixy="0" ixz="0" iyz="0"/></inertial>'), OK_JOINT),
     "iyy of <inertia> must be 1 finite number"),
    ("link_inertial_origin_bad", robot(BASE, link("l1", '<inertial><origin xyz="@@0,0,0"/><mass value="1"/>'
                                                        '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" '
                                                        'iyz="0"/></inertial>'), OK_JOINT),
     "xyz of <origin> must be 3 finite numbers"),
]


def main():
    for old in HERE.glob("*.urdf"):
        old.unlink()
    lines = []
    for name, text, msg in CASES:
        assert text.count("@@") == 1, name
        i = text.index("@@")
        line = text.count("\n", 0, i) + 1
        col = i - (text.rfind("\n", 0, i) + 1) + 1
        (HERE / f"{name}.urdf").write_text(text.replace("@@", ""))
        lines.append(f"{name}.urdf\t{line}\t{col}\t{msg}\n")
    (HERE / "EXPECTED").write_text("".join(lines))
    print(f"{len(CASES)} cases")


if __name__ == "__main__":
    main()
