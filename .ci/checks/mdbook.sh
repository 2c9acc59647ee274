#!/usr/bin/env bash
# The guide builds as a book (issue 23): mdBook, pinned, installed with `cargo install --locked`
# into the CI cache beside CARGO_TARGET_DIR (skipped when that version is already there; built in
# a directory of its own, removed afterwards, so odolab's build is not touched), then
# `mdbook build docs`: a chapter listed in docs/src/SUMMARY.md but missing fails it
# (create-missing = false). Links and examples are checked by `cargo test --test docs`.
set -euo pipefail
cd "$(dirname "$0")/../.."
version=0.5.4
target="${CARGO_TARGET_DIR:-$PWD/target}"
root="${MDBOOK_ROOT:-$target-tools/mdbook-$version}"
mdbook="$root/bin/mdbook"
if [ "$("$mdbook" --version 2> /dev/null)" != "mdbook v$version" ]; then
    echo "installing mdbook $version into $root"
    # Only what `mdbook build` needs (no `serve`/`watch`: tokio, axum, notify), in the dev profile:
    # a book of twenty pages renders in a second either way, and this compiles in a fraction of
    # the time of a release build on a 2-core machine.
    CARGO_TARGET_DIR="$root/build" cargo install --quiet --locked --debug --no-default-features \
        --features search --root "$root" mdbook --version "$version"
    rm -rf "$root/build"
fi
"$mdbook" --version
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$mdbook" build docs --dest-dir "$work/book" 2>&1 | tee "$work/build.log"
# mdBook reports problems it does not fail on (an unreadable include, a broken SUMMARY entry) as
# ERROR or WARN lines: the book is not clean then.
if grep -E '(ERROR|WARN)' "$work/build.log" > /dev/null; then
    echo "FAIL: mdbook build docs reported problems (above)" >&2
    exit 1
fi
for page in index.html teacher.html student.html reference/commands.html images/tab4-overlay.png; do
    [ -s "$work/book/$page" ] || { echo "FAIL: the book has no $page" >&2; exit 1; }
done
echo "mdbook: the guide builds ($(find "$work/book" -name '*.html' | wc -l) pages)"
