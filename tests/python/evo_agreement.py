#!/usr/bin/env python3
"""odolab's --summary numbers against evo's own, for one exported run (issue 12, item 5).

Usage: evo_agreement.py EVO_BIN_DIR EXPORT_DIR SUMMARY.json LABEL
Runs evo_ape (translation, angle_deg) and evo_rpe (delta 1 frame and 1 m, translation and
angle_deg) on EXPORT_DIR/gt.tum and odo.tum with --save_results, reads each result's stats.json
and requires every statistic to equal odolab's to 1e-9 relative. Where the two differ by less
than 1e-13 (m or deg) the difference is evo's own rounding — it forms relative poses as 4x4
products on metre-sized coordinates (~1e-16 x |p| per entry) — and counts as agreement only then;
such values (tiny minima) are counted and reported. Prints one table line per number; exits 1 on a disagreement."""
import json, os, subprocess, sys, tempfile, zipfile

REL = 1e-9
ABS = 1e-13

evo_bin, export_dir, summary_path, label = sys.argv[1:5]
ours = json.load(open(summary_path))
gt, odo = (os.path.join(export_dir, f) for f in ("gt.tum", "odo.tum"))

RUNS = [
    # (odolab key prefix, unit suffix, evo command, extra flags)
    ("ape_trans", "m", "evo_ape", ["-r", "trans_part"]),
    ("ape_yaw", "deg", "evo_ape", ["-r", "angle_deg"]),
    ("rpe_trans", "m", "evo_rpe", ["-r", "trans_part", "--delta", "1", "--delta_unit", "f"]),
    ("rpe_rot", "deg", "evo_rpe", ["-r", "angle_deg", "--delta", "1", "--delta_unit", "f"]),
    ("rpe_1m_trans", "m", "evo_rpe", ["-r", "trans_part", "--delta", "1", "--delta_unit", "m"]),
    ("rpe_1m_rot", "deg", "evo_rpe", ["-r", "angle_deg", "--delta", "1", "--delta_unit", "m"]),
]
STATS = ["rmse", "mean", "median", "std", "min", "max", "sse"]

failures = 0
floor_hits = 0
worst = 0.0
with tempfile.TemporaryDirectory() as tmp:
    for prefix, unit, tool, flags in RUNS:
        res = os.path.join(tmp, prefix + ".zip")
        cmd = [os.path.join(evo_bin, tool), "tum", gt, odo, *flags, "--save_results", res, "--no_warnings"]
        out = subprocess.run(cmd, capture_output=True, text=True)
        if out.returncode != 0:
            print(f"FAIL {label}: {' '.join(cmd)}\n{out.stdout}{out.stderr}", file=sys.stderr)
            sys.exit(1)
        with zipfile.ZipFile(res) as z:
            theirs = json.loads(z.read("stats.json"))
        for stat in STATS:
            key = f"{prefix}_{stat}_{unit}{'2' if stat == 'sse' else ''}"
            a, b = ours[key], float(theirs[stat])
            if a is None:
                print(f"FAIL {label}: {key} is null in odolab's summary, evo says {b!r}")
                failures += 1
                continue
            scale = max(abs(a), abs(b))
            rel = abs(a - b) / scale if scale > 0 else 0.0
            ok = rel <= REL or abs(a - b) <= ABS
            if rel > REL and ok:
                floor_hits += 1
            elif ok:
                worst = max(worst, rel)
            print(f"{'ok  ' if ok else 'FAIL'} {label:<28} {key:<26} odolab {a:<24.17g} evo {b:<24.17g} rel {rel:.1e}")
            failures += not ok
print(f"{label}: {'agree' if not failures else f'{failures} disagreements'}; worst relative difference "
      f"{worst:.2e}; {floor_hits} values within 1e-13 absolute but not 1e-9 relative")
sys.exit(1 if failures else 0)
