#!/usr/bin/env bash
# The real Rerun viewer, headless (software Vulkan), opens a 120 s recording on the "4 Overlay"
# tab and draws all five paths in their colours, and on the "5 Frames" tab the triads' axis colours
# and the floor paths; tab 3's panels share one framing in the blueprint
# (tests/python/viewer_check.py).
# Installs mesa-vulkan-drivers + libvulkan1 (apt-get, as root) and rerun-sdk==0.36.3 (venv
# under target/) when missing.
set -euo pipefail
cd "$(dirname "$0")/../.."
export RERUN_ANALYTICS=0
if ! dpkg -s mesa-vulkan-drivers libvulkan1 > /dev/null 2>&1; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq > /dev/null
    apt-get install -y -qq mesa-vulkan-drivers libvulkan1 > /dev/null
fi
venv=target/venv-rerun
if [ ! -x "$venv/bin/rerun" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet rerun-sdk==0.36.3
fi

cargo build --quiet
odolab="${CARGO_TARGET_DIR:-target}/debug/odolab"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$odolab" run --duration 120 --save "$work/run.rrd" > /dev/null
"$odolab" blueprint --tab 4 --out "$work/overlay.rbl" > /dev/null
"$venv/bin/python" tests/python/viewer_check.py "$work/run.rrd" "$work/overlay.rbl" "$work/overlay.png" overlay
"$odolab" blueprint --tab 5 --out "$work/frames.rbl" > /dev/null
"$venv/bin/python" tests/python/viewer_check.py "$work/run.rrd" "$work/frames.rbl" "$work/frames.png" frames
