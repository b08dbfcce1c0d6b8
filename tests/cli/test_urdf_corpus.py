"""The malformed-URDF corpus (tests/cli/urdf_corpus, written by its make_corpus.py): every file is
refused with exit status 1, the message and the file:line:col given in EXPECTED, and no output."""

from pathlib import Path

import pytest

from test_cli import run

CORPUS = Path(__file__).resolve().parent / "urdf_corpus"
CASES = [l.split("\t") for l in (CORPUS / "EXPECTED").read_text().splitlines()]


def test_the_corpus_is_large_enough():
    assert len(CASES) >= 30
    assert sorted(c[0] for c in CASES) == sorted(p.name for p in CORPUS.glob("*.urdf"))


@pytest.mark.parametrize("name,line,col,msg", CASES, ids=[c[0] for c in CASES])
def test_malformed_urdf_is_refused_at_its_place(kanefmu, tmp_path, name, line, col, msg):
    path = CORPUS / name
    out = tmp_path / "out"
    r = run(kanefmu, "eqs", str(path), "-o", str(out))
    assert r.returncode == 1, r.stderr
    first = r.stderr.splitlines()[0]
    assert first.startswith(f"{path}:{line}:{col}: error: "), r.stderr
    assert msg in first, r.stderr
    assert r.stdout == ""
    assert not out.exists() or list(out.iterdir()) == []
