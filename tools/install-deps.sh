#!/usr/bin/env bash
# Installs headtrack's Debian 12 build and test dependencies. Idempotent, and fast when
# everything is already present (checks dpkg before touching apt).
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libopencv-dev libceres-dev libyaml-cpp-dev libspdlog-dev libcli11-dev
  libtinygltf-dev nlohmann-json3-dev libreaderwriterqueue-dev libboost-dev libsystemd-dev
  libgtest-dev libgmock-dev libaravis-dev libgpiod-dev libnanoflann-dev libopenigtlink-dev
)

# --fuzz: also the clang toolchain for the libFuzzer targets (tests/fuzz/run.sh).
if [ "${1:-}" = "--fuzz" ]; then packages+=(clang libclang-rt-14-dev); fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "headtrack: installing ${#missing[@]} missing package(s): ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
