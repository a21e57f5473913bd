#!/usr/bin/env bash
# Runs every libFuzzer target in BUILD/bin (ply, pcd, las, xyz, conf, obj, scene, and speclink
# view's solve requests), FUZZ_JOBS at once (default: the cores), seeded with the broken-file
# corpus, small real samples and the example scenes: for SECONDS each (random exploration), or,
# when FUZZ_RUNS is set, for that many inputs (the scene target a quarter of them) with the
# fixed seed FUZZ_SEED (default 1), which repeats exactly: CI uses that, so that it is not failed
# at random by an input a longer exploration should find first.
# Corpora and crash artifacts stay under BUILD/.
set -euo pipefail
build=${1:-build-fuzz}
seconds=${2:-60}
root=$(cd "$(dirname "$0")/.." && pwd)
shopt -s nullglob
fuzzers=("$build"/bin/*_fuzz)
if [ ${#fuzzers[@]} -eq 0 ]; then
  echo "run_fuzzers: no fuzz targets in $build/bin" >&2
  exit 1
fi
# Two (FUZZ_JOBS, default: the cores) run at once; each is deterministic on its own.
jobs_max=${FUZZ_JOBS:-$(nproc)}
failed=0
# Runs one target over its corpus; its log is BUILD/NAME.log.
run_one() {
  local fuzzer=$1 name=$2 corpus=$3 artifacts=$4
  shift 4
  # PCL's Poisson (fill_holes in scenes) leaks tables of its own: tests/lsan.supp.
  if ! LSAN_OPTIONS=suppressions="$root/tests/lsan.supp" \
    "$fuzzer" "$@" -max_len=65536 -rss_limit_mb=2048 -timeout=10 \
    -artifact_prefix="$artifacts" -print_final_stats=1 "$corpus" 2>"$build/$name.log"; then
    tail -n 60 "$build/$name.log" >&2
    echo "run_fuzzers: $name FAILED (artifacts in $artifacts)" >&2
    return 1
  fi
  echo "run_fuzzers: $name done: $(grep -hE "stat::number_of_executed_units|stat::peak_rss_mb" \
    "$build/$name.log" | tr -s ' ' | tr '\n' ' ')"
}
for fuzzer in "${fuzzers[@]}"; do
  name=$(basename "$fuzzer")
  kind=${name%_fuzz}
  corpus="$build/corpus/$name"
  artifacts="$build/artifacts/$name/"
  mkdir -p "$corpus" "$artifacts"
  cp -n "$root"/tests/data/bad/*."$kind" "$corpus"/ 2>/dev/null || true
  case "$kind" in
    ply) cp -n "$root"/data/stanford-bunny/reconstruction/bun_zipper_res4.ply "$corpus"/ ;;
    pcd) cp -n "$root"/data/pcl/bun0.pcd "$root"/data/pcl/bunny.pcd "$corpus"/ ;;
    las) cp -n "$root"/tests/data/bad/las_laz_extension.laz "$corpus"/valid.las ;;  # valid LAS
    xyz)  # the first byte of an input picks the reader's options (tests/fuzz/xyz_fuzz.cpp)
      for f in "$root"/tests/data/bad/*.xyz "$root"/tests/data/bad/*.pts; do
        { printf '\0'; cat "$f"; } >"$corpus/$(basename "$f")"
      done
      printf '\0%s\n' '2' '1.5 2.5 3.5 -1024 10 20 30' '4 5 6 2047 255 0 1' '1' \
        '7 8 9 0 1 2 3' >"$corpus"/blocks.pts
      printf '\0%s\n' 'x,y,z,nx,ny,nz,r,g,b' '0,0,0,0,0,1,255,0,0' '1,0,0,0.6,0.8,0,0,9,1' \
        >"$corpus"/header.csv
      printf '\0%s\n' '0.1 0.2 0.3 255 128 0' '0.4 0.5 0.6 12 0 7' >"$corpus"/rgb.xyz ;;
    conf)
      cp -n "$root"/data/stanford-bunny/scans/bun.conf "$corpus"/
      printf '%s\n' 'camera 0.0089 0.1051 0.7874 -0.00158218 0.0148519 -0.00342245 0.999883' \
        'mesh dragonStandRight_cybcyl 0 0 0 0 0 0 1' 'bmesh dragonStandRight_0.ply 0 0 0 0 0 0 1' \
        >"$corpus"/dragon.conf ;;
    obj)  # a valid cube using every corner form, negative indices and a quad
      printf '%s\n' 'o cube' 'v 0 0 0' 'v 1 0 0' 'v 1 1 0' 'v 0 1 0' 'v 0 0 1' 'v 1 0 1' \
        'v 1 1 1' 'v 0 1 1' 'vn 0 0 -1' 'vn 0 0 1' 'vn 1 0 0' 'vt 0 0' 'vt 1 0' 'vt 1 1' \
        'f 1//1 4//1 3//1 2//1' 'f 5/1/2 6/2/2 7/3/2' 'f -4/-3/-2 -2/-1/-2 -1/-1/-2' 'g side' \
        's 1' 'f 2/1 3/2 7/3' 'f 2 7 6' >"$corpus"/cube.obj ;;
    scene)
      # The example scenes; their "file" keys name the small stand-ins scene_fuzz stages in its
      # own folder (a path with a '/' is skipped by the fuzzer, so the bunny's becomes bun.conf,
      # whose stand-in scan has no sensor: also oriented outward).
      cp -n "$root"/data/scenes/*.json "$corpus"/
      sed 's|"[^"]*/bun\.conf"|"bun.conf"|' "$root"/data/scenes/bunny-mirror.json \
        >"$corpus"/bunny-mirror-local.json
      sed 's|"sensor"|"outward"|' "$corpus"/bunny-mirror-local.json \
        >"$corpus"/bunny-mirror-outward.json
      ;;
    solve_request)  # speclink view's POST /api/solve bodies (docs/view.md)
      printf '%s' '{}' >"$corpus"/empty.json
      printf '%s' '{"from": [0.2, 0.1, 0], "to": [0.3, 0.2, 5], "bounces": 2, "seeds": 64,' \
        ' "seed": 1, "solver": "gd", "tolerance": 1e-7, "fresnel": true, "iterates": false}' \
        >"$corpus"/full.json ;;
  esac
  if [ -n "${FUZZ_RUNS:-}" ]; then
    runs=$FUZZ_RUNS
    # A scene input builds what it describes (normals, splats, a world): from a fresh corpus
    # its first 65k inputs take about 30 s, the next 135k about 220 s (its corpus grows costlier
    # inputs) for 2 % more coverage. It gets a quarter of the inputs.
    [ "$kind" = scene ] && runs=$((FUZZ_RUNS / 4))
    budget=(-runs="$runs" -seed="${FUZZ_SEED:-1}")
    echo "run_fuzzers: $name for $runs inputs, seed ${FUZZ_SEED:-1}"
  else
    budget=(-max_total_time="$seconds")
    echo "run_fuzzers: $name for ${seconds}s"
  fi
  run_one "$fuzzer" "$name" "$corpus" "$artifacts" "${budget[@]}" &
  while [ "$(jobs -rp | wc -l)" -ge "$jobs_max" ]; do wait -n || failed=1; done
done
while [ "$(jobs -rp | wc -l)" -gt 0 ]; do wait -n || failed=1; done
if [ "$failed" -ne 0 ]; then
  echo "run_fuzzers: a target failed (above)" >&2
  exit 1
fi
echo "run_fuzzers: all targets ran clean"
