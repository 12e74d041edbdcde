#!/usr/bin/env bash
# One entry point for developers and CI (README "Quick start").
#   cmake/spheres.sh main    install missing Debian packages, build, fly example 2 and plot it
#   cmake/spheres.sh test    install missing Debian packages, build, run every test (CTest)
#   cmake/spheres.sh asan    the same suite built with AddressSanitizer + UBSan (build-asan/)
#   cmake/spheres.sh deps    only install missing packages
# Package installation is idempotent and silent when nothing is missing.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

# Debian 12 packages the build, the tests and the apps need (versions: ../shared/MACHINE.md).
PACKAGES=(
  cmake ninja-build g++ pkg-config ccache
  libeigen3-dev libceres-dev libode-dev
  libfastrtps-dev libfastcdr-dev fastddsgen
  catch2 libyaml-cpp-dev libmuparser-dev
  libcli11-dev libfmt-dev nlohmann-json3-dev libspdlog-dev
  python3 python3-matplotlib
  iproute2  # ip netns: the two-host HIL test (tests/hil_process/test_hil_netns.cpp)
  stress-ng rt-tests  # sphere_sim bench jitter: the loads and cyclictest (stress gates, issue 12)
)

install_deps() {
  local missing=()
  for p in "${PACKAGES[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
      missing+=("$p")
    fi
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "spheres: installing missing Debian packages: ${missing[*]}"
  local sudo=()
  [ "$(id -u)" -ne 0 ] && sudo=(sudo)
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" >/dev/null
}

JOBS="${SPHERES_JOBS:-$(nproc)}"
# Let ccache share objects between clones in different folders (CI builds a fresh clone).
export CCACHE_BASEDIR="$ROOT" CCACHE_NOHASHDIR=true

build() {  # build DIR [cmake args...]
  local dir="$1"; shift
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@" >/dev/null
  cmake --build "$dir" -j "$JOBS"
}

run_tests() {  # run_tests DIR [ctest args...]
  local dir="$1"; shift
  ctest --test-dir "$dir" --output-on-failure -j "$JOBS" "$@"
}

case "${1:-}" in
  deps) install_deps ;;
  main)
    install_deps
    build build
    ./build/apps/sphere_sim/sphere_sim run config/tests/example2_formation.yaml --out out/example2_formation
    /usr/bin/python3 apps/plot_telemetry.py out/example2_formation
    ;;
  test)
    install_deps
    build build
    run_tests build -LE stress
    ;;
  stress)
    # Timing gates under CPU, memory, I/O and network load (tests/stress), one at a time:
    # SPHERES_STRESS_SECONDS per bench run (default 30; .ci/run uses a short version).
    install_deps
    build build
    sync  # the build's writeback would otherwise land in the first timing runs as an I/O load
    SPHERES_STRESS_SECONDS="${SPHERES_STRESS_SECONDS:-30}" ctest --test-dir build --output-on-failure -L stress
    ;;
  asan)
    install_deps
    # -O1 -g1 (line tables: the sanitizers' stack traces keep file:line) halves the compile time of
    # this tree against RelWithDebInfo's -O2 -g (measured: 70 s -> 32 s for the largest test file).
    build build-asan -DSPHERES_SANITIZE=ON "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG"
    # The 31 s real-time HIL flight runs in the normal suite only: under the sanitizers it shows
    # nothing the other HIL process tests do not, and CI must stay under 20 minutes.
    ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
      run_tests build-asan -E "realtime flies example 1" -LE stress
    ;;
  *)
    echo "usage: cmake/spheres.sh main|test|stress|asan|deps" >&2
    exit 2
    ;;
esac
