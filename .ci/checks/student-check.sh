#!/usr/bin/env bash
# Issue 21, items 5, 8, 9, 11: the test programs of tests/python/check_*.py (a correct Euler
# implementation, one per known mistake, one that publishes nothing, one that crashes half-way,
# one that never stops), run with the official client (coppeliasim-zmqremoteapi-client 2.0.4 in a
# venv under target/) the way a teacher grades a class: `odolab check --each` over a folder of
# submissions, each against a fresh twin on a port of its own, with the example rubric, JUnit XML
# and Gradescope reports. Then:
#  - the correct program passes with a deviation <= 1e-9 m; every mistake program fails with its
#    own mistake named and no other; nothing-published, crash and timeout are reported as such;
#  - the grades CSV has one row per submission (read back by Python's csv module), the JUnit XML
#    is read back by junitparser (a real JUnit consumer) and the Gradescope results by json;
#  - a single check (the wrong time step, on a 25 ms scene) writes the same reports.
# Prints how long one submission took and the whole class.
set -euo pipefail
cd "$(dirname "$0")/../.."
export RERUN_ANALYTICS=0

cargo build --quiet --bin odolab
odolab="${CARGO_TARGET_DIR:-target}/debug/odolab"
venv=target/venv-student
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
if ! "$venv/bin/python" -c 'import coppeliasim_zmqremoteapi_client, cbor2, junitparser' 2> /dev/null; then
    "$venv/bin/python" -m pip --disable-pip-version-check -q install \
        coppeliasim-zmqremoteapi-client==2.0.4 cbor2 junitparser
fi
py="$venv/bin/python"
work=target/student-check
rm -rf "$work"
mkdir -p "$work/submissions"

# A class folder: submissions/<name>/odometry.py, one per test program.
programs=(correct_euler half_track_as_full full_track_as_half wheels_swapped degrees
    commanded_speeds wrong_wheel_radius angle_wrap e2_e3_swapped translation_in_wrong_frame
    publishes_nothing crashes never_stops)
for name in "${programs[@]}"; do
    src="tests/python/check_$name.py"
    [ "$name" = translation_in_wrong_frame ] && src=tests/python/check_translation_wrong_frame.py
    mkdir -p "$work/submissions/$name"
    cp "$src" "$work/submissions/$name/odometry.py"
done

echo "--- odolab check --each over ${#programs[@]} submissions"
start=$(date +%s.%N)
set +e
"$odolab" check --each "$work/submissions/*/odometry.py" --scene circle --require-experiments \
    --timeout 20 --save "$work/recordings" --summary "$work/grades.csv" \
    --junit "$work/junit.xml" --gradescope "$work/gradescope" --rubric scenes/rubric.toml \
    -- "$py" {} {port} > "$work/each.log" 2>&1
code=$?
set -e
end=$(date +%s.%N)
cat "$work/each.log"
[ "$code" = 1 ] || { echo "FAIL: --each exited $code, expected 1 (some submissions fail)" >&2; exit 1; }

"$py" - "$work" << 'PY'
import csv, json, os, sys
import junitparser

work = sys.argv[1]
rows = {r["submission"]: r for r in csv.DictReader(open(f"{work}/grades.csv", newline=""))}
failures = []

def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what, flush=True)
    if not ok:
        failures.append(what)

def summary(name):
    return json.load(open(f"{work}/recordings/{name}.json"))

check(len(rows) == 13, f"13 rows in grades.csv ({len(rows)})")
s = summary("correct_euler")
check(rows["correct_euler"]["verdict"] == "pass", "the correct Euler program passes")
check(s["student_max_deviation_from_reference_m"] <= 1e-9,
      f"its deviation from the reference <= 1e-9 m ({s['student_max_deviation_from_reference_m']:.2e})")
check(s["mistakes"] == [], f"no mistake named for it ({s['mistakes']})")
for mistake in ["half_track_as_full", "full_track_as_half", "wheels_swapped", "degrees",
                "commanded_speeds", "wrong_wheel_radius", "angle_wrap", "e2_e3_swapped",
                "translation_in_wrong_frame"]:
    got = summary(mistake)["mistakes"]
    check(rows[mistake]["verdict"] == "fail" and got == [mistake],
          f"{mistake}: fails, diagnosed {got}")
    check(rows[mistake]["mistakes"] == mistake, f"{mistake}: the CSV names it")
