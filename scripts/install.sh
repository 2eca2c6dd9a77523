#!/usr/bin/env bash
# Install inkgraph: the Debian packages for headless OpenGL (Mesa's EGL and llvmpipe)
# and Xvfb for the editor's tests, only when missing, then the Python package.
set -euo pipefail
cd "$(dirname "$0")/.."

need=()
if command -v dpkg >/dev/null 2>&1; then
  # libcairo2: the PDF writer (cairocffi) and the tests' SVG rasteriser (CairoSVG);
  # fonts-dejavu-core: the annotations' typeface (DejaVu Sans), the same on every machine
  for pkg in libegl1 libegl-mesa0 libgl1-mesa-dri libgles2 xvfb libcairo2 fonts-dejavu-core; do
    dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
  done
fi
if [ ${#need[@]} -gt 0 ]; then
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  echo "installing Debian packages: ${need[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}"
fi

python3 -m pip install -q ${INKGRAPH_PIP_EXTRA:-} .
