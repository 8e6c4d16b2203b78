#!/usr/bin/env bash
# The GPU check: on a machine with a Vulkan GPU, install what is missing, build, list the
# devices, run the test suite on the GPU with validation, benchmark the conv shapes, the
# flow ops, the three networks and the training steps at the small and paper sizes, and write
# one JSON with the device, the driver and every figure. Meant to finish in 8 minutes on a
# current GPU (each step has its own time limit, so a slow step cannot eat the others).
#
#   scripts/device_check.sh [--out DIR] [--device N] [--no-build] [--quick]
#     --out DIR    where the JSON and logs go (default runs/device_check)
#     --device N   the Vulkan device index (default: the first discrete, else integrated GPU)
#     --no-build   use the existing build/ as it is
#     --quick      a short subset of tests and benchmarks (to try the script on a CPU device)
# Environment: EPC_BUILD_DIR (default build), EPC_DEBS=DIR unpacks the .deb files in DIR
# (runtime libraries: the Vulkan loader, validation layers) on a machine without a package
# registry before anything else.
set -uo pipefail
cd "$(dirname "$0")/.."

OUT=runs/device_check
DEVICE=""
BUILD=1
QUICK=0
while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT=$2; shift 2 ;;
    --device) DEVICE=$2; shift 2 ;;
    --no-build) BUILD=0; shift ;;
    --quick) QUICK=1; shift ;;
    -h|--help) sed -n 2,15p "$0"; exit 0 ;;
    *) echo "device_check: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
BUILD_DIR=${EPC_BUILD_DIR:-build}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
LOG="$OUT/device_check.log"
: > "$LOG"
STEPS="$OUT/steps.tsv"
: > "$STEPS"
START=$(date +%s)

say() { echo "device_check: $*" | tee -a "$LOG"; }
# step NAME LIMIT_S CMD...: runs CMD under a time limit, logs it, records status and seconds.
step() {
  local name=$1 limit=$2; shift 2
  local t0 rc
  t0=$(date +%s)
  say "$name (limit ${limit}s): $*"
  timeout --kill-after=10 "$limit" "$@" >>"$LOG" 2>&1
  rc=$?
  printf '%s\t%s\t%s\n' "$name" "$rc" "$(( $(date +%s) - t0 ))" >> "$STEPS"
  [ $rc -eq 0 ] || say "$name: exit $rc (see $LOG)"
  return $rc
}

if [ -n "${EPC_DEBS:-}" ]; then
  for f in "$EPC_DEBS"/*.deb; do dpkg -x "$f" / && say "unpacked $(basename "$f")"; done
  ldconfig
fi

if [ $BUILD -eq 1 ]; then
  # Without a reachable package registry setup fails; the build then shows what is missing.
  step setup 300 bash scripts/setup.sh || say "setup could not install everything; building with what is here"
  GEN=()
  command -v ninja >/dev/null && GEN=(-G Ninja)
  [ -f "$BUILD_DIR/CMakeCache.txt" ] && GEN=()
  step configure 120 cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release "${GEN[@]}" || exit 1
  step build 420 cmake --build "$BUILD_DIR" -j "$(nproc)" || exit 1
fi
BENCH="$BUILD_DIR/apps/epc-bench"
[ -x "$BENCH" ] || { say "no $BENCH: build first"; exit 1; }

# The GPU's own index: the first discrete GPU, else the first integrated one.
"$BENCH" --list-devices > "$OUT/devices.txt" 2>&1
cat "$OUT/devices.txt" | tee -a "$LOG"
if [ -z "$DEVICE" ]; then
  DEVICE=$(sed -n 's/^  \[\([0-9]*\)\] .* discrete GPU .*/\1/p' "$OUT/devices.txt" | head -1)
  [ -n "$DEVICE" ] || DEVICE=$(sed -n 's/^  \[\([0-9]*\)\] .* integrated GPU .*/\1/p' "$OUT/devices.txt" | head -1)
  [ -n "$DEVICE" ] || { say "no Vulkan GPU among the devices above (--device N runs on another one)"; exit 1; }
fi
export EPC_DEVICE=$DEVICE
"$BENCH" --list-devices > "$OUT/chosen.txt" 2>&1
say "device $DEVICE"

# Tests on the GPU, validation on (the test executables turn it on). The discrete-memory
# reruns are for CPU devices; on a GPU the default policy is the real thing. A build dir that
# was configured in another folder (copied to this machine) has no usable CTest files: then
# every test executable runs directly, one process each, with gtest's JSON report.
SRC_OF_BUILD=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' "$BUILD_DIR/CMakeCache.txt" 2>/dev/null)
if [ "$SRC_OF_BUILD" = "$(pwd)" ]; then
  CTEST_ARGS=(--timeout 300 -j "$(nproc)" -LE discrete --output-junit "$OUT/tests.xml")
  [ $QUICK -eq 1 ] && CTEST_ARGS+=(-L fast)
  (cd "$BUILD_DIR" && step tests 300 ctest "${CTEST_ARGS[@]}")
  TESTS_RC=$?
  # The summary line: "97% tests passed, 3 tests failed out of 342".
  grep -E "tests passed|tests failed" "$LOG" | tail -1 > "$OUT/tests_summary.txt"
