"""Command-line conventions of kanefmu (docs/cli.md): --help for every command, options that need
a value say so, exit codes 0/1/2, -v stages with their times, -q, outputs that would replace the
model refused, an unwritable eqs output reported by its name, a build stopped by a signal leaves
nothing behind."""

import os
import signal
import subprocess
import time

import pytest

from test_cli import run

PENDULUM = "models/pendulum/pendulum.xml"
SAT = "models/satellite/satellite.xml"


@pytest.mark.parametrize("cmd", ["build", "eqs", "stats"])
def test_every_command_has_help(kanefmu, cmd):
    for flag in ("--help", "-h"):
        r = run(kanefmu, cmd, flag)
        assert r.returncode == 0, r.stderr
        assert r.stdout.startswith(f"usage: kanefmu {cmd} MODEL"), r.stdout
        for opt in ("-v", "-q", "--floating-base", "--gravity", "--snap"):
            assert opt in r.stdout, opt


def test_top_level_help_names_the_exit_codes(kanefmu):
    r = run(kanefmu, "--help")
    assert r.returncode == 0 and "Exit status: 0 done" in r.stdout


@pytest.mark.parametrize("args,msg", [
    (["build", PENDULUM, "-o"], "option '-o' needs a value"),
    (["eqs", PENDULUM, "-o"], "option '-o' needs a value"),
    (["build", PENDULUM, "--gravity"], "option '--gravity' needs a value"),
    (["build", PENDULUM], "build needs -o NAME.fmu"),
    (["stats", PENDULUM, "-o", "x"], "stats takes no -o"),
    (["stats", PENDULUM, "--bogus"], "unknown option '--bogus'"),
    (["stats"], "no model file given"),
    (["stats", PENDULUM, PENDULUM], "more than one model"),
    (["stats", PENDULUM, "--gravity", "1,2"], "--gravity needs three numbers"),
    (["stats", PENDULUM, "--snap", "-1"], "--snap needs an angle"),
    (["frobnicate"], "unknown command"),
    ([], "usage: kanefmu"),
])
def test_usage_errors_exit_2(kanefmu, repo_root, tmp_path, args, msg):
    r = run(kanefmu, *args, cwd=repo_root)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert msg in r.stderr, r.stderr
    assert r.stdout == ""
    assert list(tmp_path.iterdir()) == []


