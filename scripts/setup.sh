#!/usr/bin/env bash
# Installs what kanefmu needs to build and test, and nothing that is already there:
# the Debian packages (as root with apt-get, otherwise prints the sudo command and stops),
# then the Python venv at .venv with tests/requirements.txt. Safe to run again and again.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

say() { printf 'setup: %s\n' "$*"; }
die() { printf 'setup: error: %s\n' "$*" >&2; exit 1; }

debs=(build-essential cmake pkg-config libsundials-dev libxml2-dev libxml2-utils zlib1g-dev
      libminizip-dev python3-venv unzip
      clang libclang-rt-dev valgrind  # the sanitizer tree, libFuzzer and valgrind of scripts/test.sh
      libeigen3-dev                   # tests/bench/bench_scale_peers.py: Pinocchio's C++ harness
      chromium)                       # tests/cli: kanefmu view's page in a headless browser

# --- Debian packages -------------------------------------------------------------------------
if command -v dpkg-query >/dev/null 2>&1; then
  missing=()
  for p in "${debs[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
      missing+=("$p")
    fi
  done
  if ((${#missing[@]})); then
    if [[ $(id -u) -eq 0 ]]; then
      say "installing Debian packages: ${missing[*]}"
      export DEBIAN_FRONTEND=noninteractive
      log="$(mktemp)"
      # apt's chatter goes to a log that is shown only when something fails
      if ! { apt-get update -q && apt-get install -y -q --no-install-recommends "${missing[@]}"; } \
        >"$log" 2>&1; then
        cat "$log" >&2
        rm -f "$log"
        die "apt-get install ${missing[*]} failed"
      fi
      rm -f "$log"
    else
      printf 'setup: missing Debian packages: %s\n' "${missing[*]}" >&2
      printf 'setup: install them with:\n  sudo apt-get install -y %s\n' "${missing[*]}" >&2
      exit 1
    fi
  fi
else
  say "warning: no dpkg-query (not Debian?); assuming these are installed: ${debs[*]}"
fi

# --- Python venv -------------------------------------------------------------------------------
venv="$root/.venv"
req="$root/tests/requirements.txt"
stamp="$venv/.kanefmu-requirements"

if [[ ! -x "$venv/bin/python" ]]; then
  say "creating Python venv at .venv"
  python3 -m venv "$venv" || die "python3 -m venv .venv failed (is python3-venv installed?)"
fi

# the stamp records which requirements (and which interpreter) the venv was filled from
want="$( { sha256sum "$req" | cut -d' ' -f1; "$venv/bin/python" -c 'import sys; print(sys.version)'; } )"
if [[ -f "$stamp" && "$(cat "$stamp")" == "$want" ]]; then
  :
else
  say "installing Python packages from tests/requirements.txt into .venv"
  "$venv/bin/python" -m pip install -q --disable-pip-version-check -r "$req" \
    || die "pip install -r tests/requirements.txt failed"
  printf '%s\n' "$want" >"$stamp"
fi

say "ok"
