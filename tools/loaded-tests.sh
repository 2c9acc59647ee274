#!/usr/bin/env bash
# The whole test suite N times in a row while two CPU burners run on the (2-core) machine:
# no test may depend on how fast the machine is. Prints one line per run and a total.
# Usage: tools/loaded-tests.sh [N=10]
set -uo pipefail
cd "$(dirname "$0")/.."
runs=${1:-10}
cargo test --no-run --quiet 2>/dev/null || { echo "build failed"; exit 1; }
yes > /dev/null & b1=$!
yes > /dev/null & b2=$!
trap 'kill $b1 $b2 2>/dev/null' EXIT
passed=0 failed=0
for i in $(seq 1 "$runs"); do
    start=$(date +%s)
    if out=$(cargo test --quiet 2>&1); then
        passed=$((passed + 1)); verdict=passed
    else
        failed=$((failed + 1)); verdict=FAILED
        # The whole output is kept: a failure under load may not come back.
        log="${CARGO_TARGET_DIR:-target}/loaded-tests-failure-$i.log"
        echo "$out" > "$log"
        echo "$out" | grep -E "^test .* FAILED|panicked at" | head -5
        echo "(whole output: $log)"
    fi
    echo "run $i: $verdict in $(( $(date +%s) - start )) s (load $(cut -d' ' -f1 /proc/loadavg))"
done
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
