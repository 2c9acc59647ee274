#!/usr/bin/env bash
# The README's two set-up commands, timed from an empty target directory (issue 23): the first,
# `cargo run -- run` (the build, then the run), and the second, `cargo test`, split into building
# the tests (`cargo test --no-run`) and running them. Prints each figure with the machine it was
# measured on (cores, load average before and after, rustc). Takes 10-20 minutes on 2 cores and
# about 4 GB of disk (a temporary target directory, removed at the end). The load average matters:
# on a machine that also builds other things every figure grows.
set -euo pipefail
cd "$(dirname "$0")/.."
target=$(mktemp -d "${TMPDIR:-/tmp}/odolab-setup-times.XXXXXX")
trap 'rm -rf "$target"' EXIT
export CARGO_TARGET_DIR="$target" CARGO_TERM_COLOR=never

now() { date +%s.%N; }
secs() { awk -v a="$1" -v b="$2" 'BEGIN { s = b - a; printf "%d min %02d s", s / 60, s % 60 }'; }
echo "machine: $(nproc) cores, $(rustc --version), load average before: $(cut -d' ' -f1-3 /proc/loadavg)"

t0=$(now)
cargo build --quiet
t1=$(now)
cargo run --quiet -- run --save "$target/odolab.rrd" > /dev/null
t2=$(now)
crates=$(find "$target/debug/deps" -name '*.rlib' -printf '%f\n' | sed 's/-[0-9a-f]*\.rlib$//' | sort -u | wc -l)
cargo test --no-run --quiet 2> /dev/null
t3=$(now)
cargo test --quiet > "$target/test.log" 2>&1 || { tail -40 "$target/test.log"; exit 1; }
t4=$(now)
binaries=$(grep -c '^running [0-9]* tests' "$target/test.log" || true)

echo "1. cargo run -- run: build $(secs "$t0" "$t1") ($crates library crates), run $(secs "$t1" "$t2")"
echo "2. cargo test: build the tests $(secs "$t2" "$t3"), run them $(secs "$t3" "$t4") ($binaries test binaries)"
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
