#!/usr/bin/env bash
# Fuzzes the shape-model loader (ShapeModel::fromBytes) with libFuzzer + ASan + UBSan, outside the
# CMake build (Debian's clang: `apt-get install -y clang`; libFuzzer ships in libclang-rt-14-dev).
#
#   tests/fuzz/run_fuzz.sh [--seeds] [--update] [SECONDS]
#
#   SECONDS   how long to fuzz (default 600), one worker; 0 only builds (and minimises)
#   --seeds   first rebuild the seed models in tests/fuzz/seeds (after a format change)
#   --update  afterwards replace tests/fuzz/corpus with the minimised corpus (≤ 200 files, ≤ 2 MB)
#
# Work files go to $BODYFIT_FUZZ_WORK (default /tmp/bodyfit-fuzz): objects, the growing corpus,
# crash artifacts (crash-*, leak-*, timeout-*) and fuzz.log. Exit status 1 if a crash was found.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
work="${BODYFIT_FUZZ_WORK:-/tmp/bodyfit-fuzz}"
seeds=0 update=0 seconds=600
for arg in "$@"; do
  case "$arg" in
    --seeds) seeds=1 ;;
    --update) update=1 ;;
    [0-9]*) seconds="$arg" ;;
    *) echo "usage: $0 [--seeds] [--update] [SECONDS]" >&2; exit 2 ;;
  esac
done
command -v clang++ >/dev/null || { echo "clang++ not found: apt-get install -y clang" >&2; exit 2; }
mkdir -p "$work/obj" "$work/corpus" "$work/artifacts"

includes=(-I"$repo/core/include" -I"$repo/core/offline/include" -I"$repo/core/src" -I"$repo/tests"
          -isystem /usr/include/eigen3)
# The loader and what it calls: everything fromBytes / toBytes / reconstruct reach.
loader=(status.cpp geometry/mesh.cpp geometry/mesh_codec.cpp measure/measurement_set.cpp
        model/shape_model.cpp model/model_file.cpp model/basis_predictor.cpp rig/rig.cpp
        model/vertex_codec_meshopt.cpp)
fuzzflags=(-std=c++17 -O1 -g -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address,undefined
           -fno-sanitize-recover=undefined -DFUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION)

compile() {  # compile OUT SRC FLAGS... (only when the source is newer)
  local out="$1" src="$2"; shift 2
  if [[ ! -f "$out" || "$src" -nt "$out" ]]; then
    clang++ "$@" "${includes[@]}" -c "$src" -o "$out"
  fi
}

