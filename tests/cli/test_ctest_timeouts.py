"""Every ctest has a TIMEOUT, so a test that hangs fails instead of stalling CI."""

import json
import subprocess


def test_every_ctest_has_a_timeout(build_dir):
    r = subprocess.run(["ctest", "--test-dir", str(build_dir), "--show-only=json-v1"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    tests = json.loads(r.stdout)["tests"]
    assert len(tests) > 10  # the build tree has its tests configured
    missing = []
    for t in tests:
        props = {p["name"]: p["value"] for p in t.get("properties", [])}
        if not 0 < float(props.get("TIMEOUT", 0)) <= 1800:
            missing.append(t["name"])
    assert missing == [], f"ctests without a TIMEOUT (or above 30 min): {missing}"
