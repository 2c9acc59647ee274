#!/usr/bin/env bash
# Issue 19 item 7: the same runs recorded by two odolab binaries, compared value for value with
# tools/compare_recordings.py (rerun-sdk 0.36.3's own reader).
#
# Usage: tools/proof-recordings.sh BEFORE_BIN AFTER_BIN [OUT_DIR]
# (tools/proof-recordings.out: its output for b187ea1 against issue 19's consolidation, annotated)
#
# The runs (each binary serves its own twin for the third):
#   default    odolab run
#   square-cw  odolab run --scene square-cw --integrator exact --input encoder --duration 30
#   serve-sim  odolab serve-sim, and odolab run --sim coppelia against it (one free port for
#              both binaries, or $PORT)
#   calibrate  odolab calibrate (its geometry file is compared too)
# Prints one verdict per run (and each differing entity and component), exits 1 if any
# differ. The Python reader comes from $PYTHON if set, else a venv under target/ (made once).
set -uo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(dirname "$here")"
[ $# -ge 2 ] || { echo "usage: $0 BEFORE_BIN AFTER_BIN [OUT_DIR]" >&2; exit 2; }
before="$(realpath "$1")"
after="$(realpath "$2")"
out="${3:-$(mktemp -d)}"
mkdir -p "$out"
out="$(realpath "$out")"

if [ -z "${PYTHON:-}" ]; then
    venv="$repo/target/venv-rerun"
    if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c 'import rerun' 2>/dev/null; then
        python3 -m venv "$venv" && "$venv/bin/pip" install -q 'rerun-sdk==0.36.3' || exit 3
    fi
    PYTHON="$venv/bin/python"
fi

# One binary's four recordings into $out/$2/.
record() {
    local bin="$1" dir="$out/$2"
    rm -rf "$dir"
    mkdir -p "$dir"
    (
        cd "$dir" || exit 3
        "$bin" run --save default.rrd >default.out 2>&1 || echo "default run failed: $?"
        "$bin" run --scene square-cw --integrator exact --input encoder --duration 30 \
            --save square-cw.rrd >square-cw.out 2>&1 || echo "square-cw run failed: $?"
        # The same port for both binaries: the recording names the URL it read from.
        "$bin" serve-sim --bind "tcp://127.0.0.1:$port" --quiet >serve-sim.twin 2>&1 &
        local twin=$! endpoint=""
        for _ in $(seq 600); do
            endpoint="$(sed -n 's/^odolab serve-sim: serving on //p' serve-sim.twin | head -1)"
            [ -n "$endpoint" ] && break
            sleep 0.1
        done
        if [ -n "$endpoint" ]; then
            "$bin" run --sim coppelia --sim-url "$endpoint" --save serve-sim.rrd \
                >serve-sim.out 2>&1 || echo "serve-sim run failed: $?"
        else
            echo "serve-sim never said where it listens"
        fi
        kill "$twin" 2>/dev/null
        wait "$twin" 2>/dev/null
        "$bin" calibrate --save calibrate.rrd --out calibrate.toml >calibrate.out 2>&1 \
            || echo "calibrate failed: $?"
    )
}

port="${PORT:-$("$PYTHON" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')}"

echo "before: $before"
echo "after:  $after"
echo "recordings in $out/{before,after}"
record "$before" before
record "$after" after

status=0
for run in default square-cw serve-sim calibrate; do
    echo "== $run"
    if ! "$PYTHON" "$here/compare_recordings.py" "$out/before/$run.rrd" "$out/after/$run.rrd"; then
        status=1
    fi
done
echo "== calibrate.toml"
if diff "$out/before/calibrate.toml" "$out/after/calibrate.toml"; then
    echo "calibrate.toml: identical"
else
    status=1
fi
exit $status
