#!/usr/bin/env bash
# Prints, from one run, the ratios that matter for morphmix as a build step:
#   build (one-region recipe) ÷ copy of the same file
#   build (10-target recipe)  ÷ copy
#   400k-triangle head ÷ 100k head (linearity), for the one-region build
#   2 threads ÷ 1 thread, for the 10-target build
#   peak memory ÷ input file size, for the one-region build
# Each timing is the median of $RUNS runs (default 7) of the release binary.
# Usage: benches/compare.sh [ASSET]   (default: the ICT head in $MORPHMIX_SHARED_ASSETS,
#        else ../shared/assets, else the 100k procedural head)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
RUNS=${RUNS:-7}
cargo build --release --quiet --example make_samples
cargo build --release --quiet
bin=target/release/morphmix
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

shared=${MORPHMIX_SHARED_ASSETS:-../shared/assets}
asset=${1:-}
if [ -z "$asset" ]; then
  if [ -f "$shared/ict-facekit/ict_facekit.glb" ]; then asset="$shared/ict-facekit/ict_facekit.glb"; else asset=samples/head_100k.glb; fi
fi
target_example() { case "$1" in *ict*) echo "jawOpen mouthSmile_L mouthSmile_R eyeBlink_L eyeBlink_R browInnerUp_L browDown_L cheekPuff_L mouthFunnel mouthPucker";; *) echo "jawOpen mouthSmileLeft mouthSmileRight eyeBlinkLeft eyeBlinkRight browInnerUp browDownLeft cheekPuff disgust mouthPucker";; esac; }

cat > "$work/one.yaml" <<'YAML'
version: 1
regions:
  mouth: { moving: { target: jawOpen, min_relative: 0.03 } }
targets:
  - { name: mouthOnly, regions: [ { region: mouth, target: jawOpen } ] }
YAML
ten() {
  printf 'version: 1\nregions:\n  left: { half_space: { point: [0, 0, 0], normal: [1, 0, 0] } }\ntargets:\n'
  i=0; for n in $(target_example "$1"); do printf '  - { name: t%s, regions: [ { region: left, target: %s } ] }\n' "$i" "$n"; i=$((i+1)); done
}
ten "$asset" > "$work/ten.yaml"

# median_ms CMD...: median wall time of $RUNS runs, in milliseconds.
median_ms() {
  local times=()
  for _ in $(seq "$RUNS"); do
    local t0 t1
    t0=$(date +%s%N); "$@" >/dev/null 2>&1; t1=$(date +%s%N)
    times+=($(( (t1 - t0) / 1000 )))
  done
  printf '%s\n' "${times[@]}" | sort -n | awk '{a[NR]=$1} END {printf "%.1f", a[int((NR+1)/2)]/1000}'
}
ratio() { awk -v a="$1" -v b="$2" 'BEGIN {printf "%.2f", a/b}'; }

echo "asset: $asset ($(stat -c %s "$asset") bytes), $RUNS runs each, medians"
copy=$(median_ms $bin copy "$asset" "$work/copy.glb")
one=$(median_ms $bin build "$work/one.yaml" -i "$asset" -o "$work/one.glb")
tenr=$(median_ms $bin build "$work/ten.yaml" -i "$asset" -o "$work/ten.glb")
ten1=$(RAYON_NUM_THREADS=1 median_ms env RAYON_NUM_THREADS=1 $bin build "$work/ten.yaml" -i "$asset" -o "$work/ten1.glb")
echo "copy                      ${copy} ms"
echo "build, one region         ${one} ms   ÷ copy = $(ratio "$one" "$copy")   (goal ≤ 2)"
echo "build, 10 targets         ${tenr} ms   ÷ copy = $(ratio "$tenr" "$copy")   (goal ≤ 4)"
echo "10 targets, 2 ÷ 1 thread  $(ratio "$tenr" "$ten1")   (${tenr} ms vs ${ten1} ms)"

./target/release/examples/make_samples --large "$work" >/dev/null
if [ -f "$work/head_400k.glb" ] && [ -f "$work/head_100k.glb" ]; then
  h1=$(median_ms $bin build "$work/one.yaml" -i "$work/head_100k.glb" -o "$work/h1.glb")
  h4=$(median_ms $bin build "$work/one.yaml" -i "$work/head_400k.glb" -o "$work/h4.glb")
  echo "one region, 400k ÷ 100k   $(ratio "$h4" "$h1")   (${h4} ms vs ${h1} ms; goal ≤ 4.5)"
fi

peak_kb=$(/usr/bin/time -f %M $bin build "$work/one.yaml" -i "$asset" -o "$work/mem.glb" 2>&1 >/dev/null | tail -1)
size=$(stat -c %s "$asset")
echo "peak memory ÷ file size   $(awk -v k="$peak_kb" -v s="$size" 'BEGIN {printf "%.2f", k*1024/s}')   (${peak_kb} KiB; goal ≤ 3)"
