#!/usr/bin/env bash
# What a live `--web` lesson keeps for late joiners, per hour, against the headless recording of
# the same run: a 1x lesson (ONE_X_MINUTES, default 10) and an hour of lesson at --speed 12
# (5 minutes), side by side. For each: the history's bytes (what odolab reports at the end: what
# a late joiner is sent), MB per hour of lesson, bytes per step against the headless .rrd of the
# same duration, and odolab's RSS every 30 s with the load average (a shared machine: figures
# are taken as they come). The history is exact bytes; RSS includes everything else.
#   bench/live-memory.sh
#   ONE_X_MINUTES=2 bench/live-memory.sh
set -euo pipefail
cd "$(dirname "$0")/.."
# PROFILE=dev measures the dev build (what `cargo run` builds) instead of --release.
profile=${PROFILE:-release}
cargo build --profile "$profile" --quiet
bin="${CARGO_TARGET_DIR:-target}/$([ "$profile" = dev ] && echo debug || echo "$profile")/odolab"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
one_x=$(( ${ONE_X_MINUTES:-10} * 60 ))
port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

headless() { # duration -> B/step of the headless .rrd
    "$bin" run --duration "$1" --save "$work/h$1.rrd" > /dev/null
    awk -v b="$(stat -c %s "$work/h$1.rrd")" -v s=$(( $1 * 20 + 1 )) 'BEGIN { printf "%.0f", b / s }'
}

lesson() { # name, speed, sim seconds
    local name=$1 speed=$2 sim=$3
    "$bin" run --web --no-linger --speed "$speed" --duration "$sim" --save "$work/$name.rrd" \
        --web-port "$(port)" --grpc-port "$(port)" > "$work/$name.log" 2>&1 &
    local pid=$! samples="" t=0
    local clk; clk=$(getconf CLK_TCK)
    while kill -0 "$pid" 2> /dev/null; do
        sleep 30; t=$(( t + 30 ))
        local rss; rss=$(awk '/VmRSS/ { printf "%.0f", $2 / 1024 }' "/proc/$pid/status" 2> /dev/null) || break
        local cpu; cpu=$(awk -v c="$clk" -v t="$t" '{ printf "%.0f", 100 * ($14 + $15) / c / t }' "/proc/$pid/stat" 2> /dev/null) || break
        samples+=" ${t}s:${rss}MB/cpu${cpu}%/load$(cut -d' ' -f1 /proc/loadavg)"
    done
    wait "$pid"
    echo "$samples" > "$work/$name.samples"
}

echo "start: load $(cut -d' ' -f1-3 /proc/loadavg)"
lesson one_x 1 "$one_x" &
lesson twelve_x 12 3600 &
wait
for case in "one_x 1 $one_x" "twelve_x 12 3600"; do
    set -- $case
    name=$1 speed=$2 sim=$3
    file_bps=$(headless "$sim")
    line=$(grep '^the web stream keeps' "$work/$name.log")
    bytes=$(sed -n 's/^the web stream keeps \([0-9.]*\) MB.*/\1/p' <<< "$line")
    awk -v n="$name" -v s="$speed" -v sim="$sim" -v mb="$bytes" -v f="$file_bps" 'BEGIN {
        steps = sim * 20 + 1; bps = mb * 1e6 / steps
        printf "%s (--speed %s, %.0f min of lesson): history %.1f MB = %.0f MB per hour of lesson, %.0f B/step; headless .rrd %d B/step; ratio %.2f\n",
            n, s, sim / 60, mb, mb * 3600 / sim, bps, f, bps / f }'
    echo "  $line"
    echo "  RSS/CPU/load every 30 s:$(cat "$work/$name.samples")"
done
echo "end: load $(cut -d' ' -f1-3 /proc/loadavg)"