if (( seeds )); then
  echo "building the seed generator"
  objs=()
  # Training and what it calls (not the body basis: the seeds are prisms, not bodies).
  for src in "$repo"/core/src/status.cpp "$repo"/core/src/{geometry,measure,model,rig}/*.cpp \
             "$repo/core/offline/src/train.cpp" "$repo/tests/core/test_meshes.cpp"; do
    out="$work/obj/seed_$(echo "${src#$repo/}" | tr / _).o"
    compile "$out" "$src" -std=c++17 -O2
    objs+=("$out")
  done
  clang++ -std=c++17 -O2 "${includes[@]}" -DBODYFIT_FUZZ_SEED_MAIN "$here/model_fuzz.cpp" \
    "${objs[@]}" -lmeshoptimizer -o "$work/make_seeds"
  mkdir -p "$here/seeds"
  "$work/make_seeds" "$here/seeds"
fi

echo "building the fuzz target"
objs=()
for src in "${loader[@]}"; do
  out="$work/obj/fuzz_$(echo "$src" | tr / _).o"
  compile "$out" "$repo/core/src/$src" "${fuzzflags[@]}"
  objs+=("$out")
done
clang++ "${fuzzflags[@]/fuzzer-no-link/fuzzer}" "${includes[@]}" "$here/model_fuzz.cpp" "${objs[@]}" \
  -lmeshoptimizer -o "$work/model_fuzz"
# The same target with coverage of bodyfit's own functions only, for minimising the corpus we keep:
# with nlohmann::json's parser internals counted as well, covering them all takes several hundred
# inputs, and the regression corpus is there to keep every branch of *our* loader exercised.
printf 'src:*\nfun:_ZN7bodyfit*\nfun:_ZNK7bodyfit*\n' >"$work/own_coverage.txt"
ownflags=(-std=c++17 -O1 -g -fsanitize=fuzzer-no-link
          -fsanitize-coverage-allowlist="$work/own_coverage.txt"
          -DFUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION)
ownobjs=()
for src in "${loader[@]}"; do
  out="$work/obj/own_$(echo "$src" | tr / _).o"
  compile "$out" "$repo/core/src/$src" "${ownflags[@]}"
  ownobjs+=("$out")
done
clang++ "${ownflags[@]/fuzzer-no-link/fuzzer}" "${includes[@]}" "$here/model_fuzz.cpp" \
  "${ownobjs[@]}" -lmeshoptimizer -o "$work/model_fuzz_own"

# Tokens of the header, so mutations produce the field names and dtypes the parser looks for.
cat > "$work/model.dict" <<'EOF'
"BFMODEL\x00"
"\"format\""
"\"bodyfit shape model\""
"\"units\""
"\"mm\""
"\"template\""
"\"vertices\""
"\"triangles\""
"\"components\""
"\"training_bodies\""
"\"density_kg_m3\""
"\"explained_variance\""
"\"packing\""
"\"mean_step_mm\""
"\"basis_step_mm_per_sd\""
"\"vertex_order\""
"\"depth-first\""
"\"basis_prediction\""
"\"parallelogram-and-neighbour-mean\""
"\"rig\""
"\"version\""
"\"bones\""
"\"parents\""
"\"taps\""
"\"u8\""
"\"rig_tap_vertices\""
"\"rig_tap_weights\""
"\"rig_skin_joints\""
"\"rig_skin_weights\""
"\"encoding\""
"\"codec\""
"\"meshopt-vertex-0\""
"\"meshopt-index-1\""
"\"faces_rotation\""
"\"stride\""
"\"chunks\""
"\"fnv1a32\""
"\"i32\""
"\"measurement_names\""
"\"definitions\""
"\"regression\""
"\"ridge_lambda\""
"\"test_split\""
"\"indices\""
"\"ids\""
"\"provenance\""
"\"arrays\""
"\"name\""
"\"dtype\""
"\"shape\""
"\"offset\""
"\"bytes\""
"\"f32\""
"\"f64\""
"\"u32\""
"\"i16\""
"\"faces\""
"\"mean\""
"\"basis\""
"\"basis_scale\""
"\"variances\""
"\"joint_mean\""
"\"joint_covariance\""
"\"vertex_count\""
"\"landmarks\""
"\"measurements\""
"\"weights\""
"\"kind\""
"\"girth\""
"\"geodesic\""
"\"volume\""
"\"path\""
"\"arm_vertices\""
"\"plane\""
"\"normal\""
"\"axis\""
"\"through\""
"\"keep\""
"-1"
"1e400"
"NaN"
"\xff\xff\xff\x7f"
"\x00\x00\xc0\x7f"
EOF

cp -n "$here"/seeds/* "$work/corpus/" 2>/dev/null || true
cp -n "$here"/corpus/* "$work/corpus/" 2>/dev/null || true
status=0
if (( seconds > 0 )); then
  echo "fuzzing for ${seconds}s (log: $work/fuzz.log)"
  "$work/model_fuzz" "$work/corpus" -max_total_time="$seconds" -dict="$work/model.dict" \
    -max_len=8192 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$work/artifacts/" >"$work/fuzz.log" 2>&1 || status=$?
  grep -E "^#[0-9]+ *DONE|stat::|SUMMARY|ERROR" "$work/fuzz.log" || true
fi
crashes=$(find "$work/artifacts" -type f | wc -l)
echo "artifacts (crashes, leaks, timeouts): $crashes in $work/artifacts"

if (( update )); then
  # Greedy set cover over edges of bodyfit's code (no hit counters, no value profile): a small set
  # that keeps every branch of the loader the fuzzer reached.
  rm -rf "$work/min" && mkdir -p "$work/min"
  "$work/model_fuzz_own" -set_cover_merge=1 -use_counters=0 -use_value_profile=0 "$work/min" \
    "$work/corpus" >"$work/merge.log" 2>&1
  grep "MERGE-OUTER: .* new files" "$work/merge.log" || true
  files=$(find "$work/min" -type f | wc -l)
  bytes=$(du -cb "$work/min"/* | tail -1 | cut -f1)
  echo "minimised corpus: $files files, $bytes bytes"
  if (( files > 200 || bytes > 2000000 )); then
    echo "minimised corpus too large for the repo (limit 200 files, 2 MB): not updated" >&2
    exit 1
  fi
  rm -rf "$here/corpus" && mkdir -p "$here/corpus" && cp "$work/min"/* "$here/corpus/"
fi
(( status == 0 && crashes == 0 )) || exit 1
