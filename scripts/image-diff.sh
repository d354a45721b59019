#!/usr/bin/env bash
# Renders every committed scene (scenes/*.glb) with the radray of BASE (a commit, default HEAD~1)
# and with the work tree's, and compares every colour layer pixel by pixel.
#
#   scripts/image-diff.sh [BASE] [-- extra render options]
#
# Prints, per scene and layer, how many pixels differ at all and, where any do, the 4x4-block
# relative RMSE and the channel mean ratios (head / base). Exits 1 if any pixel differs, so a
# pure move (which must keep every image bit-identical) is checked by its exit code; a change
# that may move random streams is judged by the figures printed.
#
# BASE is built in a git worktree under target/image-diff/ with its own target folder (the
# first run builds it whole, later runs reuse it). Renders are 256 pixels wide at the default
# quality unless options after `--` say otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."
base=${1:-HEAD~1}
shift || true
[ "${1:-}" = "--" ] && shift
extra=("$@")
root=target/image-diff
rev=$(git rev-parse --verify "$base^{commit}")
mkdir -p "$root"
if [ ! -d "$root/base" ]; then
    git worktree add --detach "$root/base" "$rev" >/dev/null
else
    git -C "$root/base" checkout --quiet --detach "$rev"
fi
echo "base $(git -C "$root/base" log --oneline -1)" >&2
(cd "$root/base" && CARGO_TARGET_DIR="$PWD/../target" cargo build --release --quiet --bin radray)
cargo build --release --quiet --bin radray
base_bin="$root/target/release/radray"
head_bin=target/release/radray
status=0
printf '%-28s %-10s %10s %14s %s\n' scene layer differing block-rel-RMSE "mean ratio (R G B)"
for scene in scenes/*.glb; do
    name=$(basename "$scene" .glb)
    for side in base head; do
        bin=$base_bin
        [ "$side" = head ] && bin=$head_bin
        mkdir -p "$root/out-$side"
        "$bin" --quiet render "$scene" -o "$root/out-$side/$name.exr" --width 256 "${extra[@]}" 2>"$root/out-$side/$name.log" \
            || { echo "$side failed on $scene:" >&2; cat "$root/out-$side/$name.log" >&2; exit 2; }
    done
    for layer in combined radiosity specular raytrace; do
        report=$("$head_bin" compare "$root/out-head/$name.exr" "$root/out-base/$name.exr" --layer "$layer" --reference-layer "$layer" --block 4 2>/dev/null) || continue
        differing=$(sed -n 's/^pixels differing: *\([0-9]*\).*/\1/p' <<<"$report")
        rel=$(sed -n 's/^relative RMSE (all): *//p' <<<"$report")
        means=$(sed -n 's/^mean ratio (R G B): *//p' <<<"$report")
        printf '%-28s %-10s %10s %14s %s\n' "$name" "$layer" "$differing" "$rel" "$means"
        [ "$differing" = 0 ] || status=1
    done
done
exit $status