else
  say "build configured in '$SRC_OF_BUILD': running the test executables directly"
  mkdir -p "$OUT/gtest"
  TESTS_RC=0
  for t in "$BUILD_DIR"/tests/test_*; do
    [ -x "$t" ] && [ -f "$t" ] || continue
    name=$(basename "$t")
    filter='*'
    [ $QUICK -eq 1 ] && filter='*Variants*:*Memory*'
    EPC_VALIDATION=1 step "tests_$name" 240 "$t" --gtest_filter="$filter" --gtest_output="json:$OUT/gtest/$name.json" || TESTS_RC=1
  done
  python3 - "$OUT" > "$OUT/tests_summary.txt" <<'EOF2'
import glob, json, sys
tests = failures = 0
for f in glob.glob(sys.argv[1] + "/gtest/*.json"):
    j = json.load(open(f))
    tests += j.get("tests", 0)
    failures += j.get("failures", 0) + j.get("errors", 0)
print("%d%% tests passed, %d tests failed out of %d" % (100 * (tests - failures) // max(tests, 1), failures, tests))
EOF2
fi

# Benchmarks, one JSON each. The conv shapes under every kernel variant the device supports.
if [ $QUICK -eq 1 ]; then
  NETS='net/depth_fwd/small|train_step/depth_motion/small'
  CONV="conv2d_fwd/3x3_64-64/4x64x208"
else
  NETS='net/|train_step/depth_motion|train_step/.*/small'
  CONV='conv2d_|conv_transpose2d_'
fi
VARIANTS=$(sed -n 's/.*(supported: *\([a-z0-9 ]*\);.*/\1/p' "$OUT/chosen.txt")
for v in $VARIANTS; do
  EPC_KERNELS=$v step "bench_conv_$v" 150 "$BENCH" --benchmark_filter="$CONV|probe/fma" \
    --benchmark_repetitions=3 --json "$OUT/bench_conv_$v.json"
done
[ $QUICK -eq 1 ] || step bench_flow 90 "$BENCH" --benchmark_filter='corr_|flow_warp' --json "$OUT/bench_flow.json"
step bench_nets 300 "$BENCH" --benchmark_filter="$NETS" --json "$OUT/bench_nets.json"

# One JSON: device, driver, steps, tests, every benchmark row; then the acceptance figures.
python3 - "$OUT" "$(( $(date +%s) - START ))" <<'EOF'
import glob, json, os, re, sys
out, seconds = sys.argv[1], int(sys.argv[2])
result = {"seconds": seconds, "steps": [], "benchmarks": {}}
for line in open(os.path.join(out, "steps.tsv")):
    name, rc, s = line.rstrip("\n").split("\t")
    result["steps"].append({"name": name, "exit": int(rc), "seconds": int(s)})
for f in sorted(glob.glob(os.path.join(out, "bench_*.json"))):
    j = json.load(open(f))
    result["device"] = j.get("device", result.get("device"))
    result["benchmarks"][os.path.basename(f)[6:-5]] = j.get("benchmarks", [])
summary = open(os.path.join(out, "tests_summary.txt")).read().strip()
m = re.search(r"(\d+) tests failed out of (\d+)", summary)
result["tests"] = {"summary": summary}
if m:
    result["tests"].update(failed=int(m.group(1)), total=int(m.group(2)))
for f in sorted(glob.glob(os.path.join(out, "gtest", "*.json"))):
    for suite in json.load(open(f)).get("testsuites", []):
        for t in suite.get("testsuite", []):
            if t.get("failures"):
                result["tests"].setdefault("failed_names", []).append(suite["name"] + "." + t["name"])
try:
    import xml.etree.ElementTree as ET
    root = ET.parse(os.path.join(out, "tests.xml")).getroot()
    result["tests"]["failed_names"] = [c.get("name") for c in root.iter("testcase")
                                       if c.find("failure") is not None or c.get("status") == "fail"]
except Exception as e:  # no junit file: the summary line is what there is
    result["tests"]["junit"] = str(e)
json.dump(result, open(os.path.join(out, "device_check.json"), "w"), indent=2)

def rows(pattern):
    for key, bench in result["benchmarks"].items():
        for r in bench:
            if re.search(pattern, r["name"]):
                yield key, r
print("\n%-22s %-58s %12s %10s" % ("set", "benchmark", "ms", "GFLOP/s"))
for key, r in rows(r"conv2d_(fwd|bwd_data|bwd_weight)/3x3_64-64|probe/fma|net/|train_step/|corr_d4/|flow_warp/"):
    print("%-22s %-58s %12.3f %10.1f" % (key, r["name"][:58], r["median_ms"], r["gflops"]))
dev = result.get("device", {})
print("\ndevice: %s (%s, driver %s %s), kernels %s" % (dev.get("name"), dev.get("type"), dev.get("driver_name", "?"),
      dev.get("driver_info", ""), dev.get("kernel_variant")))
print("tests: %s" % summary)
fwd = [r["gflops"] for k, r in rows(r"^conv2d_fwd/3x3_64-64/4x128x416") if k == "conv_" + str(dev.get("kernel_variant"))]
step = [r["median_ms"] for k, r in rows(r"^train_step/depth_motion/paper")]
if fwd: print("conv2d 3x3 64->64 4x64x128x416 forward: %.2f TFLOP/s (target >= 10 on an H100-class GPU)" % (fwd[0] / 1e3))
if step: print("depth_motion training step 832x256 b4: %.0f ms (target <= 1000)" % step[0])
print("total %d s; everything in %s/device_check.json" % (seconds, out))
EOF
exit $TESTS_RC
