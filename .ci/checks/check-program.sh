#!/usr/bin/env bash
# Issue 21, items 1-3, 10, 12: `odolab check` and `odolab watch` with the official Python client
# (coppeliasim-zmqremoteapi-client 2.0.4 in a venv under target/):
#  1. the guide's program (docs/src/check.md, the block marked `file: my_odometry.py`, pointed
#     at the port the check serves on) passes: deviation from the reference <= 1e-9 m;
#  2. the reference experiment (tests/python/reference_experiment.py) runs unchanged under
#     check: its own checks pass, and the check says it published nothing (verdict fail);
#  3. watch observes serve-sim (the add-on's request window) while the guide's program steps
#     it, and says how many steps it saw of how many;
#  4. the live view of `check --web`, watched in headless Chromium (software WebGL) while the
#     guide's program runs (paced to one step per 50 ms, as a program that plots does): the page
#     shows the check's sim time moving on while it runs and reaches its last step
#     (tests/python/live_check_view.py; installs chromium and Mesa with apt-get when missing);
set -euo pipefail
cd "$(dirname "$0")/../.."
source .ci/lib/serve-sim.bash
export RERUN_ANALYTICS=0

cargo build --quiet --bin odolab
odolab="${CARGO_TARGET_DIR:-target}/debug/odolab"
venv=target/venv-check
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
if ! dpkg -s chromium mesa-vulkan-drivers libvulkan1 > /dev/null 2>&1; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq > /dev/null
    apt-get install -y -qq chromium mesa-vulkan-drivers libvulkan1 > /dev/null
fi
if ! "$venv/bin/python" -c 'import coppeliasim_zmqremoteapi_client, cbor2, websocket, scipy, PIL' 2> /dev/null; then
    "$venv/bin/pip" install --quiet coppeliasim-zmqremoteapi-client==2.0.4 cbor2 websocket-client scipy pillow numpy
