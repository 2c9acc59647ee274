#!/usr/bin/env bash
# Issue 12, item 5: odolab's metrics equal evo's. Installs evo 1.38.1 into a venv under the
# target dir, runs `odolab run --export` on several scenes of the built-in simulator and on
# CoppeliaSim's twin (`odolab serve-sim` + `odolab run --sim coppelia`), then evo_ape and
# evo_rpe (delta 1 frame and 1 m, translation and angle) on the exported gt.tum / odo.tum, and
# requires every statistic of odolab's --summary JSON to equal evo's to 1e-9 relative
# (tests/python/evo_agreement.py). Also checks that `odolab export RUN.rrd` writes the same
# files as `run --export` and that evo_traj reads them.
set -euo pipefail
cd "$(dirname "$0")/../.."
source .ci/lib/serve-sim.bash

target="${CARGO_TARGET_DIR:-target}"
cargo build --quiet --bin odolab
bin="$target/debug/odolab"
python="${PYTHON:-python3}"
venv="$target/venv-evo"
work="$target/evo-check"
rm -rf "$work"
mkdir -p "$work"

[ -x "$venv/bin/evo_ape" ] || {
    "$python" -m venv "$venv"
    "$venv/bin/python" -m pip --disable-pip-version-check -q install evo==1.38.1
}
# evo keeps its settings in ~/.evo: keep them out of the user's home.
export HOME="$venv/home"
mkdir -p "$HOME"
echo "--- $("$venv/bin/python" -m pip show evo | sed -n 's/^Version: /evo /p')"

serve_sim_pid=""
cleanup() { if [ -n "$serve_sim_pid" ]; then kill "$serve_sim_pid" 2>/dev/null || true; fi; }
trap cleanup EXIT

agree() { # agree LABEL DIR: evo against the run in DIR
    "$venv/bin/python" tests/python/evo_agreement.py "$venv/bin" "$2/export" "$2/summary.json" "$1"
}

for scene in arena circle figure8 square-cw; do
    dir="$work/builtin-$scene"
    mkdir -p "$dir"
    "$bin" run --scene "$scene" --duration 120 --save "$dir/run.rrd" \
        --summary "$dir/summary.json" --export "$dir/export" >"$dir.log"
    agree "builtin $scene" "$dir"
done

# A recording exported afterwards gives the very same files (computed again from raw/).
"$bin" export "$work/builtin-arena/run.rrd" --out "$work/reexport" >/dev/null
for f in gt.tum odo.tum e1.tum e2.tum e3.tum steps.csv; do
    cmp "$work/builtin-arena/export/$f" "$work/reexport/$f"
done
"$venv/bin/evo_traj" tum "$work/reexport/gt.tum" "$work/reexport/odo.tum" "$work/reexport/e3.tum" >/dev/null
# steps.csv as a student reads it: pandas (evo's dependency), every column numeric, one row per
# record, the header as documented.
"$venv/bin/python" - "$work/reexport/steps.csv" <<'PY'
import sys, pandas
df = pandas.read_csv(sys.argv[1])
assert len(df) == 2401, len(df)
assert all(pandas.api.types.is_numeric_dtype(t) for t in df.dtypes), df.dtypes
assert list(df.columns[:5]) == ["t_s", "sim_time_s", "step", "segment", "dt_s"], list(df.columns)
assert df["step"].tolist() == list(range(2401))
print(f"pandas reads steps.csv: {len(df)} rows x {len(df.columns)} numeric columns")
PY
echo "odolab export of the arena recording: the same files as run --export; evo_traj reads them"

# Both backends: the twin speaks CoppeliaSim's protocol, odolab steps it.
for scene in figure8 arena; do
    dir="$work/coppelia-$scene"
    mkdir -p "$dir"
    start_serve_sim "$bin" "$dir/serve-sim.log" --scene "$scene" --seed 7 --no-queue-window
    # On the arena odolab drives (the README's `--drive square`); on figure8 the scene's script.
    drive=()
    [ "$scene" = arena ] && drive=(--drive square)
    "$bin" run --sim coppelia --sim-url "$serve_sim_endpoint" --duration 60 "${drive[@]}" \
        --save "$dir/run.rrd" --summary "$dir/summary.json" --export "$dir/export" >"$dir.log"
    kill "$serve_sim_pid"
    wait "$serve_sim_pid" 2>/dev/null || true
    serve_sim_pid=""
    agree "coppelia twin $scene" "$dir"
done
echo "evo agreement: odolab's APE and RPE equal evo 1.38.1's on every run"
