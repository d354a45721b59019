#!/usr/bin/env bash
# Every bound the tests hold a measured figure to (tests/common/bound.rs), beside today's figure:
# runs the suite (or the cargo test arguments given) with --nocapture and lists the `bound:` lines,
# those whose figure has drifted furthest from the one their bound was set from first. A ratio far
# below 1 is a bound gone stale (the figure improved: set it again from the new figure); one near
# 1.25 is a figure about to fail.
#
#   scripts/bounds.sh                              # the whole suite, about 10 minutes on 2 cores
#   scripts/bounds.sh --test cornell_reference     # one test file
set -euo pipefail
cd "$(dirname "$0")/.."
log=$(mktemp)
trap 'rm -f "$log"' EXIT
args=("$@")
if [ ${#args[@]} = 0 ]; then args=(--workspace); fi
cargo test --release "${args[@]}" -- --nocapture --test-threads 1 >"$log" 2>&1 || echo "(some tests failed: their bounds are listed too)" >&2
grep -a '^bound: ' "$log" | sed 's/^bound: //' | while IFS= read -r line; do
    ratio=$(printf '%s\n' "$line" | sed -n 's/.*(\([0-9.]*\|NaN\) of measured)$/\1/p')
    printf '%8s  %s\n' "${ratio:--}" "$line"
done | sort -k1,1 -g -r
echo "$(grep -ac '^bound: ' "$log") bound(s)"
