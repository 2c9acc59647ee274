#!/usr/bin/env bash
# Issue 10 item 4: odolab and the reference loop (tests/python/reference_experiment.py with the
# official Python client) side by side, in one run, each against a fresh `odolab serve-sim`
# (scene arena, stepped, SIM_S simulated seconds = SIM_S / 0.05 steps):
#   default     the twin's default: the add-on's request window (2 ms x clients) before each step
#   window W    the same twin, the window set to W s for the run (odolab --sim-queue-window W; the
#               reference loop calls sim.setThreadSwitchTiming(W))
#   no window   serve-sim --no-queue-window: a step on the first acknowledgement (not CoppeliaSim)
# odolab's figure is the whole `odolab run --sim coppelia` process (start, set-up, run, saving a
# recording), the reference loop's its stepped loop alone. Then odolab's client alone (cargo bench
# --bench coppelia) and the official client alone (bench/coppelia.py) against the default twin.
#
# Environment: PROFILE=dev|release (default release), SIM_S (default 100), WINDOW (default
# 0.0005), REPEAT (default 3: medians), ODOLAB_BIN (measure another odolab binary's client
# against this build's twin), ODOLAB_BIN_BEFORE (a second binary measured in the same rounds).
set -euo pipefail
cd "$(dirname "$0")/.."
source .ci/lib/serve-sim.bash

profile="${PROFILE:-release}"
target="${CARGO_TARGET_DIR:-target}"
if [ "$profile" = release ]; then
    cargo build --release --quiet --bin odolab
    twin_bin="$target/release/odolab"
    bench_flags=(--release)
else
    cargo build --quiet --bin odolab
    twin_bin="$target/debug/odolab"
    bench_flags=(--profile dev)
fi
run_bin="${ODOLAB_BIN:-$twin_bin}"
sim_s="${SIM_S:-100}"
window="${WINDOW:-0.0005}"
python="${PYTHON:-python3}"
venv=target/venv-bench
[ -x "$venv/bin/python" ] || "$python" -m venv "$venv"
"$venv/bin/python" -m pip --disable-pip-version-check -q install \
    coppeliasim-zmqremoteapi-client==2.0.4 cbor2
mkdir -p target/bench-coppelia

serve_sim_pid=""
stop_twin() {
    if [ -n "$serve_sim_pid" ]; then
        kill "$serve_sim_pid" 2>/dev/null || true
        wait "$serve_sim_pid" 2>/dev/null || true
        serve_sim_pid=""
    fi
}
trap stop_twin EXIT

raw=target/bench-coppelia/raw.tsv
: >"$raw"

# odolab_run BIN SERVE-SIM-FLAGS RUN-FLAGS DURATION: one `odolab run` against a fresh twin;
# prints "steps wall_s".
odolab_run() {
    local bin="$1" serve_flags="$2" run_flags="$3" duration="$4"
    # shellcheck disable=SC2086
    start_serve_sim "$twin_bin" target/bench-coppelia/serve-sim.log --quiet --scene arena $serve_flags
    local json=target/bench-coppelia/summary.json start end
    start=$(date +%s.%N)
    # shellcheck disable=SC2086
    if ! "$bin" run --sim coppelia --sim-url "$serve_sim_endpoint" --duration "$duration" \
        --save target/bench-coppelia/run.rrd --summary "$json" $run_flags \
        >target/bench-coppelia/run.log 2>&1; then
        echo "FAIL: odolab run $run_flags against serve-sim $serve_flags:" >&2
        cat target/bench-coppelia/run.log >&2
        exit 1
    fi
    end=$(date +%s.%N)
    stop_twin
    "$venv/bin/python" -c "import json; print(json.load(open('$json'))['steps'], $end - $start)"
}

