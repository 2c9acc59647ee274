#!/usr/bin/env bash
# Recording cost of `odolab run` (release build, default arena scene): steps per second, .rrd
# bytes per step and peak memory, headless and paced. Prints a table; takes about 3 minutes.
#   bench/recording.sh            # everything
#   PACED_SECONDS=30 bench/recording.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin="${CARGO_TARGET_DIR:-target}/release/odolab"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
paced=${PACED_SECONDS:-120}

printf '%-46s %9s %10s %11s %9s %10s\n' case steps wall_s steps/s B/step peak_MB
headless() { # name, duration, extra args...
    local name=$1 duration=$2; shift 2
    local steps=$(( ${duration%.*} * 20 + 1 ))
    /usr/bin/time -f '%e %M' -o "$work/time" "$bin" run --duration "$duration" --save "$work/h.rrd" "$@" > /dev/null
    read -r wall rss < "$work/time"
    local bytes; bytes=$(stat -c %s "$work/h.rrd")
    awk -v n="$name" -v s="$steps" -v w="$wall" -v b="$bytes" -v r="$rss" \
        'BEGIN { printf "%-46s %9d %10.2f %11.0f %9.0f %10.1f\n", n, s, w, s / (w > 0 ? w : 0.01), b / s, r / 1024 }'
}
headless "headless, 10k steps" 500
headless "headless, 100k steps" 5000
headless "headless, 72k steps (one simulated hour)" 3600
# A real-time run writes a file chunk every 10 s, i.e. every 200 steps at 20 Hz: same chunking,
# unpaced, for a whole hour.
headless "20 Hz chunking emulated, 72k steps (1 h)" 3600 --file-chunk-steps 200

paced_run() { # name, extra args...
    local name=$1; shift
    "$bin" run --duration "$paced" --speed 1 --save "$work/p.rrd" "$@" > "$work/p.log" 2>&1 &
    local pid=$! samples=""
    for t in $(seq 10 10 "$paced"); do
        sleep 10
        samples+=" $(awk '/VmRSS/ { printf "%.1f", $2 / 1024 }' "/proc/$pid/status" 2>/dev/null || echo -)"
    done
    wait "$pid"
    local steps=$(( paced * 20 + 1 )) bytes; bytes=$(stat -c %s "$work/p.rrd")
    awk -v n="$name" -v s="$steps" -v b="$bytes" -v p="$paced" \
        'BEGIN { printf "%-46s %9d %10d %11.0f %9.0f %10s\n", n, s, p, s / p, b / s, "see below" }'
    echo "    RSS every 10 s (MB):$samples"
}
paced_run "paced 20 Hz, --save only (${paced} s)"
paced_run "paced 20 Hz, --save + --web (${paced} s)" --web --no-linger --web-port 19090 --grpc-port 19877
