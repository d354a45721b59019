#!/usr/bin/env bash
# Measures how pass one scales with the scene: offices of about 1k to 1M triangles
# (radray-scenegen office ...), solved with the hierarchy and, where it fits in time, with
# patch and element; prints triangles, strategy, links, leaves, seconds and peak memory as a
# Markdown table (the README's scaling table comes from this script).
#
#   scripts/hierarchy-scaling.sh [--with-patch-element] [--max-rooms N]
set -euo pipefail
cd "$(dirname "$0")/.."
with_pe=0
max_rooms=12
while [ $# -gt 0 ]; do
    case $1 in
        --with-patch-element) with_pe=1 ;;
        --max-rooms) max_rooms=$2; shift ;;
    esac
    shift
done
cargo build --release --quiet --bin radray && cargo build --release --quiet -p radray-scenegen
dir=target/hierarchy-scaling
mkdir -p "$dir"
echo "| triangles | strategy | links | leaves | seconds | peak memory |"
echo "|---|---|---|---|---|---|"
# rooms_x rooms_z shelves books_per_shelf plants
for spec in "1 1 0 0 1" "1 1 1 400 1" "3 2 2 480 2" "6 4 2 480 2" "8 6 2 480 3" "12 8 2 480 4"; do
    read -r rx rz shelves books plants <<<"$spec"
    [ $((rx * rz)) -le "$max_rooms" ] || [ "$rx" = 1 ] || [ "$rx" = 3 ] || continue
    scene="$dir/office-$rx-$rz-$shelves-$books-$plants.glb"
    target/release/scenegen office "$rx" "$rz" "$shelves" "$books" "$plants" "$scene"
    tris=$(target/release/radray info "$scene" | sed -n 's/.*triangles: \([0-9]*\).*/\1/p')
    for mode in on off; do
        [ "$mode" = off ] && [ "$with_pe" = 0 ] && continue
        log="$dir/solve-$rx-$rz-$shelves-$books-$plants-$mode.log"
        if /usr/bin/time -f "TIME %e %M" timeout 900 target/release/radray solve "$scene" --hierarchy "$mode" --report "$dir/report.json" >"$log" 2>&1; then
            read -r secs kb < <(sed -n 's/^TIME \([0-9.]*\) \([0-9]*\)/\1 \2/p' "$log")
            links=$(sed -n 's/^hierarchy: \([0-9]*\) links.*/\1/p' "$log")
            leaves=$(sed -n -e 's/^pass one: .* \([0-9]*\) elements after.*/\1/p' -e 's/^hierarchy: .* \([0-9]*\) leaf elements.*/\1/p' "$log")
            echo "| $tris | $mode | ${links:--} | $leaves | $secs | $((kb / 1024)) MiB |"
        else
            echo "| $tris | $mode | - | - | did not finish (see $log) | |"
        fi
    done
done