fi
py="$venv/bin/python"
work=target/check-program
rm -rf "$work"
mkdir -p "$work"
serve_sim_pid=""
watch_pid=""
live_pid=""
cleanup() {
    for pid in "$serve_sim_pid" "$watch_pid" "$live_pid"; do
        if [ -n "$pid" ]; then kill "$pid" 2> /dev/null || true; fi
    done
}
trap cleanup EXIT
json() { "$py" -c "import json,sys; j=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

# The guide's program, as a student copies it; only the address is the check's free port.
"$py" - "$work/my_odometry.py" << 'PY'
import sys
lines = open("docs/src/check.md").read().splitlines()
start = lines.index("<!-- file: my_odometry.py -->") + 2
end = lines.index("```", start)
code = "\n".join(lines[start:end]) + "\n"
assert "RemoteAPIClient()" in code
code = "import os\n" + code.replace(
    "RemoteAPIClient()", "RemoteAPIClient('localhost', int(os.environ['ODOLAB_CHECK_PORT']))")
open(sys.argv[1], "w").write(code)
PY

echo "--- 1. the guide's program under odolab check"
"$odolab" check --bind 'tcp://127.0.0.1:*' --stop-after 20 --summary "$work/guide.json" \
    --save "$work/guide.rrd" -- "$py" "$work/my_odometry.py" > "$work/guide.log" 2>&1 \
    || { cat "$work/guide.log"; echo "FAIL: the guide's program did not pass" >&2; exit 1; }
[ "$(json "$work/guide.json" 'j["verdict"], j["steps"], j["student_max_deviation_from_reference_m"] <= 1e-9')" = "('pass', 400, True)" ] \
    || { cat "$work/guide.log"; echo "FAIL: guide.json" >&2; exit 1; }
echo "pass: $(json "$work/guide.json" '"deviation %.3e m over %d poses" % (j["student_max_deviation_from_reference_m"], j["student_poses"])')"

echo "--- 2. the reference experiment, unchanged, under odolab check"
set +e
"$odolab" check --bind 'tcp://127.0.0.1:*' --stop-after 20 --summary "$work/reference.json" \
    --save "$work/reference.rrd" -- sh -c \
    "exec '$py' tests/python/reference_experiment.py --port \"\$ODOLAB_CHECK_PORT\" --expect-cbor cbor2 --stop-after 20" \
    > "$work/reference.log" 2>&1
code=$?
set -e
[ "$code" = 1 ] || { cat "$work/reference.log"; echo "FAIL: exit $code, expected 1 (nothing published)" >&2; exit 1; }
[ "$(json "$work/reference.json" 'j["program"]["exited_normally"], j["steps"], j["mistakes"]')" = "(True, 400, ['nothing_published'])" ] \
    || { cat "$work/reference.log"; echo "FAIL: reference.json" >&2; exit 1; }
grep -q "program │ ok    400 steps before the twin stopped" "$work/reference.log" \
    || { cat "$work/reference.log"; echo "FAIL: the reference's own checks" >&2; exit 1; }
echo "pass: its own checks passed; the check says nothing was published"

echo "--- 3. odolab watch while the guide's program steps serve-sim"
start_serve_sim "$odolab" "$work/serve-sim.log" --scene circle --stop-after 20
"$odolab" watch --sim coppelia --sim-url "$serve_sim_endpoint" --summary "$work/watch.json" \
    --save "$work/watch.rrd" > "$work/watch.log" 2>&1 &
watch_pid=$!
for _ in $(seq 600); do
    grep -q "waiting for the simulation to start" "$work/watch.log" && break
    sleep 0.1
done
ODOLAB_CHECK_PORT="${serve_sim_endpoint##*:}" "$py" "$work/my_odometry.py" > "$work/watched-program.log" 2>&1
set +e
wait "$watch_pid"
code=$?
set -e
watch_pid=""
[ "$code" = 0 ] || [ "$code" = 1 ] || { cat "$work/watch.log"; echo "FAIL: watch exited $code" >&2; exit 1; }
seen=$(json "$work/watch.json" 'j["steps_seen"]')
total=$(json "$work/watch.json" 'j["steps_total"]')
[ "$seen" -ge 1 ] && [ "$seen" -le "$total" ] && [ "$total" -le 401 ] \
    || { cat "$work/watch.log"; echo "FAIL: watch saw $seen of $total" >&2; exit 1; }
grep "^watched " "$work/watch.log"
echo "pass: watch saw $seen of the $total steps (exit $code: $(json "$work/watch.json" 'j["verdict"]'))"
kill "$serve_sim_pid"
wait "$serve_sim_pid" 2> /dev/null || true
serve_sim_pid=""

echo "--- 4. the live view of check --web, in headless Chromium while the check runs"
port() { "$py" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
web=$(port)
grpc=$(port)
"$odolab" check --bind 'tcp://127.0.0.1:*' --stop-after 30 --summary "$work/live.json" \
    --web --web-port "$web" --grpc-port "$grpc" --save "$work/live.rrd" \
    -- "$py" tests/python/paced_student.py "$work/my_odometry.py" > "$work/live.log" 2>&1 &
live_pid=$!
url=""
for _ in $(seq 600); do
    url=$(sed -n 's/^web viewer: open //p' "$work/live.log" | head -1)
    [ -n "$url" ] && break
    kill -0 "$live_pid" 2> /dev/null || break
    sleep 0.1
done
[ -n "$url" ] || { cat "$work/live.log"; echo "FAIL: check --web printed no viewer URL" >&2; exit 1; }
# 30 s at the scene's 50 ms: the last step is at 30 s (within a step).
"$py" tests/python/live_check_view.py "$url" 29.95 "$work/live-check.png" "$work/live.log" \
    || { cat "$work/live.log"; echo "FAIL: the live view of check --web (above)" >&2; exit 1; }
kill -INT "$live_pid"
wait "$live_pid" 2> /dev/null || true
live_pid=""
[ "$(json "$work/live.json" 'j["verdict"]')" = pass ] \
    || { cat "$work/live.log"; echo "FAIL: the paced check did not pass" >&2; exit 1; }
echo "pass: the live view followed the check (screenshot $work/live-check.png)"

echo "check-program: all passed"
