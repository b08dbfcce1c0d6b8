#!/usr/bin/env bash
# The main job on the shipped example: set up, build kanefmu, generate the satellite FMU,
# simulate it with fmpy and plot its outputs to out/satellite.png.
# Every stage must work: the first that fails stops the script with status 1.
# KANEFMU_BUILD_DIR picks another build tree than build/. With --view it also writes
# out/satellite.html, the slew animated (scripts/view.py), from an FMU with pose outputs.
set -euo pipefail
view=0
for a in "$@"; do
  case "$a" in
    --view) view=1 ;;
    *) printf 'usage: scripts/demo.sh [--view]\n' >&2; exit 2 ;;
  esac
done

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

model=models/satellite/satellite.xml
fmu=out/satellite.fmu
png=out/satellite.png
build="${KANEFMU_BUILD_DIR:-build}"
exe="$build/src/kanefmu"

step() { printf '\n== %s\n' "$*"; }
die() { printf 'demo: error: %s\n' "$*" >&2; exit 1; }

step "setup"
./scripts/setup.sh || die "scripts/setup.sh failed"

step "build ($build/)"
log="$(mktemp)"
# build chatter is shown only when the build fails
if ! { cmake -S . -B "$build" && cmake --build "$build" -j2; } >"$log" 2>&1; then
  cat "$log" >&2
  rm -f "$log"
  die "building kanefmu failed"
fi
rm -f "$log"
echo "demo: built $build/"

step "generate $fmu"
[[ -x $exe ]] || die "the build wrote no $exe"
mkdir -p out
"$exe" build "$model" -o "$fmu" || die "kanefmu build $model failed"
[[ -f $fmu ]] || die "kanefmu build reported success but wrote no $fmu"
echo "demo: wrote $fmu"

step "simulate and plot"
# a slew: bang-bang torques on the clock and camera motors (about 0.8 rad each), then free
.venv/bin/python scripts/simulate_plot.py "$fmu" -o "$png" --stop-time 30 --step-size 0.01 \
  --input "Tclock=where(t < 5, 0.2, where(t < 10, -0.2, 0))" \
  --input "Tcamera=where(t < 5, -0.5, where(t < 10, 0.5, 0))" \
  --group "attitude=phi,theta,psi" --group "joint angles=clock_angle,camera_angle" \
  --group "rates=clock_rate,camera_rate,wx,wy,wz" --group "boom=boom_E,boom_F" \
  || die "simulating $fmu failed"
[[ -s $png ]] || die "simulating $fmu wrote no $png"

if ((view)); then
  step "animate"
  "$exe" build "$model" -o out/satellite_view.fmu --pose-outputs -q \
    || die "kanefmu build --pose-outputs failed"
  .venv/bin/python scripts/view.py out/satellite_view.fmu -o out/satellite.html --stop-time 30 \
    --input "Tclock=where(t < 5, 0.2, where(t < 10, -0.2, 0))" \
    --input "Tcamera=where(t < 5, -0.5, where(t < 10, 0.5, 0))" \
    || die "animating $model failed"
  png="$png, out/satellite.html"
fi

echo
echo "demo: done: $fmu, $png"
