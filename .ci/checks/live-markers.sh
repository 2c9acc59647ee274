#!/usr/bin/env bash
# Issue 11, item 1: during a live run, every track's current-pose marker and the E2 → E3 arrow
# are on screen, exactly once, in each of several screenshots over the run — in a student's
# browser (headless Chromium on `odolab run --web`) for a step of 0.01, 0.05 and 0.1 s from a
# scene and 0.1 s from CoppeliaSim (the twin), and in the native viewer fed by `--connect`.
# tests/python/live_markers_check.py does one run.
# Installs chromium, mesa-vulkan-drivers, libvulkan1 (apt-get, as root) and rerun-sdk==0.36.3,
# websocket-client, scipy (the venv under target/ that viewer-check.sh uses) when missing.
set -euo pipefail
cd "$(dirname "$0")/../.."
source .ci/lib/serve-sim.bash
export RERUN_ANALYTICS=0
if ! dpkg -s chromium mesa-vulkan-drivers libvulkan1 > /dev/null 2>&1; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq > /dev/null
    apt-get install -y -qq chromium mesa-vulkan-drivers libvulkan1 > /dev/null
fi
venv=target/venv-rerun
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
if ! "$venv/bin/python" -c 'import rerun, websocket, scipy' 2> /dev/null; then
    "$venv/bin/pip" install --quiet rerun-sdk==0.36.3 websocket-client scipy
fi

cargo build --quiet --bin odolab
odolab="${CARGO_TARGET_DIR:-target}/debug/odolab"
work=target/live-markers
rm -rf "$work"
mkdir -p "$work"
serve_sim_pid=""
cleanup() { if [ -n "$serve_sim_pid" ]; then kill "$serve_sim_pid" 2> /dev/null || true; fi; }
trap cleanup EXIT

scene_with_dt() {
    sed "s/^dt = .*/dt = $1/" scenes/arena.toml > "$work/arena-dt$1.toml"
    echo "$work/arena-dt$1.toml"
}
check() { "$venv/bin/python" tests/python/live_markers_check.py "$@"; }

# Long enough that the run still goes when the viewer has loaded and taken every shot.
duration=(--duration 300)
check web "$odolab" "$work" web-builtin-dt0.05 "${duration[@]}"
check web "$odolab" "$work" web-builtin-dt0.01 "${duration[@]}" --scene "$(scene_with_dt 0.01)"
check web "$odolab" "$work" web-builtin-dt0.1 "${duration[@]}" --scene "$(scene_with_dt 0.1)"
check native "$odolab" "$work" native-builtin-dt0.05 "${duration[@]}"
start_serve_sim "$odolab" "$work/serve-sim.log" --scene "$(scene_with_dt 0.1)"
check web "$odolab" "$work" web-coppelia-dt0.1 "${duration[@]}" --sim coppelia --sim-url "$serve_sim_endpoint"
