#!/usr/bin/env bash
# Installs everything bulgekit needs on Debian 12: the packages of the build and
# the tests, and the npm packages (three.js, the glTF validator, playwright-core)
# into this repository's node_modules. Safe to run again: it installs only what
# is missing, so every Makefile target calls it.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake pkg-config git ccache
  libtinygltf-dev libeigen3-dev libcli11-dev libfmt-dev nlohmann-json3-dev
  libcpp-httplib-dev libcairo2-dev fonts-dejavu-core
  libgtest-dev libgmock-dev libbenchmark-dev librapidcheck-dev
  clang libclang-rt-14-dev clang-format
  assimp-testmodels assimp-utils libassimp-dev
  chromium
  nodejs npm
  util-linux tmux
  python3-dev pybind11-dev python3-pybind11 python3-numpy python3-pytest
  strace
  blender xvfb xauth
  slurm-wlm munge
)

missing=()
for package in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$package")
  fi
done
# A machine may ship its own node and npm; do not fight them with Debian's.
if command -v node >/dev/null && command -v npm >/dev/null; then
  filtered=()
  for package in "${missing[@]}"; do
    [[ "$package" == nodejs || "$package" == npm ]] || filtered+=("$package")
  done
  missing=("${filtered[@]+"${filtered[@]}"}")
fi

if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# npm packages, pinned by package-lock.json, installed into ./node_modules.
if [ ! -d node_modules ] || [ package-lock.json -nt node_modules/.package-lock.json ]; then
  echo "setup: installing npm packages"
  npm ci --no-audit --no-fund --loglevel=error
fi
