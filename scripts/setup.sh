#!/usr/bin/env bash
# Installs the Debian packages dub4 needs to build and test. Idempotent: does
# nothing when every package is already installed.
#   scripts/setup.sh               the build's and the test suite's packages (below)
#   scripts/setup.sh PACKAGE...    those packages instead (scripts/cross-aarch64.sh: the cross
#                                  compiler, QEMU and the :arm64 libraries)
set -euo pipefail

PACKAGES=(
  build-essential
  cmake
  pkg-config
  libeigen3-dev
  libopencv-core-dev
  libsqlite3-dev
  libgtest-dev
  libpng-dev
  libjpeg-dev  # host tools only: dub4-place reads JPEG image folders
  chromium  # only for test_eval_report: renders the HTML evaluation report headless
  nodejs    # only for the CAN tests: npm's candied decodes our candump logs with our DBC
  clang               # scripts/sanitize.sh (CI): the fuzz targets and the ASan/UBSan and TSan builds
  libclang-rt-14-dev  # clang's libFuzzer and sanitizer runtimes
  munge slurmctld slurmd slurm-client  # only for the fleet test: a single-node Slurm (scripts/slurm-local.sh)
)
check_npm=1
if [[ $# -gt 0 ]]; then
  PACKAGES=("$@")
  check_npm=0
fi

is_installed() {
  # One status line per installed architecture: with arm64 multiarch (scripts/cross-aarch64.sh)
  # libfoo-dev may be installed as both libfoo-dev:amd64 and libfoo-dev:arm64.
  local status
  status="$(dpkg-query -W -f='${Status}\n' "$1" 2>/dev/null || true)"
  grep -qx "install ok installed" <<<"$status"
}

missing_packages() {
  local p
  for p in "${PACKAGES[@]}"; do
    is_installed "$p" || echo "$p"
  done
  # Debian's nodejs ships without npm; some nodejs builds include it. Ask for the package only if absent.
  [[ $check_npm -eq 0 ]] || command -v npm >/dev/null 2>&1 || echo npm
}

if ! command -v dpkg-query >/dev/null 2>&1; then
  echo "setup: dpkg-query not found; this script expects Debian (or a derivative)." >&2
  echo "setup: install these packages by hand: ${PACKAGES[*]}" >&2
  exit 1
fi

mapfile -t missing < <(missing_packages)
if [[ ${#missing[@]} -eq 0 ]]; then
  echo "setup: all ${#PACKAGES[@]} packages already installed; nothing to do."
  exit 0
fi

echo "setup: missing packages: ${missing[*]}"

SUDO=()
if [[ "$(id -u)" -ne 0 ]]; then
  if ! command -v sudo >/dev/null 2>&1; then
    echo "setup: not root and sudo is not available; as root run:" >&2
    echo "  apt-get update && apt-get install -y --no-install-recommends ${missing[*]}" >&2
    exit 1
  fi
  SUDO=(sudo)
fi

export DEBIAN_FRONTEND=noninteractive

echo "setup: apt-get update"
if ! "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update; then
  echo "setup: FAILED: 'apt-get update' failed; packages not installed: ${missing[*]}" >&2
  exit 1
fi

echo "setup: apt-get install ${missing[*]}"
install_rc=0
"${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive \
  apt-get install -y --no-install-recommends "${missing[@]}" || install_rc=$?

mapfile -t still_missing < <(missing_packages)
if [[ $install_rc -ne 0 || ${#still_missing[@]} -ne 0 ]]; then
  if [[ $install_rc -ne 0 ]]; then
    echo "setup: FAILED: apt-get install exited with status $install_rc." >&2
  else
    echo "setup: FAILED: apt-get install reported success, but not everything is installed." >&2
  fi
  if [[ ${#still_missing[@]} -ne 0 ]]; then
    echo "setup: these packages are not installed: ${still_missing[*]}" >&2
  fi
  exit 1
fi

echo "setup: installed ${missing[*]}"
