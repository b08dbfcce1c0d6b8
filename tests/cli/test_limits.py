"""Limits and injections of issue 12, through the built tool: each refusal names the limit and
the place; nothing grows without bound; the model's path cannot inject code into the FMU.

The large models are written here, at test time, not kept in the tree."""

import os
import re
import shutil
import subprocess

import pytest

HEAD = '<?xml version="1.0"?>\n<model name="big">\n'


def run(kanefmu, *args, env=None, cwd=None, timeout=120):
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run([str(kanefmu), *args], capture_output=True, text=True, env=e, cwd=cwd,
                          timeout=timeout)


def chain(n):
    lines = [HEAD]
    for k in range(1, n + 1):
        parent = "N" if k == 1 else f"l{k - 1}"
        lines.append(f'<body name="l{k}" parent="{parent}" mass="1" cm="0, 0, -0.5" '
                     f'inertia="1, 1, 1, 0, 0, 0" joint="0, 0, -1"><rotation dofs="h{k}" axes="1"/>'
                     "</body>\n")
    return "".join(lines) + "</model>\n"


def test_a_chain_of_4097_links_is_refused_at_the_body_past_the_limit(kanefmu, tmp_path):
    # it once crashed (SIGSEGV) when the frames of src/sym/vec.c ran out
    model = tmp_path / "chain.xml"
    model.write_text(chain(4097))
    for cmd in ("stats", "eqs", "build"):
        args = [cmd, str(model)] + (["-o", str(tmp_path / "o")] if cmd != "stats" else [])
        r = run(kanefmu, *args, cwd=tmp_path)
        assert r.returncode == 1, (cmd, r.returncode, r.stderr)
        # two lines of head, then one line per body: body 4097 is on line 4099
        assert f"{model}:4099:1: error: too many bodies: this is body 4097, the limit is 4096" \
            in r.stderr, r.stderr
        assert r.stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["chain.xml"]


def test_ten_thousand_bodies_without_joints_are_refused_with_the_limit(kanefmu, tmp_path):
    model = tmp_path / "many.xml"
    model.write_text(HEAD + "".join(f'<body name="b{k}" parent="N" mass="1"/>\n'
                                    for k in range(1, 10001)) + "</model>\n")
    r = run(kanefmu, "stats", str(model))
    assert r.returncode == 1
    assert f"{model}:4099:1: error: too many bodies: this is body 4097, the limit is 4096" \
        in r.stderr, r.stderr


def test_too_many_parameters_are_refused_with_the_limit(kanefmu, tmp_path):
    model = tmp_path / "params.xml"
    model.write_text(HEAD + "".join(f'<parameter name="p{k}" value="1"/>\n'
                                    for k in range(65537)) + "</model>\n")
    r = run(kanefmu, "stats", str(model))
    assert r.returncode == 1
    assert (f"{model}:65539:1: error: too many elements: this is element 65537 besides the "
            "bodies, the limit is 65536") in r.stderr, r.stderr


def test_a_file_over_64_mib_is_refused_before_it_is_read(kanefmu, tmp_path):
    model = tmp_path / "huge.xml"
    with open(model, "wb") as f:  # sparse: the size is checked, not the content
        f.truncate((64 << 20) + 1)
    r = run(kanefmu, "stats", str(model), timeout=20)
    assert r.returncode == 1
    assert (f"{model}: error: model file too large: 67108865 bytes, the limit is 67108864 "
            "(64 MiB)") in r.stderr, r.stderr


def test_a_device_without_end_is_read_only_up_to_the_limit(kanefmu):
    # `kanefmu stats /dev/zero` once grew without bound
    r = run(kanefmu, "stats", "/dev/zero", timeout=30)
    assert r.returncode == 1
    assert "/dev/zero: error: model file too large: more than 67108864 bytes (64 MiB)" in r.stderr


def star(n):
    return HEAD + "".join(
        f'<body name="b{k}" parent="N" mass="1" cm="0, 0, -0.5" inertia="1, 1, 1, 0, 0, 0">'
        f'<rotation dofs="h{k}" axes="1"/></body>\n' for k in range(1, n + 1)) + "</model>\n"


