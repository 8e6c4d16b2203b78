#!/usr/bin/env bash
# Installs, with apt-get, the Debian 12 packages EPC-VK needs that are not installed yet.
# Idempotent: with everything present it changes nothing and needs no network.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers glslang-tools
  libgtest-dev libbenchmark-dev nlohmann-json3-dev
  libpng-dev libjpeg-dev libopencv-videoio-dev libcli11-dev libyaml-cpp-dev libeigen3-dev
  libopenmpi-dev openmpi-bin
  clang libclang-rt-14-dev  # scripts/fuzz.sh (libFuzzer, ASan, UBSan runtimes)
)

missing=()
for p in "${PACKAGES[@]}"; do
  if [ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null)" != "install ok installed" ]; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "setup: need root (or sudo) to install: ${missing[*]}" >&2; exit 1; }
  SUDO=sudo
fi
echo "setup: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
