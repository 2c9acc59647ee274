#!/usr/bin/env bash
# A class of N on one live lesson: `bench/class.sh N` starts a 1x `odolab run --web --save`
# lesson (MINUTES, default 10) and N readers that join at random times, each rerun's own client
# saving what it receives (`rerun URL --save`). One reader stalls (SIGSTOP) for STALL seconds and
# then resumes, one disconnects halfway, one reloads (disconnects and joins again); BROWSERS
# headless Chromiums (default 2) watch the lesson too. At the end it checks that every reader
# that stayed received every step from step 0 to the lesson's last, the lesson's pacing (wall
# time against sim time), and prints odolab's CPU and memory with the load average (the machine
# is shared: figures are taken as they come).
#   bench/class.sh 40
#   MINUTES=2 BROWSERS=0 bench/class.sh 10
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-40}
minutes=${MINUTES:-10}
browsers=${BROWSERS:-2}
stall=${STALL:-60}
seconds=$(( minutes * 60 ))
venv=target/venv-bench
if [ ! -x "$venv/bin/rerun" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q rerun-sdk==0.36.3 websocket-client
fi
if [ "$browsers" -gt 0 ] && [ ! -x /usr/bin/chromium ]; then
    apt-get update -qq && apt-get install -y -qq chromium > /dev/null
fi
# PROFILE=dev measures the dev build (what `cargo run` builds) instead of --release.
profile=${PROFILE:-release}
cargo build --profile "$profile" --quiet
# The viewer binary itself (the venv's `rerun` is a Python wrapper: a signal to it would not
# stall or end the reader).
rerun_bin=$("$venv/bin/python" -c 'import os, rerun_cli; print(os.path.join(os.path.dirname(rerun_cli.__file__), "rerun"))')
bin="${CARGO_TARGET_DIR:-target}/$([ "$profile" = dev ] && echo debug || echo "$profile")/odolab"
work=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill -CONT "$p" 2> /dev/null || true; kill "$p" 2> /dev/null || true; done; rm -rf "$work"; }
trap cleanup EXIT
port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
web=$(port); grpc=$(port)
"$bin" run --web --no-linger --speed 1 --duration "$seconds" --save "$work/lesson.rrd" \
    --web-port "$web" --grpc-port "$grpc" > "$work/lesson.log" 2>&1 &
lesson=$!; pids+=("$lesson")
until grep -q '^running ' "$work/lesson.log"; do
    kill -0 "$lesson" 2> /dev/null || { echo "class.sh: the lesson did not start:"; cat "$work/lesson.log"; exit 1; }
    sleep 0.2
done
t0=$(date +%s.%N)
url="rerun+http://127.0.0.1:$grpc/proxy"
page=$(sed -n 's/^web viewer: open //p' "$work/lesson.log")
echo "lesson: $minutes min at 1x, $n readers, $browsers browsers; load $(cut -d' ' -f1-3 /proc/loadavg)"

reader() { # index, join delay (s)
    sleep "$2"
    exec "$rerun_bin" --bind 127.0.0.1 --port "$(port)" "$url" --save "$work/r$1.rrd" > "$work/r$1.log" 2>&1
}
readers=()
for i in $(seq 1 "$n"); do
    delay=$(( 5 + RANDOM % (seconds - 60) ))
    reader "$i" "$delay" &
    pids+=("$!"); readers+=("$!")
done
# The stalled one joins at once and is stopped a minute in; the one that disconnects leaves
# halfway; the one that reloads leaves a third in and joins again.
"$rerun_bin" --bind 127.0.0.1 --port "$(port)" "$url" --save "$work/stalled.rrd" > /dev/null 2>&1 & stalled=$!; pids+=("$stalled")
( sleep 60; kill -STOP "$stalled"; sleep "$stall"; kill -CONT "$stalled" ) & pids+=("$!")
"$rerun_bin" --bind 127.0.0.1 --port "$(port)" "$url" --save "$work/gone.rrd" > /dev/null 2>&1 & gone=$!; pids+=("$gone")
( sleep $(( seconds / 2 )); kill "$gone" ) & pids+=("$!")
"$rerun_bin" --bind 127.0.0.1 --port "$(port)" "$url" --save "$work/first-visit.rrd" > /dev/null 2>&1 & visit=$!; pids+=("$visit")
( sleep $(( seconds / 3 )); kill "$visit"; exec "$rerun_bin" --bind 127.0.0.1 --port "$(port)" "$url" --save "$work/reloaded.rrd" > /dev/null 2>&1 ) & pids+=("$!")
if [ "$browsers" -gt 0 ]; then
    "$venv/bin/python" - "$page" "$browsers" "$seconds" > "$work/browsers.log" 2>&1 <<'PY' &
