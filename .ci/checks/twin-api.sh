#!/usr/bin/env bash
# Issue 20: the twin serves the CoppeliaSim API that real P3DX programs use.
# - tests/python/twin_api.py: every function group through the official Python client
#   (coppeliasim-zmqremoteapi-client 2.0.4), values checked against the scene;
# - three programs in the style of course code: odometry from the bounding box and the motors'
#   positions (RMSE), 60 s of sonar obstacle avoidance without touching anything, a square
#   driven with sim.wait / sim.step after placing the robot;
# - a client other than the official Python one: DQ Robotics' CoppeliaSim interface (PyPI
#   dqrobotics-interface-coppeliasim-zmq, a C++ library built on CoppeliaSim's C++ client; it
#   needs libzmq5 from Debian).
set -euo pipefail
cd "$(dirname "$0")/../.."
source .ci/lib/serve-sim.bash

cargo build --quiet --bin odolab
bin="${CARGO_TARGET_DIR:-target}/debug/odolab"
python="${PYTHON:-python3}"
mkdir -p target

if ! ldconfig -p | grep -q 'libzmq\.so\.5'; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libzmq5 >/dev/null
fi
venv="target/venv-twin-api"
[ -x "$venv/bin/python" ] || "$python" -m venv "$venv"
pip=("$venv/bin/python" -m pip --disable-pip-version-check -q install)
# dqrobotics 25.4.0a17: the interface wheel (25.4.0a19, the newest) shares its DQ type only with
# it; with later dqrobotics releases every pose call fails ("Unregistered type DQ_robotics::DQ").
# The interface goes in after dqrobotics, which ships a placeholder of the same module.
"${pip[@]}" coppeliasim-zmqremoteapi-client==2.0.4 cbor2 dqrobotics==25.4.0a17 'numpy<2'
"${pip[@]}" --no-deps dqrobotics-interface-coppeliasim-zmq==25.4.0a19

serve_sim_pid=""
cleanup() { if [ -n "$serve_sim_pid" ]; then kill "$serve_sim_pid" 2>/dev/null || true; fi; }
trap cleanup EXIT

# run NAME SCRIPT [ARGS…]: a fresh twin (scene arena), the script against it.
run() {
    local name="$1" script="$2"
    shift 2
    local log="target/twin-api-$name.log"
    echo "--- $name"
    start_serve_sim "$bin" "$log" --scene arena
    local port="${serve_sim_endpoint##*:}"
    if ! timeout 600 "$venv/bin/python" "$script" --port "$port" "$@"; then
        echo "FAIL: $name; the twin said:" >&2
        tail -50 "$log" >&2
        exit 1
    fi
    kill "$serve_sim_pid"
    wait "$serve_sim_pid" 2>/dev/null || true
    serve_sim_pid=""
}

run api tests/python/twin_api.py
run odometry tests/python/odometry_bbox.py
run avoidance tests/python/sonar_avoid.py --seconds 60
run square tests/python/square_wait.py
run dqrobotics tests/python/dqrobotics_client.py
echo "twin API: the official client, three course-style programs and DQ Robotics' C++ client work against odolab serve-sim"
