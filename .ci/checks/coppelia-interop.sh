#!/usr/bin/env bash
# Issue 4, items 6-7: existing CoppeliaSim Python programs run unchanged against `odolab serve-sim`.
# The official client (coppeliasim-zmqremoteapi-client 2.0.4) runs the reference experiment's
# calls against the twin (tests/python/reference_experiment.py checks R, L_half, dt, the sim time
# per step, the pose moving, the run ending when the twin presses Stop) — once with `cbor2` and
# once with `cbor`: the client imports cbor2 if it can, else cbor. Fails loudly on any check.
set -euo pipefail
cd "$(dirname "$0")/../.."
source .ci/lib/serve-sim.bash

cargo build --quiet --bin odolab
bin="${CARGO_TARGET_DIR:-target}/debug/odolab"
python="${PYTHON:-python3}"
stop_after=5
mkdir -p target

serve_sim_pid=""
cleanup() { if [ -n "$serve_sim_pid" ]; then kill "$serve_sim_pid" 2>/dev/null || true; fi; }
trap cleanup EXIT

for cbor in cbor2 cbor; do
    venv="target/venv-interop-$cbor"
    echo "--- official client with \`$cbor\` ($venv)"
    [ -x "$venv/bin/python" ] || "$python" -m venv "$venv"
    pip=("$venv/bin/python" -m pip --disable-pip-version-check -q)
    if [ "$cbor" = cbor2 ]; then
        "${pip[@]}" install coppeliasim-zmqremoteapi-client==2.0.4 cbor2
    else
        # The client depends on `cbor`; without cbor2 present it must fall back to it.
        "${pip[@]}" install coppeliasim-zmqremoteapi-client==2.0.4 cbor
        "${pip[@]}" uninstall -y cbor2 2>/dev/null || true
    fi

    log="target/interop-serve-sim-$cbor.log"
    start_serve_sim "$bin" "$log" --scene arena --stop-after "$stop_after"
    port="${serve_sim_endpoint##*:}"
    if ! timeout 180 "$venv/bin/python" tests/python/reference_experiment.py \
        --port "$port" --expect-cbor "$cbor" --stop-after "$stop_after"; then
        echo "FAIL: the reference experiment with \`$cbor\` failed; the twin said:" >&2
        cat "$log" >&2
        exit 1
    fi
    kill "$serve_sim_pid"
    wait "$serve_sim_pid" 2>/dev/null || true
    serve_sim_pid=""
done
echo "coppelia interop: the official client works against odolab serve-sim with cbor2 and cbor"
