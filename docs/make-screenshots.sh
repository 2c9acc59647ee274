#!/usr/bin/env bash
# Regenerates the guide's pictures in docs/src/images/ (mdBook serves only files under docs/src):
# tab{1..5}-*.png, a 120 s run of the default arena, and the same tabs for
# `--rot-deg 45 --tx 20 --ty -15 --scene circle` (tab{1..5}-*-circle.png), shown by the real Rerun
# viewer (headless, software Vulkan), one screenshot per tab; and calibration-lesson.png,
# uncertainty-ellipses.png, compare.png (`--compare`, opened on its tab); check-correct.png and
# check-wheels-swapped.png (`odolab check` of examples/student_odometry.rs, correct and with the
# wheels swapped, on the Check tab the recording opens on).
# Needs: apt-get install -y mesa-vulkan-drivers libvulkan1 (done here if missing, as root).
set -euo pipefail
cd "$(dirname "$0")/.."
export RERUN_ANALYTICS=0
if ! dpkg -s mesa-vulkan-drivers libvulkan1 > /dev/null 2>&1; then
    apt-get install -y mesa-vulkan-drivers libvulkan1 > /dev/null
fi
venv=target/venv-rerun
[ -x "$venv/bin/rerun" ] || { python3 -m venv "$venv"; "$venv/bin/pip" install --quiet rerun-sdk==0.36.3; }
cargo build --quiet
odolab="${CARGO_TARGET_DIR:-target}/debug/odolab"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$odolab" run --duration 120 --save "$work/run.rrd" > /dev/null
"$odolab" run --duration 120 --rot-deg 45 --tx 20 --ty -15 --scene circle \
    --save "$work/circle.rrd" > /dev/null
names=(odo-vs-gt error experiments overlay frames)
for tab in 1 2 3 4 5; do
    "$odolab" blueprint --out "$work/tab$tab.rbl" --tab "$tab" > /dev/null
    for run in run circle; do
        suffix=""
        [ "$run" = circle ] && suffix="-circle"
        SHOT_WAIT=${SHOT_WAIT:-14} "$venv/bin/python" tools/viewer-screenshot.py \
            "$work/$run.rrd" "docs/src/images/tab$tab-${names[$((tab - 1))]}$suffix.png" "$work/tab$tab.rbl"
    done
done
# The calibration lesson (its own layout) and odometry's uncertainty (tab 1 of the run above).
"$odolab" calibrate --out "$work/geometry.toml" --save "$work/calibration.rrd" > /dev/null
SHOT_WAIT=${SHOT_WAIT:-14} "$venv/bin/python" tools/viewer-screenshot.py \
    "$work/calibration.rrd" docs/src/images/calibration-lesson.png
cp docs/src/images/tab1-odo-vs-gt.png docs/src/images/uncertainty-ellipses.png
"$odolab" run --duration 120 --compare --tab 6 --save "$work/compare.rrd" > /dev/null
SHOT_WAIT=${SHOT_WAIT:-14} "$venv/bin/python" tools/viewer-screenshot.py \
    "$work/compare.rrd" docs/src/images/compare.png
cargo build --quiet --examples
student="${CARGO_TARGET_DIR:-target}/debug/examples/student_odometry"
for mistake in none swap; do
    name=correct
    [ "$mistake" = swap ] && name=wheels-swapped
    # The swapped wheels fail the check (exit 1): that is the picture.
    "$odolab" check --bind 'tcp://127.0.0.1:*' --stop-after 30 --save "$work/check-$name.rrd" \
        -- "$student" --mistake "$mistake" > /dev/null || [ "$mistake" = swap ]
    SHOT_WAIT=${SHOT_WAIT:-14} "$venv/bin/python" tools/viewer-screenshot.py \
        "$work/check-$name.rrd" "docs/src/images/check-$name.png"
done
rm -f docs/src/images/*.png.log