def test_the_memory_limit_stops_a_model_that_grows_without_bound(kanefmu, tmp_path):
    # a star of 4095 rotating bodies once grew to 23 GB; under a 256 MiB limit it stops at once
    model = tmp_path / "star.xml"
    model.write_text(star(4095))
    env = dict(os.environ, KANEFMU_MEMORY_LIMIT="256")
    with open(tmp_path / "err", "w+") as err:
        p = subprocess.Popen([str(kanefmu), "stats", str(model)], stdout=subprocess.PIPE,
                             stderr=err, env=env)
        _, status, usage = os.wait4(p.pid, 0)
        p.returncode = os.waitstatus_to_exitcode(status)
        out = p.stdout.read().decode()
        p.stdout.close()
        err.seek(0)
        r = subprocess.CompletedProcess(p.args, p.returncode, out, err.read())
    assert r.returncode == 1, r.stderr
    # the peak resident size stays near the limit (ru_maxrss is in KiB on Linux); under the
    # sanitizers (scripts/test.sh sets KANEFMU_SANITIZED) their shadow and quarantine come on top
    bound_mib = 768 if os.environ.get("KANEFMU_SANITIZED") else 320
    assert usage.ru_maxrss < bound_mib * 1024, usage.ru_maxrss
    m = re.search(rf"{re.escape(str(model))}:(\d+):\d+: error: forming the equations of motion at "
                  r"body 'b(\d+)': memory limit of 256 MiB reached \(KANEFMU_MEMORY_LIMIT sets it\)",
                  r.stderr)
    assert m, r.stderr
    assert int(m.group(1)) == int(m.group(2)) + 2  # the body's own line
    assert r.stdout == ""


ROTREF = """<?xml version="1.0"?>
<model name="rr">
  <body name="b" parent="N" mass="1" inertia="1, 2, 3, 0, 0, 0">
    <rotation dofs="h" axes="1" rot="{terms} + c.x"/>
  </body>
  <body name="c" parent="N" mass="1" inertia="1, 1, 1, 0, 0, 0"/>
</model>
"""


def test_rot_with_more_than_32_unit_vector_terms(kanefmu, tmp_path):
    # the 41st term names a frame defined later in the file: a fixed cap of 32 terms once made
    # it "not defined yet"
    model = tmp_path / "rr.xml"
    model.write_text(ROTREF.format(terms=" + ".join(["N.x"] * 40)))
    r = run(kanefmu, "stats", str(model))
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""


def test_a_moment_on_N_without_reaction_is_said_to_do_nothing(kanefmu, tmp_path):
    model = tmp_path / "m.xml"
    text = ('<?xml version="1.0"?>\n<model name="m">\n'
            '  <body name="a" parent="N" mass="1" inertia="1, 1, 1, 0, 0, 0">\n'
            '    <rotation dofs="h" axes="1"/>\n  </body>\n'
            '  <moment name="M" body="N" vector="a.x"/>\n</model>\n')
    model.write_text(text)
    r = run(kanefmu, "stats", str(model))
    assert r.returncode == 0, r.stderr
    col = text.splitlines()[5].index('"N"') + 2
    assert (f"{model}:6:{col}: warning: moment 'M' acts on N and has no reaction body: it has "
            "no effect on the model") in r.stderr, r.stderr


def test_the_model_path_cannot_inject_code(kanefmu, repo_root, tmp_path):
    # a path with "*/" once closed the comment of the generated C: the rest of the path was code
    evil = tmp_path / "x*" / "int injected = 1; /*"
    evil.mkdir(parents=True)
    model = evil / "m.xml"
    shutil.copy(repo_root / "models/pendulum/pendulum.xml", model)
    out = tmp_path / "eqs"
    r = run(kanefmu, "eqs", str(model), "-o", str(out))
    assert r.returncode == 0, r.stderr
    code = (out / "model.c").read_text()
    head = code.split("*/", 1)[0]
    assert "x*\\/int injected = 1; /*\\/m.xml" in head, head
    assert "injected" not in code.split("*/", 1)[1]
    fmu = tmp_path / "m.fmu"
    r = run(kanefmu, "build", str(model), "-o", str(fmu), timeout=300)
    assert r.returncode == 0, r.stderr
    assert fmu.is_file()
