#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs what fhdenoise builds, runs and tests with, from Debian 12's packages only.
# Safe to run twice; run as root or with sudo available.
set -euo pipefail
pkgs=(cmake g++ make pkg-config
      pocl-opencl-icd ocl-icd-opencl-dev opencl-headers clinfo
      libopenimageio-dev openimageio-tools libopenexr-dev libimath-dev
      libcli11-dev catch2
      python3 python3-dev python3-numpy python3-skimage python3-openimageio python3-venv
      pybind11-dev)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#pkgs[@]} packages already installed"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO=sudo
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: installed ${missing[*]}"
