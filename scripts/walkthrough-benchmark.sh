#!/usr/bin/env bash
# What a walk-through costs: radray renders every frame of a committed room's camera walk from
# one solve; Mitsuba 3 renders the same frames at the samples per pixel that reach radray's
# error on one frame. Prints the total times and their ratio, matched per pixel and on 4x4
# blocks (the README's table).
#
#   scripts/walkthrough-benchmark.sh [OUTDIR]
#
# Settings by environment (defaults): SCENE (scenes/office.glb), CAMERA (walk), FPS (24),
# FRAMES (0..119), WIDTH x HEIGHT (512 x 288), REFERENCE_SPP (4096: the converged frame the
# errors are measured against), CURVE_SPP (the Mitsuba sample counts tried), EVERY (10: Mitsuba
# renders every EVERY-th frame at the matched counts, and its total is that time scaled to all
# the frames; EVERY=1 renders them all; EVERY_PIXEL, default EVERY, for the per-pixel match,
# whose counts are larger), PYTHON (a Python with mitsuba 3 and numpy; /tmp/pv/bin/python),
# RADRAY (target/release/radray, built if missing).
#
# Mitsuba's time per frame includes loading the scene and building its BVH, as a walk-through
# of separate Mitsuba runs would; radray's is one solve plus the frames, as one run renders
# them. Both run on every core of this machine, one after the other.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-target/walkthrough-benchmark}"
scene="${SCENE:-scenes/office.glb}" camera="${CAMERA:-walk}" fps="${FPS:-24}" frames="${FRAMES:-0..119}"
width="${WIDTH:-512}" height="${HEIGHT:-288}" reference_spp="${REFERENCE_SPP:-4096}"
curve_spp="${CURVE_SPP:-4,8,16,32,64,128,256,512,1024}" every="${EVERY:-10}" every_pixel="${EVERY_PIXEL:-${EVERY:-10}}" python="${PYTHON:-/tmp/pv/bin/python}"
radray="${RADRAY:-target/release/radray}"
[ -x "$radray" ] || cargo build --release
"$python" -c "import mitsuba, numpy" || { echo "walkthrough-benchmark: $python has no mitsuba (pip install mitsuba numpy)" >&2; exit 1; }
first="${frames%%..*}" last="${frames##*..}"
count=$((last - first + 1))
middle=$(((first + last) / 2))
mkdir -p "$out/radray" "$out/mitsuba"
now() { date +%s.%N; }
elapsed() { echo "$2 - $1" | bc; }

echo "== radray: one solve, then $count frames at ${width}x${height}"
t0=$(now)
"$radray" solve -q "$scene" -o "$out/solution.rrs"
t1=$(now)
"$radray" render -q "$scene" --camera "$camera" --solution "$out/solution.rrs" --fps "$fps" --frames "$frames" \
    --width "$width" --height "$height" --no-video --layers combined -o "$out/radray/walk.####.exr"
t2=$(now)
solve_s=$(elapsed "$t0" "$t1")
frames_s=$(elapsed "$t1" "$t2")
radray_s=$(elapsed "$t0" "$t2")
printf 'radray: solve %.1f s, %d frames %.1f s (%.2f s a frame), total %.1f s\n' "$solve_s" "$count" "$frames_s" "$(echo "$frames_s / $count" | bc -l)" "$radray_s"

time_of() { echo "scale=6; $1 / $fps" | bc -l; }
reference="$out/reference-$middle.exr"
if [ ! -f "$reference" ]; then
    echo "== Mitsuba: the reference of frame $middle at $reference_spp spp"
    "$python" reference/mitsuba_reference.py "$scene" "$reference" --camera "$camera" --time "$(time_of "$middle")" \
        --width "$width" --height "$height" --spp "$reference_spp" --passes 4 >/dev/null
fi
echo "== Mitsuba: error against time on frame $middle, and radray's frame measured the same way"
radray_frame="$out/radray/walk.$(printf %04d "$middle").exr"
"$python" reference/mitsuba_reference.py "$scene" "$reference" --camera "$camera" --time "$(time_of "$middle")" \
    --curve "$out/curve.csv" --curve-spp "$curve_spp" --measure "$radray_frame" | grep -v '^wrote'

# The fewest samples whose error is at most radray's, per pixel (column 4) and on 4x4 blocks
# (column 3); the largest tried if none reaches it (then Mitsuba's cost is a lower bound).
matched() {
    awk -F, -v col="$1" 'NR == 2 { target = $col } NR > 2 && !found && $col <= target { print $1; found = 1 } END { if (!found) print "-" $1 }' "$out/curve.csv"
}
radray_block=$(awk -F, 'NR == 2 { print $3 }' "$out/curve.csv")
radray_pixel=$(awk -F, 'NR == 2 { print $4 }' "$out/curve.csv")
summary="$out/summary.csv"
echo "match,radray_error,mitsuba_spp,mitsuba_frames_rendered,mitsuba_seconds_rendered,mitsuba_seconds_all_frames,radray_seconds,ratio" > "$summary"
for match in block pixel; do
    if [ "$match" = block ]; then spp=$(matched 3); err=$radray_block; step=$every; else spp=$(matched 4); err=$radray_pixel; step=$every_pixel; fi
    bound=""
    case "$spp" in -*) spp="${spp#-}"; bound=" (no count tried reaches radray's error: a lower bound)" ;; esac
    echo "== Mitsuba: one frame in $step from frame $first, at $spp spp (radray's error on $match: $err)"
    rendered=0 seconds=0
    for ((k = first; k <= last; k += step)); do
        exr="$out/mitsuba/walk-$spp.$(printf %04d "$k").exr"
        [ -f "${exr%.exr}.json" ] || "$python" reference/mitsuba_reference.py "$scene" "$exr" --camera "$camera" --time "$(time_of "$k")" \
            --width "$width" --height "$height" --spp "$spp" >/dev/null
        s=$("$python" -c "import json,sys; print(json.load(open(sys.argv[1]))['seconds'])" "${exr%.exr}.json")
        seconds=$(echo "$seconds + $s" | bc -l)
        rendered=$((rendered + 1))
    done
    all=$(echo "$seconds * $count / $rendered" | bc -l)
    ratio=$(echo "$all / $radray_s" | bc -l)
    printf '%s: Mitsuba %d spp, %d frames in %.1f s, so %d frames in %.0f s; radray %.1f s; Mitsuba / radray %.1f%s\n' "$match" "$spp" "$rendered" "$seconds" "$count" "$all" "$radray_s" "$ratio" "$bound"
    echo "$match,$err,$spp,$rendered,$seconds,$all,$radray_s,$ratio" >> "$summary"
done
echo "wrote $summary"
