#!/usr/bin/env bash
# Issue 10 item 4: odolab and the reference loop (tests/python/reference_experiment.py with the
# official Python client) side by side, in one run, each against a fresh `odolab serve-sim`
# (scene arena, stepped, SIM_S simulated seconds = SIM_S / 0.05 steps):
#   default     the twin's default: the add-on's request window (2 ms x clients) before each step
#   window W    the same twin, the window set to W s for the run (odolab --sim-queue-window W; the
#               reference loop calls sim.setThreadSwitchTiming(W))
#   no window   serve-sim --no-queue-window: a step on the first acknowledgement (not CoppeliaSim)
# odolab's figure is the whole `odolab run --sim coppelia` process (start, set-up, run, saving a
# recording), the reference loop's its stepped loop alone. Then odolab's client alone (cargo bench
# --bench coppelia) and the official client alone (bench/coppelia.py) against the default twin.
#
# Environment: PROFILE=dev|release (default release), SIM_S (default 100), WINDOW (default
# 0.0005), ODOLAB_BIN (measure another odolab binary's client against this build's twin).
set -euo pipefail
cd "$(dirname "$0")/.."
source .ci/lib/serve-sim.bash

profile="${PROFILE:-release}"
target="${CARGO_TARGET_DIR:-target}"
if [ "$profile" = release ]; then
    cargo build --release --quiet --bin odolab
    twin_bin="$target/release/odolab"
    bench_flags=(--release)
else
    cargo build --quiet --bin odolab
    twin_bin="$target/debug/odolab"
    bench_flags=(--profile dev)
fi
run_bin="${ODOLAB_BIN:-$twin_bin}"
sim_s="${SIM_S:-100}"
window="${WINDOW:-0.0005}"
python="${PYTHON:-python3}"
venv=target/venv-bench
[ -x "$venv/bin/python" ] || "$python" -m venv "$venv"
"$venv/bin/python" -m pip --disable-pip-version-check -q install \
    coppeliasim-zmqremoteapi-client==2.0.4 cbor2
mkdir -p target/bench-coppelia

serve_sim_pid=""
stop_twin() {
    if [ -n "$serve_sim_pid" ]; then
        kill "$serve_sim_pid" 2>/dev/null || true
        wait "$serve_sim_pid" 2>/dev/null || true
        serve_sim_pid=""
    fi
}
trap stop_twin EXIT

# odolab LABEL "SERVE-SIM FLAGS" "RUN FLAGS": one `odolab run` against a fresh twin.
odolab_row() {
    local label="$1" serve_flags="$2" run_flags="$3"
    # shellcheck disable=SC2086
    start_serve_sim "$twin_bin" target/bench-coppelia/serve-sim.log --quiet --scene arena $serve_flags
    local json=target/bench-coppelia/summary.json start end
    start=$(date +%s.%N)
    # shellcheck disable=SC2086
    if ! "$run_bin" run --sim coppelia --sim-url "$serve_sim_endpoint" --duration "$sim_s" \
        --save target/bench-coppelia/run.rrd --summary "$json" $run_flags \
        >target/bench-coppelia/run.log 2>&1; then
        echo "FAIL: odolab run ($label):" >&2
        cat target/bench-coppelia/run.log >&2
        exit 1
    fi
    end=$(date +%s.%N)
    stop_twin
    "$venv/bin/python" -c "
import json
steps = json.load(open('$json'))['steps']; wall = $end - $start
print(f'| odolab | $label | {steps / wall:7.0f} | {1000 * wall / steps:6.3f} | — |')"
}

# reference LABEL "SERVE-SIM FLAGS" "SCRIPT FLAGS": the reference loop against a fresh twin.
reference_row() {
    local label="$1" serve_flags="$2" script_flags="$3" line
    # shellcheck disable=SC2086
    start_serve_sim "$twin_bin" target/bench-coppelia/serve-sim.log --quiet --scene arena \
        --stop-after "$sim_s" $serve_flags
    # shellcheck disable=SC2086
    line=$(timeout 600 "$venv/bin/python" tests/python/reference_experiment.py --port "${serve_sim_endpoint##*:}" \
        --expect-cbor cbor2 --stop-after "$sim_s" $script_flags | grep '^loop: ')
    stop_twin
    # loop: N steps in W s: X steps/s, Y ms per step; sim.step latency p50 Z ms
    echo "$line" | "$venv/bin/python" -c "
import re, sys
n, w, x, y, z = re.match(r'loop: (\d+) steps in ([\d.]+) s: (\d+) steps/s, ([\d.]+) ms per step; sim.step latency p50 ([\d.]+) ms', sys.stdin.read()).groups()
print(f'| reference loop | $label | {int(x):7d} | {float(y):6.3f} | {float(z):.3f} |')"
}

echo "odolab $($run_bin --version 2>/dev/null || echo '?') ($profile build) against odolab serve-sim; $(nproc) cores; $(date -u +%FT%TZ)"
echo "$sim_s simulated seconds ($(( sim_s * 20 )) steps) per figure, scene arena"
echo
echo "| client | twin | steps/s | ms per step | sim.step p50, ms |"
echo "|---|---|---:|---:|---:|"
odolab_row "default window (2 ms)" "" ""
reference_row "default window (2 ms)" "" ""
odolab_row "window $window s" "" "--sim-queue-window $window"
reference_row "window $window s" "" "--switch-timing $window"
odolab_row "--no-queue-window" "--no-queue-window" ""
reference_row "--no-queue-window" "--no-queue-window" ""
echo

start_serve_sim "$twin_bin" target/bench-coppelia/serve-sim.log --quiet --scene arena
echo "odolab's client alone against the default twin (cargo bench --bench coppelia):"
ODOLAB_TWIN_URL="$serve_sim_endpoint" cargo bench "${bench_flags[@]}" --bench coppelia --quiet 2>/dev/null | grep -v '^$'
echo
"$venv/bin/python" bench/coppelia.py --port "${serve_sim_endpoint##*:}"
