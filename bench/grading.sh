#!/usr/bin/env bash
# How long grading a class takes (issue 21 item 8): `odolab check --each` over N submissions
# (default 40; copies of the test programs of tests/python/check_*.py that end by themselves,
# each 16 s simulated = 320 steps with the add-on's request window, the official client 2.0.4),
# each against a fresh twin on a port of its own. Prints the wall time of one submission
# (median, min, max) and of the whole class.
# Usage: bench/grading.sh [N]
set -euo pipefail
cd "$(dirname "$0")/.."
n="${1:-40}"
cargo build --quiet --bin odolab
odolab="${CARGO_TARGET_DIR:-target}/debug/odolab"
venv=target/venv-student
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -c 'import coppeliasim_zmqremoteapi_client, cbor2' 2> /dev/null \
    || "$venv/bin/python" -m pip --disable-pip-version-check -q install \
        coppeliasim-zmqremoteapi-client==2.0.4 cbor2
work=target/bench-grading
rm -rf "$work"
programs=(correct_euler half_track_as_full full_track_as_half wheels_swapped degrees
    commanded_speeds wrong_wheel_radius angle_wrap e2_e3_swapped translation_wrong_frame
    publishes_nothing)
for i in $(seq 1 "$n"); do
    p="${programs[$(((i - 1) % ${#programs[@]}))]}"
    d="$work/submissions/$(printf 'student%02d' "$i")"
    mkdir -p "$d"
    cp "tests/python/check_$p.py" "$d/odometry.py"
done
start=$(date +%s.%N)
"$odolab" check --each "$work/submissions/*/odometry.py" --save "$work/graded" \
    --summary "$work/grades.csv" -- "$venv/bin/python" {} {port} > "$work/each.log" 2>&1 || true
end=$(date +%s.%N)
"$venv/bin/python" - "$work/grades.csv" "$start" "$end" << 'PY'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1], newline="")))
walls = [float(r["wall_s"]) for r in rows]
total = float(sys.argv[3]) - float(sys.argv[2])
print(f"grading: {len(rows)} submissions in {total:.1f} s wall "
      f"({total / len(rows):.2f} s each on average)")
print(f"one submission (320 steps): median {statistics.median(walls):.2f} s, "
      f"min {min(walls):.2f} s, max {max(walls):.2f} s")
print("verdicts: " + ", ".join(f"{v} {sum(r['verdict'] == v for r in rows)}"
                                for v in ("pass", "fail", "timeout", "error")))
PY