s = summary("publishes_nothing")
check(rows["publishes_nothing"]["verdict"] == "fail" and s["mistakes"] == ["nothing_published"],
      f"publishes_nothing: fails, diagnosed {s['mistakes']}")
check("signal.odolab.pose" in " ".join(s["diagnosis"]), "publishes_nothing: told what to add")
s = summary("crashes")
check(rows["crashes"]["verdict"] == "fail" and s["program"]["exit_code"] == 1,
      f"crashes: fails, its exit status reported ({s['program']['exit_code']})")
check(s["student_poses"] >= 150 and os.path.getsize(f"{work}/recordings/crashes.rrd") > 10000,
      f"crashes: what it published before the crash is kept ({s['student_poses']} poses, .rrd "
      f"{os.path.getsize(f'{work}/recordings/crashes.rrd')} B)")
check(rows["never_stops"]["verdict"] == "timeout" and rows["never_stops"]["timed_out"] == "true",
      f"never_stops: marked timeout ({rows['never_stops']['verdict']})")

# JUnit, read back by a real consumer.
xml = junitparser.JUnitXml.fromfile(f"{work}/junit.xml")
suites = {s.name: s for s in xml}
check(len(suites) == 13, f"JUnit: 13 test suites ({len(suites)})")
ok_cases = list(suites["correct_euler"])
check(len(ok_cases) == 5 and all(c.is_passed for c in ok_cases),
      f"JUnit: correct_euler's 5 criteria pass ({[(c.name, c.is_passed) for c in ok_cases]})")
bad = [c for c in suites["wheels_swapped"] if not c.is_passed]
check(len(bad) >= 1 and bad[0].name.startswith("matches_reference")
      and "swapped" in bad[0].result[0].text,
      "JUnit: wheels_swapped fails matches_reference, the diagnosis in the failure's text")

# Gradescope: one results.json per submission, the rubric's points.
g = json.load(open(f"{work}/gradescope/correct_euler.json"))
check(g["score"] == 10 and all({"name", "score", "max_score", "output"} <= set(t) for t in g["tests"]),
      f"Gradescope: correct_euler scores 10 of 10 by scenes/rubric.toml ({g['score']})")
g = json.load(open(f"{work}/gradescope/e2_e3_swapped.json"))
check(g["score"] == 8, f"Gradescope: e2_e3_swapped loses the experiments' 2 points ({g['score']})")
one = float(rows["correct_euler"]["wall_s"])
print(f"one submission (correct_euler, 16 s simulated, 320 steps): {one:.1f} s wall")
sys.exit(1 if failures else 0)
PY
echo "the class of ${#programs[@]}: $("$py" -c "print(round($end - $start, 1))") s wall, never_stops' --timeout 20 included"

echo "--- a single check writes the same reports: the wrong time step on a 25 ms scene"
set +e
"$odolab" check --bind 'tcp://127.0.0.1:*' --scene tests/python/check-scene-25ms.toml \
    --summary "$work/dt.json" --save "$work/dt.rrd" --junit "$work/dt-junit.xml" \
    --gradescope "$work/dt-results.json" -- "$py" tests/python/check_wrong_time_step.py \
    > "$work/dt.log" 2>&1
code=$?
set -e
cat "$work/dt.log"
[ "$code" = 1 ] || { echo "FAIL: the wrong time step exited $code, expected 1" >&2; exit 1; }
"$py" - "$work" << 'PY'
import json, sys
import junitparser
work = sys.argv[1]
s = json.load(open(f"{work}/dt.json"))
assert s["mistakes"] == ["wrong_time_step"], s["mistakes"]
xml = junitparser.JUnitXml.fromfile(f"{work}/dt-junit.xml")
cases = [c for suite in xml for c in suite]
assert any(not c.is_passed and c.name.startswith("matches_reference") for c in cases), cases
g = json.load(open(f"{work}/dt-results.json"))
assert g["score"] < sum(t["max_score"] for t in g["tests"]), g
print("ok    wrong_time_step: fails, diagnosed ['wrong_time_step'], JUnit and Gradescope written")
PY
echo "student check: every test program gets its own verdict and diagnosis"
