#!/usr/bin/env bash
# Checks odolab's recordings with Rerun's own tools, independently of the Rust tests:
#  1. `rerun rrd verify` and a Python reader (rerun-sdk's RrdReader) on a saved run and on the
#     committed blueprint file;
#  2. a viewer that goes away mid-run does not stop the run or the file being written.
# Installs rerun-sdk==0.36.3 into a venv under target/.
set -euo pipefail
cd "$(dirname "$0")/../.."
export RERUN_ANALYTICS=0
venv=target/venv-rerun
if [ ! -x "$venv/bin/rerun" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet rerun-sdk==0.36.3
fi
rerun="$venv/bin/rerun"
"$rerun" --version

cargo build --quiet
odolab="${CARGO_TARGET_DIR:-target}/debug/odolab"
work=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$work"' EXIT

echo "--- 1. a 30 s run (601 steps), verified and read back"
"$odolab" run --duration 30 --save "$work/run.rrd" > "$work/run.log"
"$rerun" rrd verify "$work/run.rrd"
"$rerun" rrd verify blueprints/four_windows.rbl
"$venv/bin/python" tests/python/check_rrd.py "$work/run.rrd" 601 blueprints/four_windows.rbl

echo "--- 1b. the calibration lesson, verified"
"$odolab" calibrate --runs 2 --out "$work/geometry.toml" --save "$work/calibration.rrd" > "$work/calibrate.log"
"$rerun" rrd verify "$work/calibration.rrd"

echo "--- 2. the viewer goes away mid-run"
port=$("$venv/bin/python" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
"$rerun" --serve-grpc --bind 127.0.0.1 --port "$port" > "$work/viewer.log" 2>&1 &
viewer=$!
for _ in $(seq 50); do
    (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null && break
    sleep 0.2
done
# 60 s of simulation at 20x real time: 3 s of wall clock; the viewer is killed after 1 s.
"$odolab" run --duration 60 --speed 20 --connect "rerun+http://127.0.0.1:$port/proxy" \
    --save "$work/live.rrd" > "$work/live.log" 2>&1 &
run=$!
sleep 1
kill -9 "$viewer"
if ! wait "$run"; then
    cat "$work/live.log"
    echo "FAIL: odolab stopped when the viewer went away"
    exit 1
fi
"$rerun" rrd verify "$work/live.rrd"
"$venv/bin/python" tests/python/check_rrd.py "$work/live.rrd" 1201
echo "rerun-check: all good"
