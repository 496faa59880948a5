#!/usr/bin/env bash
# Seeds fuzz/corpus/<target>/ from the repository's samples and the small shared assets.
#
#   bash fuzz/seed.sh [SHARED_ASSETS_DIR]    (default: ../shared/assets beside the repo)
#
# Idempotent: files are copied under content-derived names, so running it twice adds
# nothing. The corpus folders are git-ignored (/fuzz/corpus); libFuzzer adds to them.
set -euo pipefail

fuzz="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$fuzz/.." && pwd)"
shared="${1:-$repo/../shared/assets}"

mkdir -p "$fuzz/corpus/load_asset" "$fuzz/corpus/accessor" "$fuzz/corpus/recipe" "$fuzz/corpus/meshopt" \
  "$fuzz/corpus/http_head"

# Copies FILE into corpus/TARGET under its SHA-1 (libFuzzer's own naming).
add() {
  local target="$1" file="$2"
  cp "$file" "$fuzz/corpus/$target/$(sha1sum "$file" | cut -c1-40)"
}

# A .gltf whose buffers are files beside it, with each such URI replaced by a base64
# data URI, so the load_asset target (whose base folder is empty) sees the geometry.
inline_gltf() {
  local gltf="$1" out="$2" dir text name
  dir="$(dirname "$gltf")"
  text="$(cat "$gltf")"
  while IFS= read -r name; do
    [ -f "$dir/$name" ] || continue
    text="${text//\"$name\"/\"data:application/octet-stream;base64,$(base64 -w0 "$dir/$name")\"}"
  done < <(grep -o '"uri" *: *"[^"]*\.bin"' "$gltf" | sed 's/.*"\([^"]*\)"$/\1/' | sort -u)
  printf '%s' "$text" >"$out"
}

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

# --- load_asset: whole assets, GLB and JSON -----------------------------------------
# Small ones only: libFuzzer mutates every seed, and a 4 MB seed makes each run slow
# (head_100k.glb stays out; head_10k.glb and the VRM 1.0 head_vrm1.vrm, 420 KB each, are
# the largest).
for f in "$repo"/samples/*.glb "$repo"/samples/*.vrm; do
  [ "$(stat -c %s "$f")" -le 1000000 ] && add load_asset "$f"
done
if [ -d "$shared" ]; then
  for f in \
    "$shared/khr-animated-morph-cube/AnimatedMorphCube.glb" \
    "$shared/khr-morph-primitives-test/MorphPrimitivesTest.glb" \
    "$shared/khr-morph-stress-test/MorphStressTest.glb"; do
    [ -f "$f" ] && add load_asset "$f"
  done
  for f in \
    "$shared/khr-simple-morph/SimpleMorph.gltf" \
    "$shared/khr-animated-morph-cube/AnimatedMorphCube.gltf" \
    "$shared/khr-morph-primitives-test/MorphPrimitivesTest.gltf"; do
    [ -f "$f" ] || continue
    inline_gltf "$f" "$tmp/inlined.gltf"
    add load_asset "$tmp/inlined.gltf"
  done
else
  echo "seed.sh: $shared not found; seeding from samples/ only" >&2
fi
# A minimal triangle with a morph target, as JSON with a data URI (positions, target,
# u16 indices).
cat >"$tmp/triangle.gltf" <<'GLTF'
{"asset":{"version":"2.0"},"meshes":[{"extras":{"targetNames":["up"]},"primitives":[{"attributes":{"POSITION":0},"indices":2,"targets":[{"POSITION":1}]}]}],"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},{"bufferView":1,"componentType":5126,"count":3,"type":"VEC3"},{"bufferView":2,"componentType":5123,"count":3,"type":"SCALAR"}],"bufferViews":[{"buffer":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":36},{"buffer":0,"byteOffset":72,"byteLength":6}],"buffers":[{"byteLength":78,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAAAAAAAAIA/AAAAAAAAAAAAAIA/AAAAAAAAAAAAAAAAAAABAAIA"}]}
GLTF
add load_asset "$tmp/triangle.gltf"

# --- accessor: structured input (arbitrary); any bytes will do as a start ------------
# Short slices of real assets give libFuzzer plausible numbers and floats to work with.
for f in "$fuzz"/corpus/load_asset/*; do
  head -c 512 "$f" >"$tmp/slice"
  add accessor "$tmp/slice"
done
printf '\x01\x02\x03\x04\x05\x06\x07\x08\x09\x0a\x0b\x0c\x0d\x0e\x0f\x10' >"$tmp/counting"
add accessor "$tmp/counting"

# --- meshopt: structured input (arbitrary) for the EXT_meshopt_compression decoder ----
# The same slices: their first bytes pick the mode, filter, count and stride; the
# target also encodes sound streams itself, so no compressed file is needed here.
for f in "$fuzz"/corpus/accessor/*; do
  add meshopt "$f"
done

# --- recipe: the sample and interop recipes, and JSON versions of a few ---------------
for f in "$repo"/samples/*.yaml "$repo"/tests/interop/recipes/*.yaml; do
  [ -f "$f" ] && add recipe "$f"
done
cat >"$tmp/scream.json" <<'JSON'
{"version":1,"mesh":"Head","defaults":{"falloff":{"rings":"paper","scale":0.25,"curve":"sine","refine":"hausdorff"}},"regions":{"mouth":{"sphere":{"center":[0.0,-0.04,0.085],"radius":0.035}}},"targets":[{"name":"scream","base":"yawn","regions":[{"region":"mouth","target":"disgust"}]}],"masks":[{"of":"scream","attribute":"float"}]}
JSON
add recipe "$tmp/scream.json"

# --- http_head: what a client sends on one connection, after one byte that picks the
# size of each read -----------------------------------------------------------------
# The page's requests (kept alive, pipelined), a refused method with a body, and heads
# the server refuses: another Host, a Host port that is not a number, two lengths.
n=0
for request in \
  'GET / HTTP/1.1\r\nHost: 127.0.0.1:8080\r\nConnection: keep-alive\r\n\r\nGET /state.json HTTP/1.1\r\nHost: 127.0.0.1:8080\r\n\r\n' \
  'GET /asset.glb?build=3 HTTP/1.1\r\nHost: localhost:8080\r\nAccept: */*\r\nConnection: close\r\n\r\n' \
  'GET /files/masks/face.png HTTP/1.0\r\nConnection: keep-alive\r\n\r\nGET /../etc/passwd HTTP/1.1\r\n\r\n' \
  'POST / HTTP/1.1\r\nHost: localhost\r\nContent-Length: 5\r\n\r\nhello' \
  'GET / HTTP/1.1\r\nHost: evil.example\r\n\r\n' \
  'GET / HTTP/1.1\r\nHost: localhost:http\r\n\r\n' \
  'GET / HTTP/1.1\r\nContent-Length: 0\r\nContent-Length: 0\r\nTransfer-Encoding: chunked\r\n\r\n'; do
  n=$((n + 1))
  printf '%b%b' "\\x$(printf '%02x' $((n * 37 % 256)))" "$request" >"$tmp/request"
  add http_head "$tmp/request"
done

for t in load_asset accessor recipe meshopt http_head; do
  echo "corpus/$t: $(find "$fuzz/corpus/$t" -type f | wc -l) files"
done