import sys, time
sys.path.insert(0, "tools")
from headless_chromium import Chromium
url, n, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
pages = [Chromium() for _ in range(n)]
for p in pages:
    p.open(url)
time.sleep(seconds)
for p in pages:
    p.close()
PY
    pids+=("$!")
fi

# odolab's CPU and memory every 30 s.
clk=$(getconf CLK_TCK)
cpu() { awk -v c="$clk" '{ print ($14 + $15) / c }' "/proc/$lesson/stat" 2> /dev/null || echo 0; }
last_cpu=$(cpu); last_t=$(date +%s.%N); samples=""
while kill -0 "$lesson" 2> /dev/null; do
    sleep 30
    kill -0 "$lesson" 2> /dev/null || break
    now_cpu=$(cpu); now_t=$(date +%s.%N)
    rss=$(awk '/VmRSS/ { printf "%.0f", $2 / 1024 }' "/proc/$lesson/status" 2> /dev/null || echo -)
    share=$(awk -v a="$last_cpu" -v b="$now_cpu" -v s="$last_t" -v e="$now_t" 'BEGIN { printf "%.0f", 100 * (b - a) / (e - s) }')
    samples+=" $(awk -v s="$t0" -v e="$now_t" 'BEGIN { printf "%.0f", e - s }')s:${share}%/${rss}MB/load$(cut -d' ' -f1 /proc/loadavg)"
    last_cpu=$now_cpu; last_t=$now_t
done
wait "$lesson" || true
t1=$(date +%s.%N)
# Readers finish their files once their stream ends (the server lets lagging readers take what
# is queued for them for up to 60 s after the run).
for _ in $(seq 1 120); do
    alive=0
    for p in "${readers[@]}"; do kill -0 "$p" 2> /dev/null && alive=$(( alive + 1 )); done
    [ "$alive" -eq 0 ] && break
    sleep 1
done
echo "readers still running 120 s after the lesson: $alive of $n; odolab exited $(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.0f", b - a }') s after it started running"
echo "odolab CPU %/RSS/load every 30 s:$samples"
grep -E '^the web stream keeps|disconnected' "$work/lesson.log" || true
"$venv/bin/python" - "$work" "$n" <<'PY'
import os, sys
from rerun.experimental import RrdReader
work, n = sys.argv[1], int(sys.argv[2])

def rows(path):
    """step -> (sim time s, when odolab logged the row: its row id's clock, s) of /plots/x/gt."""
    got = {}
    try:
        for c in RrdReader(path).stream():
            if str(c.entity_path) == "/plots/x/gt":
                rb = c.to_record_batch()
                if "step" not in rb.schema.names:
                    continue  # the series' static styling
                ids = rb.column("rerun.controls.RowId").to_pylist()
                for s, t, i in zip(rb.column("step").to_pylist(), rb.column("sim_time").to_pylist(), ids):
                    got[s] = (t.total_seconds() if hasattr(t, "total_seconds") else t / 1e9,
                              int.from_bytes(i[:8], "big") / 1e9)
    except Exception as e:  # a file cut short reads as far as it goes
        print(f"  {os.path.basename(path)}: {e}")
    return got

lesson = rows(os.path.join(work, "lesson.rrd"))
last = max(lesson)
full = set(range(last + 1))
complete, paced = 0, None
for i in range(1, n + 1):
    got = rows(os.path.join(work, f"r{i}.rrd"))
    if set(got) == full:
        complete += 1
        paced = paced or got
    else:
        print(f"  reader {i}: {len(got)} steps, {len(full - set(got))} missing "
              f"(first {min(got) if got else '-'})")
print(f"readers with every step 0..{last}: {complete} of {n}")
if paced:
    # Pacing from the rows' own clocks: sim time against the wall time odolab logged them at.
    (s0, w0), (s1, w1) = paced[0], paced[last]
    worst = max(abs((w - w0) - (s - s0)) for s, w in paced.values())
    print(f"pacing: {s1 - s0:.1f} s of sim in {w1 - w0:.1f} s of wall ({100 * ((w1 - w0) / (s1 - s0) - 1):+.3f} %), "
          f"worst step {worst:.2f} s off the 1x line")
for name in ("stalled", "gone", "first-visit", "reloaded"):
    got = set(rows(os.path.join(work, f"{name}.rrd")))
    print(f"  {name}: {len(got)} steps" + (f", {min(got)}..{max(got)}" if got else "")
          + (" (all)" if got == full else ""))
PY
if [ "$browsers" -gt 0 ]; then cat "$work/browsers.log"; fi
