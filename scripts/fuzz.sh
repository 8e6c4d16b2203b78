#!/usr/bin/env bash
# Fuzzes the file readers (fuzz/, docs/reliability.md "Fuzzing") with libFuzzer under ASan + UBSan.
#
#   scripts/fuzz.sh [TARGET|all] [SECONDS]   one target (or all, one after another) for SECONDS
#                                            each (default 60), or until EPC_FUZZ_RUNS executions
#                                            (default 1000000), whichever comes first
#   scripts/fuzz.sh --smoke [SECONDS]        CI: every target for SECONDS (default 3) on its seeds
#   scripts/fuzz.sh --list                   the target names
#
# Builds build-fuzz (clang) when needed, then makes the seed corpora: valid files from fuzz_seeds
# and epc-synth (of the normal build, $EPC_BUILD/apps/epc-synth, skipped with a note when it is
# not built) and links to the samples of shared/data. Prints executions, coverage (libFuzzer's
# cov: edges, ft: features) and findings per target; exit status 1 when any target found one.
# The corpus a run grows stays in build-fuzz/corpus/<target> (not in smoke mode); findings
# (crash-*, timeout-*, oom-*, leak-*) go to build-fuzz/findings/<target>/.
#
# Environment: EPC_FUZZ_BUILD (build-fuzz), EPC_BUILD (build), EPC_SHARED_DATA (../shared/data),
# EPC_FUZZ_RUNS (1000000), EPC_FUZZ_TIMEOUT (seconds one input may take, 10).
set -euo pipefail

cd "$(dirname "$0")/.."
ROOT=$PWD
FB=${EPC_FUZZ_BUILD:-build-fuzz}
NB=${EPC_BUILD:-build}
SHARED=${EPC_SHARED_DATA:-../shared/data}
RUNS=${EPC_FUZZ_RUNS:-1000000}
TIMEOUT=${EPC_FUZZ_TIMEOUT:-10}
TARGETS=(kitti_scalar_png kitti_flow_png obj_map_png png_image jpeg_image calib_cam_to_cam calib_velo_to_cam
         calib_object split_file velodyne_bin yaml_config safetensors model_json eval_pose)

smoke=0
case "${1:-}" in
  --list) printf '%s\n' "${TARGETS[@]}"; exit 0 ;;
  --smoke) smoke=1; shift; which=all; seconds=${1:-3} ;;
  -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
  *) which=${1:-all}; seconds=${2:-60} ;;
esac
if [ "$which" != all ] && ! printf '%s\n' "${TARGETS[@]}" | grep -qx "$which"; then
  echo "fuzz.sh: unknown target '$which' (scripts/fuzz.sh --list)" >&2
  exit 1
fi
[ -d "$SHARED" ] || { echo "fuzz.sh: $SHARED: no shared data folder (set EPC_SHARED_DATA)" >&2; exit 1; }
SHARED=$(cd "$SHARED" && pwd)

# ---- build ----
if [ ! -f "$FB/CMakeCache.txt" ]; then
  cmake -S . -B "$FB" -DEPC_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
fi
cmake --build "$FB" -j"${EPC_JOBS:-2}" >/dev/null

# ---- seeds (made anew every run, never stored in the repository) ----
SEEDS=$ROOT/$FB/seeds
rm -rf "$SEEDS"
"$FB/fuzz/fuzz_seeds" "$SEEDS" "$SHARED" "$ROOT"
SYNTH=$ROOT/$FB/synth
if [ ! -f "$SYNTH/train_files.txt" ]; then
  if [ -x "$NB/apps/epc-synth" ]; then
    rm -rf "$SYNTH"
    "$NB/apps/epc-synth" --out "$SYNTH" --width 64 --height 64 --sequences 1 --frames 4 --kitti2015-pairs 2 \
      --objects 1 --parked 1 --raw-motion-gt --threads 1 >/dev/null
  else
    echo "fuzz.sh: no $NB/apps/epc-synth (cmake --build $NB --target epc-synth): seeds without synthetic files"
  fi
