"""The malformed-model corpus (tests/cli/corpus/, issue 12): every file is refused by stats, eqs
and build with a non-zero exit, the `file:line:col: error:` message EXPECTED names for it, nothing
on stdout, and no output file left behind. The positions in EXPECTED were marked by hand in
corpus/make_corpus.py, not taken from the tool.

With KANEFMU_BUILD_DIR=build-asan (scripts/test.sh) the same runs go through the tool built with
AddressSanitizer and UndefinedBehaviorSanitizer: a report there makes the run fail."""

import os
import subprocess
from pathlib import Path

import pytest

CORPUS = Path(__file__).resolve().parent / "corpus"


def entries():
    out = []
    for line in (CORPUS / "EXPECTED").read_text().splitlines():
        if not line or line.startswith("#"):
            continue
        name, pos, msg = line.split("\t")
        out.append((name, pos, msg))
    return out


ENTRIES = entries()


def sanitizer_env():
    env = dict(os.environ)
    # a sanitizer report is an error exit the test sees, never a silent one
    env.setdefault("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=0:exitcode=86")
    env.setdefault("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1:exitcode=87")
    return env


def test_the_corpus_is_complete():
    files = sorted(p.name for p in CORPUS.glob("*.xml"))
    listed = sorted(name for name, _, _ in ENTRIES)
    assert files == listed
    assert len(files) >= 100
    assert all(msg for _, _, msg in ENTRIES), "every case names the message it must give"


def check_refusal(r, path, pos, msg):
    assert r.returncode not in (0, 86, 87) and r.returncode > 0, (r.returncode, r.stderr)
    assert "Sanitizer" not in r.stderr and "runtime error:" not in r.stderr, r.stderr
    want = f"{path}:{pos}: error: "
    lines = [l for l in r.stderr.splitlines() if l.startswith(want)]
    assert lines, f"no '{want}' in:\n{r.stderr}"
    assert any(msg in l for l in lines), f"'{msg}' not in:\n{r.stderr}"
    assert r.stdout == ""


@pytest.mark.parametrize("name,pos,msg", ENTRIES, ids=[e[0] for e in ENTRIES])
def test_refused_with_place_and_nothing_written(kanefmu, tmp_path, name, pos, msg):
    path = CORPUS / name
    env = sanitizer_env()
    r = subprocess.run([str(kanefmu), "stats", str(path)], capture_output=True, text=True,
                       env=env, timeout=60)
    check_refusal(r, path, pos, msg)
    out = tmp_path / "out"
    r = subprocess.run([str(kanefmu), "eqs", str(path), "-o", str(out)], capture_output=True,
                       text=True, env=env, timeout=60)
    check_refusal(r, path, pos, msg)
    r = subprocess.run([str(kanefmu), "build", str(path), "-o", str(tmp_path / "m.fmu")],
                       capture_output=True, text=True, env=env, timeout=60, cwd=tmp_path)
    check_refusal(r, path, pos, msg)
    left = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*"))
    assert left in ([], ["out"]), left
    assert sorted(p.name for p in CORPUS.iterdir()) == sorted(
        [e[0] for e in ENTRIES] + ["EXPECTED", "make_corpus.py"]), "a file appeared in the corpus"
