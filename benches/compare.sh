#!/usr/bin/env bash
# Prints, from one run, the ratios that matter for morphmix as a build step (issue 14):
#   copy ÷ cp                                   (goal ≤ 2.0)
#   build, one region ÷ copy                    (goal ≤ 1.3; then round by round: the
#                                                 median and quartiles of the rounds' own
#                                                 ratios, how much it moves on this host)
#   build, one region ÷ glTF-Transform copy     (goal ≤ 0.10; the pinned @gltf-transform
#                                                 4.5.1 packages, tools/gltf-transform-copy.mjs)
#   build, 10 targets ÷ one region
#   peak memory ÷ input file size, one region   (goal ≤ 2.5)
#   10 targets, 2 threads ÷ 1 thread
# Commands run alternately, one of each per round, so that they share whatever load the
# machine has; each figure is the median of $RUNS rounds (default 9). With LINEARITY=1 it
# also prints the one-region build on the 400k-triangle head ÷ the 100k head.
# Usage: benches/compare.sh [ASSET]   (default: the ICT head in $MORPHMIX_SHARED_ASSETS,
#        else ../shared/assets, else the 100k procedural head; MORPHMIX_BIN=PATH times
#        that binary instead of building this tree's)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
RUNS=${RUNS:-9}
# MORPHMIX_BIN measures another build of morphmix (an older one, say) instead.
if [ -n "${MORPHMIX_BIN:-}" ]; then
  bin=$(realpath "$MORPHMIX_BIN")
else
  cargo build --release --quiet
  bin=$PWD/target/release/morphmix
fi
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

gt=""
if command -v node >/dev/null && [ -d tools/node_modules/@gltf-transform/core ]; then
  gt="node tools/gltf-transform-copy.mjs"
else
  echo "note: glTF-Transform is not installed (npm ci --prefix tools); its ratio is skipped" >&2
fi

# ms CMD...: wall time of one run in milliseconds (output discarded; a failure stops).
ms() {
  local t0 t1
  t0=$(date +%s%N)
  "$@" >/dev/null 2>&1 || { echo "failed: $*" >&2; exit 1; }
  t1=$(date +%s%N)
  echo $(( (t1 - t0) / 1000 ))
}
median() { sort -n | awk '{a[NR]=$1} END {printf "%.1f", a[int((NR+1)/2)]/1000}'; }
# paired A B: A ÷ B round by round (the two ran back to back, so they share what load the
# machine had then): the median and the quartiles, the spread the ratio has on this host.
paired() {
  paste <(printf '%s\n' $1) <(printf '%s\n' $2) | awk '{print $1 / $2}' | sort -n |
    awk '{a[NR]=$1} END {printf "%.3f   (quartiles %.3f–%.3f)", a[int((NR+1)/2)], a[int((NR+3)/4)], a[int((3*NR+1)/4)]}'
}
ratio() { awk -v a="$1" -v b="$2" 'BEGIN {printf "%.3f", a/b}'; }

declare -A t
names="cp copy one ten ten1"
[ -n "$gt" ] && names="$names gt"
for _ in $(seq "$RUNS"); do
  t[cp]+="$(ms cp "$asset" "$work/cp.glb") "
  t[copy]+="$(ms "$bin" copy "$asset" "$work/copy.glb") "
  t[one]+="$(ms "$bin" build "$work/one.yaml" -i "$asset" -o "$work/one.glb") "
  t[ten]+="$(ms "$bin" build "$work/ten.yaml" -i "$asset" -o "$work/ten.glb") "
  t[ten1]+="$(ms env RAYON_NUM_THREADS=1 "$bin" build "$work/ten.yaml" -i "$asset" -o "$work/ten1.glb") "
  if [ -n "$gt" ]; then t[gt]+="$(ms $gt "$asset" "$work/gt.glb") "; fi
done
declare -A m
for n in $names; do m[$n]=$(printf '%s\n' ${t[$n]} | median); done
cmp -s "$work/ten.glb" "$work/ten1.glb" || { echo "2 threads and 1 thread wrote different bytes" >&2; exit 1; }

size=$(stat -c %s "$asset")
peaks=""
for _ in 1 2 3; do
  peaks+="$(/usr/bin/time -f %M "$bin" build "$work/one.yaml" -i "$asset" -o "$work/mem.glb" 2>&1 >/dev/null | tail -1) "
done
peak_kb=$(printf '%s\n' $peaks | sort -n | sed -n 2p)

echo "asset: $asset ($size bytes); medians of $RUNS alternating rounds on $(nproc) cores"
printf '  %-28s %8s ms\n' cp "${m[cp]}" "morphmix copy" "${m[copy]}" "build, one region" "${m[one]}" \
  "build, 10 targets" "${m[ten]}" "build, 10 targets, 1 thread" "${m[ten1]}"
[ -n "$gt" ] && printf '  %-28s %8s ms\n' "glTF-Transform 4.5.1 copy" "${m[gt]}"
echo "ratios:"
printf '  %-44s %7s   (goal ≤ 2.0)\n' "copy ÷ cp" "$(ratio "${m[copy]}" "${m[cp]}")"
printf '  %-44s %7s   (goal ≤ 1.3)\n' "build one region ÷ copy" "$(ratio "${m[one]}" "${m[copy]}")"
printf '  %-44s %7s\n' "  round by round" "$(paired "${t[one]}" "${t[copy]}")"
if [ -n "$gt" ]; then
  printf '  %-44s %7s   (goal ≤ 0.10)\n' "build one region ÷ glTF-Transform copy" "$(ratio "${m[one]}" "${m[gt]}")"
fi
printf '  %-44s %7s\n' "10 targets ÷ one region" "$(ratio "${m[ten]}" "${m[one]}")"
printf '  %-44s %7s   (goal ≤ 2.5; %s KiB)\n' "peak memory ÷ file size (one region)" \
  "$(awk -v k="$peak_kb" -v s="$size" 'BEGIN {printf "%.2f", k*1024/s}')" "$peak_kb"
printf '  %-44s %7s\n' "10 targets, 2 threads ÷ 1 thread" "$(ratio "${m[ten]}" "${m[ten1]}")"

if [ "${LINEARITY:-0}" = 1 ]; then
  cargo build --release --quiet --example make_samples
  ./target/release/examples/make_samples --large "$work" >/dev/null
  h1=""; h4=""
  for _ in $(seq "$RUNS"); do
    h1+="$(ms "$bin" build "$work/one.yaml" -i "$work/head_100k.glb" -o "$work/h1.glb") "
    h4+="$(ms "$bin" build "$work/one.yaml" -i "$work/head_400k.glb" -o "$work/h4.glb") "
  done
  a=$(printf '%s\n' $h4 | median); b=$(printf '%s\n' $h1 | median)
  printf '  %-44s %7s   (%s ms vs %s ms; goal ≤ 4.5)\n' "one region, 400k ÷ 100k head" "$(ratio "$a" "$b")" "$a" "$b"
fi