# odolab_row LABEL SERVE-SIM-FLAGS RUN-FLAGS: the whole process for SIM_S s, and its loop alone
# (the difference from a run of SIM_S / 10 s takes out start-up and set-up); also for
# ODOLAB_BIN_BEFORE, interleaved, so both see the same load.
odolab_row() {
    local long short
    long=$(odolab_run "$run_bin" "$2" "$3" "$sim_s")
    short=$(odolab_run "$run_bin" "$2" "$3" "$(( sim_s / 10 ))")
    echo "odolab	$1	$long	$short" >>"$raw"
    if [ -n "${ODOLAB_BIN_BEFORE:-}" ]; then
        long=$(odolab_run "$ODOLAB_BIN_BEFORE" "$2" "$3" "$sim_s")
        short=$(odolab_run "$ODOLAB_BIN_BEFORE" "$2" "$3" "$(( sim_s / 10 ))")
        echo "before	$1	$long	$short" >>"$raw"
    fi
}

# reference_row LABEL SERVE-SIM-FLAGS SCRIPT-FLAGS: the reference loop against a fresh twin.
reference_row() {
    local line
    # shellcheck disable=SC2086
    start_serve_sim "$twin_bin" target/bench-coppelia/serve-sim.log --quiet --scene arena \
        --stop-after "$sim_s" $2
    # shellcheck disable=SC2086
    line=$(timeout 600 "$venv/bin/python" tests/python/reference_experiment.py \
        --port "${serve_sim_endpoint##*:}" --expect-cbor cbor2 --stop-after "$sim_s" $3 |
        grep '^loop: ')
    stop_twin
    echo "reference	$1	$line" >>"$raw"
}

repeat="${REPEAT:-3}"
echo "odolab $($run_bin --version 2>/dev/null || echo '?') ($profile build) against odolab serve-sim; $(nproc) cores; $(date -u +%FT%TZ); load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "$sim_s simulated seconds ($(( sim_s * 20 )) steps) per figure, scene arena; median of $repeat runs each"
for _ in $(seq "$repeat"); do
    odolab_row "default window (2 ms)" "" ""
    reference_row "default window (2 ms)" "" ""
    odolab_row "window $window s" "" "--sim-queue-window $window"
    reference_row "window $window s" "" "--switch-timing $window"
    odolab_row "--no-queue-window" "--no-queue-window" ""
    reference_row "--no-queue-window" "--no-queue-window" ""
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
echo
"$venv/bin/python" - "$raw" <<'PY'
import re, statistics, sys
rows = {}
for line in open(sys.argv[1]):
    who, label, *rest = line.rstrip("\n").split("\t")
    if who in ("odolab", "before"):
        (n_l, w_l), (n_s, w_s) = (map(float, r.split()) for r in rest)
        whole = n_l / w_l
        loop = (n_l - n_s) / (w_l - w_s)
        rows.setdefault((who, label), []).append((whole, loop, None))
    else:
        m = re.match(r"loop: (\d+) steps in ([\d.]+) s: (\d+) steps/s, ([\d.]+) ms per step; "
                     r"sim.step latency p50 ([\d.]+) ms", rest[0])
        rows.setdefault((who, label), []).append((None, float(m[3]), float(m[5])))
print("| client | twin | steps/s, whole process | loop steps/s | loop ms per step | sim.step p50, ms |")
print("|---|---|---:|---:|---:|---:|")
for (who, label), runs in rows.items():
    med = lambda i: statistics.median(r[i] for r in runs) if runs[0][i] is not None else None
    whole, loop, p50 = med(0), med(1), med(2)
    name = {"odolab": "odolab run", "before": "odolab run, BEFORE (ODOLAB_BIN_BEFORE)"}.get(
        who, "reference loop (Python)")
    print(f"| {name} | {label} | {f'{whole:.0f}' if whole else '—'} | {loop:.0f} | "
          f"{1000 / loop:.3f} | {f'{p50:.3f}' if p50 else '—'} |")
PY
echo

start_serve_sim "$twin_bin" target/bench-coppelia/serve-sim.log --quiet --scene arena
echo "odolab's client alone against the default twin (cargo bench --bench coppelia):"
ODOLAB_TWIN_URL="$serve_sim_endpoint" cargo bench "${bench_flags[@]}" --bench coppelia --quiet 2>/dev/null | grep -v '^$'
echo
"$venv/bin/python" bench/coppelia.py --port "${serve_sim_endpoint##*:}"
