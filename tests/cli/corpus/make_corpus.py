#!/usr/bin/env python3
"""Writes the malformed-model corpus of tests/cli/test_corpus.py: one file per case and EXPECTED.

Each case is a model text with the marker @@ where the error must point, and the text the error
message must contain. The marker is removed; its line and column (1-based, in bytes) are what
the tool must print, `file:line:col: error: ...`. The positions come from where the marker was
put by hand, never from the tool's output. Run it again after editing a case:

    python3 tests/cli/corpus/make_corpus.py
"""

from pathlib import Path

HERE = Path(__file__).resolve().parent
HEAD = '<?xml version="1.0"?>\n<model name="t">\n'
ARM = ('  <body name="arm" parent="N" mass="1" cm="0, 0, -1" inertia="1, 1, 1, 0, 0, 0">\n'
       '    <rotation dofs="h" axes="1"/>\n  </body>\n')


def model(*lines, arm=True):
    return HEAD + (ARM if arm else "") + "".join(l + "\n" for l in lines) + "</model>\n"


def body(attrs, inner='<rotation dofs="h2" axes="1"/>', name="b", parent="arm"):
    return (f'  <body name="{name}" parent="{parent}" mass="1" inertia="1, 1, 1, 0, 0, 0" {attrs}>\n'
            f"    {inner}\n  </body>")


