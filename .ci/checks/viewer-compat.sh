#!/usr/bin/env bash
# Which Rerun viewers open odolab's recordings (issue 23): a recording written by odolab (rerun
# 0.36.3) is opened by the newest viewer PyPI serves (`pip index versions rerun-sdk`), headless on
# software Vulkan, with the recording's own layout (tab 4), and all five paths must be drawn
# (tests/python/viewer_compat.py). The README and docs/src/reference/recording.md say what it
# found. Installs mesa-vulkan-drivers + libvulkan1 (apt-get) and the newest rerun-sdk (a venv
# under target/) when missing.
set -euo pipefail
cd "$(dirname "$0")/../.."
export RERUN_ANALYTICS=0
if ! dpkg -s mesa-vulkan-drivers libvulkan1 > /dev/null 2>&1; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq > /dev/null
    apt-get install -y -qq mesa-vulkan-drivers libvulkan1 > /dev/null
fi
venv=target/venv-rerun-newest
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
# "rerun-sdk (0.41.0)" is the first line pip prints.
newest=$("$venv/bin/pip" index versions rerun-sdk 2> /dev/null | sed -n '1s/^rerun-sdk (\(.*\))$/\1/p')
[ -n "$newest" ] || { echo "FAIL: pip index versions rerun-sdk named no version" >&2; exit 1; }
have=$("$venv/bin/python" -c 'import rerun; print(rerun.__version__)' 2> /dev/null || true)
if [ "$have" != "$newest" ]; then
    "$venv/bin/pip" install --quiet "rerun-sdk==$newest"
fi
echo "newest rerun-sdk on PyPI: $newest"

cargo build --quiet
odolab="${CARGO_TARGET_DIR:-target}/debug/odolab"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$odolab" run --duration 120 --tab 4 --save "$work/run.rrd" > /dev/null
"$venv/bin/python" tests/python/viewer_compat.py "$work/run.rrd" "$work/compat.png"