fi
# link TARGET FILE...: up to three of the files (those that exist) into the target's seeds.
link() {
  local t=$1 n=0
  shift
  mkdir -p "$SEEDS/$t"
  for f in "$@"; do
    [ -f "$f" ] || continue
    ln -sf "$f" "$SEEDS/$t/$(echo "${f#"$ROOT"/}" | tr '/' '_')"
    n=$((n + 1))
    [ $n -lt 3 ] || break
  done
}
R=$SHARED/kitti_raw_tiny/2011_09_26
K=$SHARED/kitti2015_tiny/training
D=$R/2011_09_26_drive_0023_sync
S=$SYNTH/kitti2015/training
Y=$SYNTH/*/*_sync
link kitti_scalar_png "$K"/disp_occ_0/*.png
link kitti_scalar_png "$K"/disp_noc_1/*.png
link kitti_scalar_png "$D"/proj_depth/velodyne_raw/image_02/*.png
link kitti_scalar_png "$S"/disp_occ_0/*.png
link kitti_scalar_png $Y/proj_depth/groundtruth/image_02/*.png
link kitti_flow_png "$S"/flow_occ/*.png
link kitti_flow_png "$S"/flow_noc/*.png
link obj_map_png "$K"/obj_map/*.png
link obj_map_png "$S"/obj_map/*.png
link png_image "$K"/image_2/*.png
link png_image $Y/image_02/data/*.png
link calib_cam_to_cam "$R"/calib_cam_to_cam.txt "$SHARED"/kitti2015_tiny/calib_cam_to_cam_2011_09_26.txt
link calib_cam_to_cam "$SYNTH"/*/calib_cam_to_cam.txt
link calib_velo_to_cam "$R"/calib_velo_to_cam.txt "$R"/calib_imu_to_velo.txt
link calib_object "$SHARED"/kitti_velodyne_sample/calib/*.txt
link split_file "$SHARED"/kitti_raw_tiny/split_kitti_tiny.txt "$SYNTH"/train_files.txt
link velodyne_bin "$SHARED"/kitti_velodyne_sample/velodyne/*.bin
link eval_pose "$D"/image_02/poses.txt $Y/image_02/poses.txt
for t in jpeg_image yaml_config safetensors model_json; do link $t; done

# ---- run ----
[ "$which" = all ] && run=("${TARGETS[@]}") || run=("$which")
scratch=$(mktemp -d "${TMPDIR:-/tmp}/epc-fuzz.XXXXXX")
trap 'rm -rf "$scratch"' EXIT
printf '%-18s %10s %7s %8s %7s %9s\n' target executions cov ft corpus findings
failed=0
for t in "${run[@]}"; do
  if [ $smoke = 1 ]; then corpus=$scratch/corpus-$t; else corpus=$ROOT/$FB/corpus/$t; fi
  findings=$ROOT/$FB/findings/$t
  mkdir -p "$corpus" "$findings"
  before=$(find "$findings" -type f | wc -l)
  log=$ROOT/$FB/findings/$t.log
  # Inputs of images and scans are cut at 20 kB (the whole samples are ~100x slower to decode;
  # their headers and first chunks still seed the corpus).
  case $t in *_png|png_image|jpeg_image|velodyne_bin) max_len=(-max_len=20000) ;; *) max_len=() ;; esac
  status=0
  TMPDIR=$scratch "$FB/fuzz/fuzz_$t" -max_total_time="$seconds" -runs="$RUNS" -timeout="$TIMEOUT" "${max_len[@]}" \
    -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$findings/" "$corpus" "$SEEDS/$t" >"$log" 2>&1 || status=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  found=$(( $(find "$findings" -type f | wc -l) - before ))
  [ $status = 0 ] || [ $found -gt 0 ] || found=1  # a failure that left no input still counts
  printf '%-18s %10s %7s %8s %7s %9s\n' "$t" "${execs:-?}" "${cov:-?}" "${ft:-?}" "$(find "$corpus" -type f | wc -l)" "$found"
  if [ $found -gt 0 ]; then
    failed=1
    grep -m3 -E 'ERROR: |runtime error|error message|Test unit written' "$log" | sed 's/^/    /' || true
    echo "    log: $log"
  fi
done
exit $failed