CASES = [
    # ---- the file and its XML --------------------------------------------------------------
    ("xml_empty", "@@", "the model file is empty"),
    ("xml_blank", "@@   \n\n  \n", "the model file is empty"),
    ("xml_garbage", "@@this is not XML\n", "Start tag expected"),
    ("xml_nul", '<?xml version="1.0"?>\n<model name="t">@@\0</model>\n', "contains a NUL byte"),
    ("xml_unclosed", HEAD + '  <parameter name="a" value="1"/>\n@@', "Premature end of data"),
    ("xml_mismatch", HEAD + "  <body name=\"a\" parent=\"N\">\n  @@</bodyy>\n</model>\n",
     "does not close <body>"),
    ("xml_bare_amp", model('  <parameter name="a" value="1 @@& 2"/>'), "a bare '&'"),
    ("xml_lt_in_attr", model('  <parameter name="a" value="1 @@< 2"/>'), "'<' in an attribute value"),
    ("xml_dup_attr", model('  <parameter name="a" value="1" @@value="2"/>'), "attribute 'value' is given twice"),
    ("xml_two_roots", HEAD + "</model>\n@@<model name=\"u\"/>\n", "Extra content"),
    ("xml_bad_decl", '<?xml version="1.0"?>\n<?xml@@ version="1.0"?>\n<model name="t"/>\n',
     "XML declaration allowed only"),
    ("xml_entity_element", '<?xml version="1.0"?>\n<!DOCTYPE model [\n'
     '<!ENTITY arm \'<body name="arm" parent="N" mass="1"/>\'>\n]>\n<model name="t">\n  @@&arm;\n'
     '</model>\n', "the entity '&arm;' is not supported"),
    ("xml_entity_attribute", '<?xml version="1.0"?>\n<!DOCTYPE model [<!ENTITY one "1">]>\n'
     '<model name="t">\n  <parameter name="a" value="@@&one;"/>\n</model>\n',
     "the entity '&one;' is not supported"),
    ("xml_entity_bomb", '<?xml version="1.0"?>\n<!DOCTYPE model [\n<!ENTITY a "aaaaaaaaaa">\n'
     + "".join(f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">\n' for i in range(9))
     + ']>\n<model name="t">\n  <parameter name="p" value="@@&j;"/>\n</model>\n',
     "an entity that expands without bound"),
    # ---- the schema ------------------------------------------------------------------------
    ("schema_root", '<?xml version="1.0"?>\n@@<modell name="t"/>\n', "modell"),
    ("schema_unknown_element", model("  @@<bodie name=\"x\" parent=\"N\"/>"), "bodie"),
    ("schema_unknown_attr", model('  <parameter name="a" value="1" @@unit2="m"/>'), "unit2"),
    ("schema_missing_value", model('  @@<parameter name="a"/>'), "value"),
    ("schema_missing_name", model('  @@<parameter value="1"/>'), "name"),
    ("schema_bad_name", model('  <parameter name="@@1a" value="1"/>'), "1a"),
    ("schema_bad_axes", model(body("", '<rotation dofs="h2" axes="@@4"/>')), "4"),
    ("schema_bad_coordinates", model(body("", '<rotation dofs="a b c" axes="1 2 3" '
                                              'coordinates="@@quaternions"/>')), "quaternions"),
    ("euler_one_rotation", model(body("", '<rotation dofs="h2" axes="1" coordinates="@@euler"/>')),
     "coordinates=\"euler\" (Euler parameters) needs a joint of 3 rotations"),
    ("euler_nominal_of_an_angle", model(body("", '<rotation dofs="a b c" axes="1 2 3" '
                                                 'coordinates="euler"/>'),
                                        '  <nominal name="@@q_b" value="0.1"/>'),
     "'q_b' is an angle of body 'b', whose coordinates are Euler parameters"),
    ("schema_translation_dofs", model(body("", '<translation @@dofs="x" direction="arm.x"/>')),
     "has no attribute 'dofs'"),
    ("schema_input_start", model('  <input name="u1" start="@@abc"/>'), "abc"),
    ("schema_experiment_stop", model('  <experiment stop="@@soon"/>'), "soon"),
    ("schema_body_no_parent", model('  @@<body name="b" mass="1"/>'), "parent"),
    ("schema_text_content", model("  @@hello"), "<model> must not contain text"),
    ("schema_text_in_body", model(body("").replace("<rotation", "@@stray <rotation")),
     "<body> must not contain text"),
    # ---- names -----------------------------------------------------------------------------
    ("name_unknown", model('  <parameter name="a" value="@@bb + 1"/>'), "unknown name 'bb'"),
    ("name_typo", model('  <parameter name="alpha" value="1"/>', '  <parameter name="b" value="@@alpah"/>'),
     "did you mean 'alpha'?"),
    ("name_duplicate_param", model('  <parameter name="a" value="1"/>', '  <parameter name="@@a" value="2"/>'),
     "duplicate name 'a'"),
    ("name_duplicate_body", model('  <parameter name="arm" value="1"/>', arm=True).replace(
        '<parameter name="arm"', '<parameter name="@@arm"'), "duplicate name 'arm'"),
    ("name_dof_not_q", model('  <output name="o" value="@@h"/>'), "the coordinate of dof 'h' is 'q_h'"),
    ("name_dof_clash", model('  <parameter name="q_x" value="1"/>',
                             body("", '<translation dof="@@x" direction="arm.x"/>')),
     "dof 'x' makes coordinate 'q_x'"),
    ("name_unknown_body", model('  <output name="o" value="dot(@@arn.x, N.x)"/>'), "unknown body 'arn'"),
    ("name_not_body", model('  <parameter name="p" value="1"/>', '  <output name="o" value="dot(@@p.x, N.x)"/>'),
     "'p' in 'p.x' is a parameter, not a body"),
    ("name_no_part", model('  <output name="o" value="dot(pos(@@arm.top), N.x)"/>'), "has no part '.top'"),
    ("name_N_cm", model('  <output name="o" value="dot(pos(@@N.cm), N.x)"/>'), "N has no mass center"),
    ("name_unknown_function", model('  <parameter name="a" value="@@sine(1)"/>'), "did you mean 'sin'?"),
    # the energy functions (docs/model-format.md, "Energy")
    ("energy_args", model('  <output name="e" value="@@kinetic(arm)"/>'),
     "kinetic() takes 0 arguments, but has 1"),
    ("energy_no_parens", model('  <output name="e" value="2*@@gravity_potential"/>'),
     "'gravity_potential' is a function: write gravity_potential()"),
    ("energy_constant", model('  <parameter name="a" value="@@kinetic()"/>'),
     "must be constant (numbers and parameters), but uses kinetic()"),
    ("energy_typo", model('  <output name="e" value="@@kinetc() + 1"/>'), "did you mean 'kinetic'?"),
    ("name_param_as_function", model('  <parameter name="a" value="1"/>', '  <parameter name="b" value="@@a(1)"/>'),
     "'a' is a parameter, not a function"),
    ("name_nargs", model('  <parameter name="a" value="@@atan2(1)"/>'), "atan2() takes 2 arguments, but has 1"),
    ("name_later_param", model('  <parameter name="a" value="@@b"/>', '  <parameter name="b" value="1"/>'),
     "defined later"),
    ("name_self_param", model('  <parameter name="a" value="1 + @@a"/>'), "uses itself"),
    ("name_length_outside", model('  <output name="o" value="@@length"/>'), "only in the magnitude of a lineforce"),
    ("name_force_in_expr", model('  <moment name="M" body="arm" reaction="N" vector="arm.x"/>',
                                 '  <output name="o" value="@@M"/>'), "'M' is a force or moment"),
    ("name_unknown_parent", model('  <body name="b" parent="@@arx" mass="1"/>'), "arx"),
    ("name_unknown_point", model('  <force name="F" body="arm" point="@@tip" vector="N.x"/>'), "tip"),
    ("name_initial_unknown", model('  <initial name="@@q_k" value="1"/>'), "unknown name 'q_k'"),
    ("name_initial_param", model('  <parameter name="a" value="1"/>', '  <initial name="@@a" value="1"/>'),
     "'a' is a parameter"),
    ("name_small_unknown", model('  <small names="q_h @@u_k"/>'), "unknown name 'u_k'"),
    ("name_initial_twice", model('  <initial name="q_h" value="1"/>', '  <initial name="@@q_h" value="2"/>'),
     "is given twice"),
    # ---- types -----------------------------------------------------------------------------
    ("type_vector_mass", model(body('', name="b").replace('mass="1"', 'mass="@@arm.x"')),
     "must be a scalar, but 'arm.x' is a unit vector"),
    ("type_varying_mass", model(body('', name="b").replace('mass="1"', 'mass="@@q_h"')),
     "must be constant"),
    ("type_time_param", model('  <parameter name="a" value="@@t"/>'), "uses time 't'"),
    ("type_scalar_force", model('  <force name="F" body="arm" point="arm.cm" vector="@@3"/>'),
     "must be a vector, but this is a scalar"),
    ("type_vector_output", model('  <output name="o" value="@@arm.x"/>'), "must be a scalar, but this is a vector"),
    ("type_vec_times_vec", model('  <output name="o" value="dot(N.x @@* N.y, N.x)"/>'), "cannot multiply two vectors"),
    ("type_div_vector", model('  <output name="o" value="1 @@/ N.x"/>'), "cannot divide by a vector"),
    ("type_pow_vector", model('  <output name="o" value="dot(N.x @@^ 2, N.x)"/>'), "'^' needs scalars"),
    ("type_add_mixed", model('  <output name="o" value="dot(N.x @@+ 1, N.x)"/>'), "needs two scalars or two vectors"),
    ("type_cmp_outside_if", model('  <output name="o" value="q_h @@> 1"/>'), "allowed only as the first argument of if()"),
    ("type_if_not_cmp", model('  <output name="o" value="if(@@q_h, 1, 2)"/>'), "must be a comparison"),
    ("type_if_vector_branch", model('  <output name="o" value="dot(if(q_h > 0, @@N.x, N.y), N.x)"/>'),
     "the branches of if() must be scalars"),
    ("type_cmp_vector", model('  <output name="o" value="if(N.x @@> 0, 1, 2)"/>'), "needs scalars, but has a vector"),
    ("type_pos_of_scalar", model('  <output name="o" value="dot(pos(@@1 + 2), N.x)"/>'), "pos() needs the name of a point"),
    ("type_pos_of_body", model('  <output name="o" value="dot(pos(@@arm), N.x)"/>'), "pos() needs a point, but 'arm' is a body"),
    ("type_angvel_of_point", model('  <output name="o" value="dot(angvel(@@arm.cm), N.x)"/>'),
     "angvel() needs a body, but 'arm.cm' is a point"),
    ("type_point_as_value", model('  <output name="o" value="@@arm.cm"/>'), "'arm.cm' is a point, not a value"),
    ("type_body_as_value", model('  <output name="o" value="@@arm"/>'), "'arm' is a body, not a value"),
    ("type_sin_vector", model('  <output name="o" value="sin(@@N.x)"/>'), "sin() needs a scalar argument"),
    ("type_dot_scalars", model('  <output name="o" value="dot(@@1, 2)"/>'), "dot() needs vector arguments"),
    ("type_kinematic_param", model('  <parameter name="a" value="dot(@@pos(arm.cm), N.x)"/>'), "must be constant"),
    ("type_gravity_scalar", model('  <gravity vector="@@9.81"/>'), "gravity must be a vector"),
    ("type_direction_moving", model(body("", '<translation dof="x" direction="@@b.x"/>')),
     "moves with 'b'"),
    ("type_direction_rotating", model(body("", '<rotation dofs="h2" axes="1" rot="@@N.y"/>')),
     "turns relative to it"),
    ("type_cm_count", model(body('cm="@@0, 0"')), "needs 3 comma-separated values, but has 2"),
    ("type_inertia_count", model(body('', name="b").replace('inertia="1, 1, 1, 0, 0, 0"', 'inertia="1, 1, 1, 0, 0, 0, @@0"')),
     "needs 6 comma-separated values, but has 7"),
    ("type_syntax_paren", model('  <parameter name="a" value="@@(1 + 2"/>'), "'(' is never closed"),
    ("type_syntax_operator", model('  <parameter name="a" value="1 + @@* 2"/>'), "expected an expression, found '*'"),
    ("type_syntax_number", model('  <parameter name="a" value="@@1e"/>'), "malformed number: expected exponent digits"),
    ("type_syntax_char", model('  <parameter name="a" value="1 @@$ 2"/>'), "unexpected character '$' in expression"),
    # ---- values ----------------------------------------------------------------------------
    ("value_mass_negative", model(body('', name="b").replace('mass="1"', 'mass="@@-2"')), "is negative (-2)"),
    ("value_mass_inf", model(body('', name="b").replace('mass="1"', 'mass="@@1e308*10"')), "is not a finite number"),
    ("value_param_div0", model('  <parameter name="a" value="@@1/0"/>'), "is not a finite number"),
    ("value_param_nan", model('  <parameter name="a" value="@@0/0"/>'), "is not a finite number"),
    ("value_param_sqrt", model('  <parameter name="a" value="@@sqrt(-1)"/>'), "is not a finite number"),
    ("value_inertia_negative", model(body('').replace('inertia="1, 1, 1, 0, 0, 0"', 'inertia="@@-1, 1, 1, 0, 0, 0"')),
     "not positive semi-definite"),
    ("value_inertia_inf", model(body('').replace('inertia="1, 1, 1, 0, 0, 0"', 'inertia="1, @@1e308*10, 1, 0, 0, 0"')),
     "Iyy = inf is not a finite number"),
    ("value_inertia_nan", model(body('').replace('inertia="1, 1, 1, 0, 0, 0"', 'inertia="1, 1, 1, 0, 0, (@@1e308*10)*0"')),
     "Iyz = nan is not a finite number"),
    ("value_cm_inf", model(body('cm="0, @@1e308*10, 0"')), "cm of body 'b': y = inf is not a finite number"),
    ("value_joint_inf", model(body('joint="0, 0, @@-1e308*10"')), "joint of body 'b': z = -inf is not a finite number"),
    ("value_point_inf", model('  <point name="P" body="arm" at="@@1e308*1e308, 0, 0"/>'),
     "position of point 'P': x = inf is not a finite number"),
    ("value_point_nan", model('  <parameter name="big" value="1e308"/>',
                              '  <point name="P" body="arm" at="0, 0, @@big*10 - big*10"/>'),
     "position of point 'P': z = nan is not a finite number"),
    ("value_initial_inf", model('  <initial name="q_h" value="@@1e308*10"/>'), "initial value of 'q_h' is not a finite number"),
    ("value_direction_zero", model(body("", '<translation dof="x" direction="@@0*arm.x"/>')), "is zero"),
    ("value_direction_nan", model(body("", '<translation dof="x" direction="@@(0/0)*arm.x"/>')), "direction of translation 'x' is not finite"),
    ("value_direction_inf", model('  <parameter name="big" value="1e308"/>',
                                  body("", '<translation dof="x" direction="@@big*10*arm.x"/>')),
     "direction of translation 'x' is not finite"),
    ("value_directions_parallel", model(body("", '<translation dof="x" direction="arm.x"/>\n'
                                             '    <translation dof="y" direction="@@2*arm.x"/>')), "are parallel"),
    ("value_directions_plane", model(body("", '<translation dof="x" direction="arm.x"/>\n'
                                          '    <translation dof="y" direction="arm.y"/>\n'
                                          '    <translation dof="z" direction="@@arm.x + arm.y"/>')),
     "lie in one plane"),
    ("value_rot_zero", model(body("", '<rotation dofs="h2" axes="1" rot="@@0*arm.x"/>')), "rot of body 'b' is zero"),
    ("value_rot_inf", model('  <parameter name="big" value="1e308"/>',
                            body("", '<rotation dofs="h2" axes="1" rot="@@big*10*arm.x"/>')), "rot of body 'b' is not finite"),
    ("value_ref_parallel", model(body("", '<rotation dofs="h2" axes="1" rot="arm.y" ref="@@-arm.y"/>')),
     "ref of body 'b' is parallel to rot"),
    ("value_rot_default_ref", model(body("", '<rotation dofs="h2" axes="1" rot="@@arm.y"/>')),
     "is parallel to the default ref"),
    ("value_gravity_inf", model('  <gravity vector="@@1e308*10*N.z"/>'), "gravity is not finite"),
    # ---- structure -------------------------------------------------------------------------
    ("tree_own_parent", model('  <body name="b" parent="@@b" mass="1"/>'), "cannot be its own parent"),
    ("tree_cycle", model('  <body name="b" parent="@@c" mass="1"/>', '  <body name="c" parent="b" mass="1"/>'),
     "bodies form a parent cycle"),
    ("tree_later_parent", model('  <body name="b" parent="@@c" mass="1"/>', '  <body name="c" parent="N" mass="1"/>'),
     "comes before its parent 'c'"),
    ("load_point_elsewhere", model('  <force name="F" body="N" point="@@arm.cm" vector="N.x"/>'),
     "is fixed in 'arm', not in 'N'"),
    ("load_reaction_self", model('  <moment name="M" body="arm" reaction="@@arm" vector="arm.x"/>'),
     "has its reaction on the body it acts on"),
    ("load_lineforce_self", model('  <lineforce name="S" point1="arm.cm" point2="@@arm.cm" magnitude="1"/>'),
     "joins point 'arm.cm' to itself"),
    ("load_lineforce_vector", model('  <lineforce name="S" point1="N.origin" point2="arm.cm" magnitude="@@N.x"/>'),
     "must be a scalar, but this is a vector"),
    ("exp_stop_before_start", model('  <experiment start="1" stop="@@0.5"/>'), "must be after start"),
    ("exp_step_zero", model('  <experiment start="0" stop="1" step="@@0"/>'), "step must be positive"),
    ("exp_tolerance_negative", model('  <experiment start="0" stop="1" tolerance="@@-1e-6"/>'), "tolerance must be positive"),
    ("frame_self_reference", model(body("", '<rotation dofs="h2" axes="1" rot="@@b.y"/>')), "moves with 'b'"),
    # ---- the formalism -----------------------------------------------------------------------
    ("mass_singular_translation", model('  <body name="leaf" parent="arm" joint="0, 0, 1">',
                                        '    <translation dof="@@x" direction="arm.x"/>', "  </body>"),
     "the mass matrix is singular: translation 'x' of body 'leaf' moves no mass"),
    ("mass_singular_rotation", model('  <body name="leaf" parent="arm" joint="0, 0, 1">',
                                     '    <rotation dofs="@@s" axes="2"/>', "  </body>"),
     "the mass matrix is singular: rotation 's' of body 'leaf' turns no mass or inertia"),
    ("mass_singular_on_axis", model('  <body name="leaf" parent="arm" mass="2" joint="0, 0, 1">',
                                    '    <rotation dofs="@@s" axes="3"/>', "  </body>"),
     "the mass matrix is singular: rotation 's' of body 'leaf'"),
]


def main():
    for old in HERE.glob("*.xml"):
        old.unlink()
    lines = ["# file<TAB>line:col<TAB>text the error message must contain (written by make_corpus.py)"]
    names = set()
    for name, text, msg in CASES:
        assert name not in names, name
        names.add(name)
        assert text.count("@@") == 1, name
        at = text.index("@@")
        before = text[:at].encode()
        line = before.count(b"\n") + 1
        col = len(before) - (before.rfind(b"\n") + 1) + 1
        (HERE / f"{name}.xml").write_bytes(text.replace("@@", "").encode())
        lines.append(f"{name}.xml\t{line}:{col}\t{msg}")
    (HERE / "EXPECTED").write_text("\n".join(lines) + "\n")
    print(f"{len(CASES)} cases")


if __name__ == "__main__":
    main()
