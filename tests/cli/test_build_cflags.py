"""`kanefmu build --cflags '...'` (src/cli/main.c -> src/fmu/build.c, the recipe's {cflags}):
the words reach the compiler after the recipe's own flags; a flag the compiler refuses fails the
build with the compiler's message and leaves no FMU."""

import subprocess
import zipfile

PENDULUM = "models/pendulum/pendulum.xml"


def build(kanefmu, repo_root, out, *extra):
    return subprocess.run([str(kanefmu), "build", str(repo_root / PENDULUM), "-o", str(out),
                           *extra], capture_output=True, text=True, timeout=300)


def switches(out):
    """the compiler's record of its options (-frecord-gcc-switches: .GCC.command.line)"""
    with zipfile.ZipFile(out) as z:
        so = z.read("binaries/linux64/pendulum.so")
    return [s for s in so.split(b"\0") if s.startswith(b"GNU C")]


def test_flags_reach_the_compiler(kanefmu, repo_root, tmp_path):
    out = tmp_path / "p.fmu"
    r = build(kanefmu, repo_root, out, "--cflags",
              "-frecord-gcc-switches  -march=native -ffp-contract=fast")
    assert r.returncode == 0, r.stderr
    rec = switches(out)
    assert rec and all(b"-ffp-contract=fast" in s for s in rec)
    # -march=native is recorded as the machine's own architecture
    assert all(b"-march=x86-64 " not in s for s in rec), rec


def test_default_build_is_portable(kanefmu, repo_root, tmp_path):
    out = tmp_path / "p.fmu"
    r = build(kanefmu, repo_root, out, "--cflags", "-frecord-gcc-switches")
    assert r.returncode == 0, r.stderr
    rec = switches(out)
    assert rec and all(b"-march=x86-64 " in s and b"-ffp-contract" not in s for s in rec), rec


def test_refused_flag_fails_cleanly(kanefmu, repo_root, tmp_path):
    out = tmp_path / "p.fmu"
    r = build(kanefmu, repo_root, out, "--cflags", "-Werror=no-such-warning-kf")
    assert r.returncode != 0
    assert "no-such-warning-kf" in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_cflags_only_for_build(kanefmu, repo_root, tmp_path):
    r = subprocess.run([str(kanefmu), "eqs", str(repo_root / PENDULUM), "-o", str(tmp_path),
                        "--cflags", "-O3"], capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 and "--cflags" in r.stderr
