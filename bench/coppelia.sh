#!/usr/bin/env bash
# Issue 4 item 9 and issue 5 item 12: the ZMQ Remote API path side by side, in one run, against
# one `odolab serve-sim` (release build, default arena scene, stepped):
#   - odolab's Rust client: requests/s, sim.step latency, backend steps/s and round trips per step
#     (cargo bench --bench coppelia);
#   - `odolab run --sim coppelia` itself: steps/s of the whole command;
#   - the official Python client: requests/s, sim.step latency, and the reference program's loop.
set -euo pipefail
cd "$(dirname "$0")/.."
source .ci/lib/serve-sim.bash

target="${CARGO_TARGET_DIR:-target}"
cargo build --release --quiet --bin odolab
cargo bench --bench coppelia --no-run --quiet 2>/dev/null
python="${PYTHON:-python3}"
venv=target/venv-bench
[ -x "$venv/bin/python" ] || "$python" -m venv "$venv"
"$venv/bin/python" -m pip --disable-pip-version-check -q install \
    coppeliasim-zmqremoteapi-client==2.0.4 cbor2

serve_sim_pid=""
trap 'if [ -n "$serve_sim_pid" ]; then kill "$serve_sim_pid" 2>/dev/null || true; fi' EXIT
start_serve_sim "$target/release/odolab" target/bench-serve-sim.log --quiet
endpoint=$serve_sim_endpoint
echo "odolab serve-sim (release) on $endpoint; $(nproc) cores; $(date -u +%FT%TZ)"
echo

ODOLAB_TWIN_URL="$endpoint" cargo bench --bench coppelia --quiet 2>/dev/null | grep -v '^$'
echo

duration=300
start=$(date +%s.%N)
"$target/release/odolab" run --sim coppelia --sim-url "$endpoint" --duration "$duration" \
    --summary target/bench-run-summary.json >/dev/null
end=$(date +%s.%N)
steps=$("$venv/bin/python" -c "import json; print(json.load(open('target/bench-run-summary.json'))['steps'])")
"$venv/bin/python" -c "
steps, wall = $steps, $end - $start
print(f'odolab run --sim coppelia --duration $duration (whole process: connect, set-up, run, summary)')
print(f'  steps/s                                            {steps / wall:9.0f}  ({steps} steps in {wall:.2f} s)')
"
echo

"$venv/bin/python" bench/coppelia.py --port "${endpoint##*:}"
