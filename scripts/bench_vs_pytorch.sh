#!/usr/bin/env bash
# Side-by-side benchmark of EPC-VK and PyTorch (CPU) on this machine, in one go: epc-bench (the
# FMA probe, the 3x3 conv2d cases, the three networks), then bench/bench_torch.py (the PyTorch
# twins of the networks, bench/twin_nets.py, and PyTorch's conv2d on the same shapes), joined
# by bench/compare.py into markdown tables (printed, and written next to the JSON as .md).
# PyTorch is needed by this script only, never by the build or the tests.
#
#   scripts/bench_vs_pytorch.sh [--quick] [--skip-build] [--out FILE] [--torch-blas openblas|system]
#     --quick        small networks (width 0.25, 384x128) and the conv cases only
#     --skip-build   use the existing build (EPC_BUILD_DIR, default build)
#     --out FILE     combined JSON (default: $EPC_BUILD_DIR/bench_vs_pytorch.json); the parts'
#                    JSON and the unpacked OpenBLAS go into bench_vs_pytorch/ beside it
#     --torch-blas   BLAS for PyTorch: Debian's torch calls whatever libblas.so.3 resolves to,
#                    the netlib reference BLAS unless an optimised one is installed, and
#                    PyTorch 1.13 runs its CPU transposed convs through gemm. openblas (default):
#                    unless the system BLAS already is OpenBLAS, unpack Debian's
#                    libopenblas0-openmp (apt-get download, no install) into bench_vs_pytorch/ and put
#                    it on LD_LIBRARY_PATH of the PyTorch run only; system: leave it as it is.
set -euo pipefail
CALLER_DIR=$(pwd)
cd "$(dirname "$0")/.."

BUILD_DIR=${EPC_BUILD_DIR:-build}
QUICK=0
SKIP_BUILD=0
OUT=""
TORCH_BLAS=openblas
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) QUICK=1 ;;
    --skip-build) SKIP_BUILD=1 ;;
    --out) OUT=${2:?--out needs a file}; shift ;;
    --out=*) OUT=${1#--out=} ;;
    --torch-blas) TORCH_BLAS=${2:?--torch-blas needs openblas or system}; shift ;;
    --torch-blas=*) TORCH_BLAS=${1#--torch-blas=} ;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0 ;;
    *) echo "bench_vs_pytorch: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
case "$TORCH_BLAS" in openblas|system) ;; *) echo "bench_vs_pytorch: --torch-blas takes openblas or system" >&2; exit 2 ;; esac
if [ -z "$OUT" ]; then
  OUT="$BUILD_DIR/bench_vs_pytorch.json"
elif [[ "$OUT" != /* ]]; then
  OUT="$CALLER_DIR/$OUT"  # relative to where the script was called from
fi
# Debian's torch is installed for the system Python, not for another python3 on PATH.
PY=/usr/bin/python3

# --- PyTorch (Debian packages), installed only where missing.
PACKAGES=(python3-torch python3-numpy)
missing=()
for p in "${PACKAGES[@]}"; do
  if [ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null)" != "install ok installed" ]; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "bench_vs_pytorch: need root (or sudo) to install: ${missing[*]}" >&2; exit 1; }
    SUDO=sudo
  fi
  echo "bench_vs_pytorch: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
"$PY" -c 'import torch' || { echo "bench_vs_pytorch: $PY cannot import torch" >&2; exit 1; }

# --- EPC-VK
if [ "$SKIP_BUILD" -eq 0 ]; then
  EPC_BUILD_DIR="$BUILD_DIR" scripts/build.sh
fi
EPC_BENCH="$BUILD_DIR/apps/epc-bench"
[ -x "$EPC_BENCH" ] || { echo "bench_vs_pytorch: $EPC_BENCH not found (build first, or drop --skip-build)" >&2; exit 1; }
# The parts' JSON (epc.json, torch.json) and the unpacked OpenBLAS go next to the combined JSON.
WORK="$(dirname "$OUT")/bench_vs_pytorch"
mkdir -p "$WORK"

# --- BLAS for PyTorch
TORCH_ENV=()
if [ "$TORCH_BLAS" = openblas ]; then
  system_blas=$(readlink -f /usr/lib/x86_64-linux-gnu/libblas.so.3 2>/dev/null || true)
  if [[ "$system_blas" == *openblas* ]]; then
    echo "bench_vs_pytorch: the system BLAS is OpenBLAS ($system_blas)"
  else
    ob_dir="$WORK/openblas/usr/lib/x86_64-linux-gnu/openblas-openmp"
    if [ ! -e "$ob_dir/libblas.so.3" ]; then
      echo "bench_vs_pytorch: unpacking libopenblas0-openmp into $WORK/openblas (not installed system-wide)"
      rm -rf "$WORK/openblas" "$WORK"/libopenblas0-openmp_*.deb
      if (cd "$WORK" && apt-get download -q libopenblas0-openmp >/dev/null 2>&1) &&
         dpkg-deb -x "$WORK"/libopenblas0-openmp_*.deb "$WORK/openblas"; then
        :
      else
        echo "bench_vs_pytorch: could not fetch libopenblas0-openmp; PyTorch runs with the system BLAS ($system_blas)" >&2
      fi
    fi
    if [ -e "$ob_dir/libblas.so.3" ]; then
      TORCH_ENV=("LD_LIBRARY_PATH=$(cd "$ob_dir" && pwd)${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}")
    fi
  fi
fi

# --- 1. EPC-VK
if [ "$QUICK" -eq 1 ]; then
  NET_FILTER='net/.*/small_384x128_b4'
else
  NET_FILTER='net/'
fi
FILTER="probe/fma_peak_registers|conv2d_(fwd|bwd_data|bwd_weight)/3x3_(64-64|32-32)/4x128x416|$NET_FILTER"
echo "bench_vs_pytorch: epc-bench --benchmark_filter='$FILTER'"
t0=$(date +%s)
"$EPC_BENCH" --benchmark_filter="$FILTER" --json "$WORK/epc.json"
t1=$(date +%s)
echo "bench_vs_pytorch: EPC-VK part took $((t1 - t0)) s"

# --- 2. PyTorch
TORCH_ARGS=(--epc-bench "$EPC_BENCH" --out "$WORK/torch.json")
[ "$QUICK" -eq 1 ] && TORCH_ARGS+=(--quick)
echo "bench_vs_pytorch: bench/bench_torch.py ${TORCH_ARGS[*]}"
env ${TORCH_ENV[@]+"${TORCH_ENV[@]}"} "$PY" bench/bench_torch.py "${TORCH_ARGS[@]}"
t2=$(date +%s)
echo "bench_vs_pytorch: PyTorch part took $((t2 - t1)) s"

# --- 3. tables
echo
status=0
"$PY" bench/compare.py --epc "$WORK/epc.json" --torch "$WORK/torch.json" --out "$OUT" | tee "${OUT%.json}.md" ||
  status=$?
echo
echo "bench_vs_pytorch: combined JSON in $OUT, tables in ${OUT%.json}.md"
exit "$status"
