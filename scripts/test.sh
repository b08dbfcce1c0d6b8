#!/usr/bin/env bash
# Runs every test: set-up, build with warnings as errors, the C unit tests (ctest), then the
# Python tests (pytest, tests/ minus tests/bench). Exits non-zero if any step fails.
# KANEFMU_BUILD_DIR picks another build tree than build/ (the pytest fixtures follow it).
# Then a second tree, build-asan/ (KANEFMU_ASAN_DIR), built with clang, AddressSanitizer and
# UndefinedBehaviorSanitizer: its C tests, runtime tests, short fuzz runs, and the malformed-model
# corpus through its kanefmu. KANEFMU_NO_SANITIZE=1 leaves that tree out.
set -uo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
build="${KANEFMU_BUILD_DIR:-build}"
export KANEFMU_BUILD_DIR="$build"

step() { printf '\n== %s\n' "$*"; }
die() { printf 'test: error: %s\n' "$*" >&2; exit 1; }

step "setup"
./scripts/setup.sh || die "scripts/setup.sh failed"

step "configure and build ($build/)"
log="$(mktemp)"
# configure chatter is shown only when configuring fails
if ! cmake -S . -B "$build" -DKANEFMU_WERROR=ON >"$log" 2>&1; then
  cat "$log" >&2
  rm -f "$log"
  die "cmake configure failed"
fi
rm -f "$log"
cmake --build "$build" -j2 || die "build failed"

failed=()

step "C tests (ctest)"
ctest --test-dir "$build" --output-on-failure -j2 || failed+=(ctest)

step "Python tests (pytest)"
.venv/bin/python -m pytest -q tests
rc=$?
if ((rc == 5)); then
  echo "test: error: pytest collected no tests" >&2
  failed+=(pytest)
elif ((rc != 0)); then
  failed+=(pytest)
fi

if [[ -z "${KANEFMU_NO_SANITIZE:-}" ]]; then
  asan="${KANEFMU_ASAN_DIR:-build-asan}"
  step "sanitizer build ($asan/: clang, ASan + UBSan, fuzz targets)"
  log="$(mktemp)"
  if CC=clang cmake -S . -B "$asan" -DKANEFMU_WERROR=ON -DKANEFMU_SANITIZE=ON >"$log" 2>&1 &&
     cmake --build "$asan" -j2 >"$log" 2>&1; then
    rm -f "$log"
    # a sanitizer report fails the test it happens in
    export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0"
    export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
    step "C tests under the sanitizers ($asan/)"
    ctest --test-dir "$asan" --output-on-failure -j2 || failed+=(ctest-sanitized)
    step "malformed-model corpus and limits under the sanitizers"
    KANEFMU_BUILD_DIR="$asan" KANEFMU_SANITIZED=1 .venv/bin/python -m pytest -q \
      tests/cli/test_corpus.py tests/cli/test_limits.py || failed+=(pytest-sanitized)
    unset ASAN_OPTIONS UBSAN_OPTIONS
  else
    cat "$log" >&2
    rm -f "$log"
    failed+=(sanitizer-build)
  fi
fi

echo
if ((${#failed[@]})); then
  die "failed: ${failed[*]}"
fi
echo "test: all steps passed"