def test_model_errors_exit_1(kanefmu, tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text('<?xml version="1.0"?>\n<model name="b"><body name="x" parent="Q"/></model>\n')
    for cmd in (["stats"], ["eqs", "-o", str(tmp_path / "o")], ["build", "-o", str(tmp_path / "b.fmu")]):
        r = run(kanefmu, cmd[0], str(bad), *cmd[1:])
        assert r.returncode == 1, (cmd, r.stderr)
    r = run(kanefmu, "stats", str(tmp_path / "missing.xml"))
    assert r.returncode == 1 and "cannot open" in r.stderr


def test_verbose_prints_each_stage_with_its_time(kanefmu, repo_root, tmp_path):
    r = run(kanefmu, "build", str(repo_root / PENDULUM), "-o", str(tmp_path / "p.fmu"), "-v")
    assert r.returncode == 0, r.stderr
    stages = [l.split()[1] for l in r.stderr.splitlines() if l.startswith("kanefmu: ") and l.endswith(" ms")]
    assert stages == ["derive", "generate", "compile", "zip"], r.stderr
    r = run(kanefmu, "eqs", str(repo_root / PENDULUM), "-o", str(tmp_path / "e"), "-v")
    assert [l.split()[1] for l in r.stderr.splitlines() if l.endswith(" ms")] == ["derive", "generate"]
    r = run(kanefmu, "build", str(repo_root / PENDULUM), "-o", str(tmp_path / "p.fmu"))
    assert r.stderr == ""


def test_quiet_silences_warnings_not_errors(kanefmu, repo_root, tmp_path):
    r = run(kanefmu, "stats", str(repo_root / SAT))
    assert "warning:" in r.stderr
    r = run(kanefmu, "stats", str(repo_root / SAT), "-q")
    assert r.returncode == 0 and r.stderr == ""
    bad = tmp_path / "bad.xml"
    bad.write_text('<?xml version="1.0"?>\n<model name="b"><body name="x" parent="Q"/></model>\n')
    r = run(kanefmu, "stats", str(bad), "-q")
    assert r.returncode == 1 and "error:" in r.stderr


def test_build_refuses_to_overwrite_the_model(kanefmu, repo_root, tmp_path):
    m = tmp_path / "m.xml"
    m.write_bytes((repo_root / PENDULUM).read_bytes())
    before = m.read_bytes()
    for out in (str(m), str(tmp_path / "." / "m.xml")):
        r = run(kanefmu, "build", str(m), "-o", out)
        assert r.returncode == 1 and "would overwrite the model" in r.stderr, r.stderr
    os.link(m, tmp_path / "hard.fmu")
    r = run(kanefmu, "build", str(m), "-o", str(tmp_path / "hard.fmu"))
    assert r.returncode == 1 and "would overwrite the model" in r.stderr
    assert m.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hard.fmu", "m.xml"]


def test_eqs_refuses_to_overwrite_the_model(kanefmu, repo_root, tmp_path):
    m = tmp_path / "equations.txt"
    m.write_bytes((repo_root / PENDULUM).read_bytes())
    r = run(kanefmu, "eqs", str(m), "-o", str(tmp_path))
    assert r.returncode == 1 and "would overwrite the model" in r.stderr
    assert m.read_bytes() == (repo_root / PENDULUM).read_bytes()


def test_eqs_into_an_unwritable_place_names_it(kanefmu, repo_root, tmp_path):
    """-o FILE where FILE is a file: the message names FILE/model.c (it named freed memory)."""
    f = tmp_path / "plain"
    f.write_text("x")
    r = run(kanefmu, "eqs", str(repo_root / PENDULUM), "-o", str(f))
    assert r.returncode == 1
    assert f"{f}/model.c: error: cannot write" in r.stderr, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain"]


def _compiler_pids(tmp):
    """Processes working in a directory under tmp: the compiler kanefmu runs in its temporary
    directory (and what the compiler driver starts)."""
    pids = []
    for p in os.listdir("/proc"):
        if not p.isdigit():
            continue
        try:
            cwd = os.readlink(f"/proc/{p}/cwd")
        except OSError:
            continue
        if cwd.startswith(str(tmp) + "/"):
            pids.append(int(p))
    return pids


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_the_compile_leaves_nothing(kanefmu, repo_root, tmp_path, sig):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp))
    # the signal at its default, as in a terminal, even where this test runs as a background job
    # (whose shell ignores SIGINT; test_an_ignored_signal_is_ignored is that case)
    p = subprocess.Popen([str(kanefmu), "build", str(repo_root / SAT), "-o", str(out / "s.fmu"), "-v"],
                         stderr=subprocess.PIPE, text=True, env=env,
                         preexec_fn=lambda: signal.signal(sig, signal.SIG_DFL))
    # wait until the compiler runs: the "generate" stage is printed just before it starts
    deadline = time.time() + 60
    line = ""
    while "generate" not in line and time.time() < deadline:
        line = p.stderr.readline()
    assert "generate" in line
    for _ in range(100):  # until the temporary directory is there and the compiler started
        if any(tmp.iterdir()) and _compiler_pids(tmp):
            break
        time.sleep(0.02)
    assert any(tmp.iterdir()) and _compiler_pids(tmp)
    p.send_signal(sig)
    rc = p.wait(timeout=30)
    p.stderr.close()
    assert rc == -sig
    assert list(tmp.iterdir()) == [] and list(out.iterdir()) == []
    time.sleep(0.2)
    assert _compiler_pids(tmp) == []


def test_an_ignored_signal_is_ignored(kanefmu, repo_root, tmp_path):
    """kanefmu started with SIGINT ignored (a shell's background job): a SIGINT during the compile
    changes nothing, and the FMU is written"""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    fmu = tmp_path / "s.fmu"
    env = dict(os.environ, TMPDIR=str(tmp))
    p = subprocess.Popen([str(kanefmu), "build", str(repo_root / SAT), "-o", str(fmu), "-v"],
                         stderr=subprocess.PIPE, text=True, env=env,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    deadline = time.time() + 60
    line = ""
    while "generate" not in line and time.time() < deadline:
        line = p.stderr.readline()
    assert "generate" in line
    for _ in range(100):
        if any(tmp.iterdir()) and _compiler_pids(tmp):
            break
        time.sleep(0.02)
    assert _compiler_pids(tmp)
    p.send_signal(signal.SIGINT)
    p.stderr.read()
    rc = p.wait(timeout=120)
    p.stderr.close()
    assert rc == 0 and fmu.stat().st_size > 0
    assert list(tmp.iterdir()) == []


def test_a_long_compile_says_what_it_is_doing(kanefmu, repo_root, tmp_path):
    """A compiler that takes more than 10 s (here a wrapper that waits 11 s first): the build says
    it is still compiling, without -v too."""
    cc = tmp_path / "slow-cc"
    cc.write_text('#!/bin/sh\nsleep 11\nexec cc "$@"\n')
    cc.chmod(0o755)
    env = dict(os.environ, CC=str(cc))
    r = subprocess.run([str(kanefmu), "build", str(repo_root / PENDULUM), "-o", str(tmp_path / "p.fmu")],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "kanefmu: still compiling the generated C" in r.stderr, r.stderr
