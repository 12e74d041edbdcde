#!/usr/bin/env bash
# One entry point for developers and CI (README "Quick start").
#   cmake/spheres.sh main    install missing Debian packages, build, fly example 2 and plot it
#   cmake/spheres.sh test    install missing Debian packages, build, run every test (CTest)
#   cmake/spheres.sh asan    the same suite built with AddressSanitizer + UBSan (build-asan/)
#   cmake/spheres.sh fuzz [SECONDS]  build the libFuzzer targets (build-fuzz/) and run each for
#                            SECONDS (default 60), two at a time (tests/fuzz/README.md)
#   cmake/spheres.sh soak [HOURS]  three spheres for HOURS simulated hours (default 24): memory,
#                            counters and telemetry size (tests/soak)
#   cmake/spheres.sh deps    only install missing packages (Debian's, and the pinned PyPI ones in .venv)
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
  libcli11-dev libfmt-dev nlohmann-json3-dev
  python3 python3-matplotlib
  python3-venv python3-pytest python3-yaml  # the project virtualenv (.venv) and its tests (tests/python)
  pybind11-dev python3-dev python3-numpy python3-pandas python3-distributed  # the spheres Python module, campaigns on Dask
  iproute2  # ip netns: the two-host HIL test (tests/hil_process/test_hil_netns.cpp)
  openssl  # apps/sphere_security/sphere_security: the DDS Security set of the HIL
  libjs-three  # sphere_view: three.js for the browser view
  chromium chromium-driver python3-selenium  # the browser view tested in headless Chromium (tests/python/test_view.py)
  stress-ng rt-tests  # sphere_sim bench jitter: the loads and cyclictest (stress gates)
  # cmake/spheres.sh fuzz (tests/fuzz): clang 14 and its compiler-rt runtimes. libFuzzer and the
  # clang sanitizer runtimes are in libclang-rt-14-dev, which clang only recommends (not installed
  # with --no-install-recommends below).
  clang libclang-rt-14-dev
)

install_deps() {
  local missing=()
  for p in "${PACKAGES[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
      missing+=("$p")
    fi
  done
  [ ${#missing[@]} -eq 0 ] && { python_env; return 0; }
  echo "spheres: installing missing Debian packages: ${missing[*]}"
  local sudo=()
  [ "$(id -u)" -ne 0 ] && sudo=(sudo)
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" >/dev/null
  python_env
}

# The project virtualenv: Debian's python3 with its packages (--system-site-packages: pytest, yaml,
# matplotlib) plus exactly the pinned PyPI packages of apps/python/requirements.txt (MCAP writer
# and reader). This is the setup's one pip step; it runs again only when the requirements change.
python_env() {
  local venv="$ROOT/.venv" req="$ROOT/apps/python/requirements.txt"
  if [ ! -x "$venv/bin/python" ]; then
    echo "spheres: creating the project virtualenv .venv"
    /usr/bin/python3 -m venv --system-site-packages "$venv"  # Debian's python: its packages, its headers (pybind11)
  fi
  if ! cmp -s "$req" "$venv/.spheres-requirements"; then
    echo "spheres: installing apps/python/requirements.txt into .venv (pinned)"
    "$venv/bin/pip" install -q --disable-pip-version-check --no-input -r "$req"
    cp "$req" "$venv/.spheres-requirements"
  fi
}

JOBS="${SPHERES_JOBS:-$(nproc)}"
# Let ccache share objects between clones in different folders (CI builds a fresh clone).
export CCACHE_BASEDIR="$ROOT" CCACHE_NOHASHDIR=true

# RelWithDebInfo with line tables only (-g1) instead of -g: the same code (GCC's debug level never
# changes what it generates, so the same speed and the same telemetry bytes) and backtraces keep
# file:line, but a third less compile time (measured: the largest test file 32 s -> 20 s, an app's
# 30 s -> 21 s, a library's 20 s -> 12 s), and a clean clone builds everything. For variables in
# gdb, configure a build folder of your own without it (README "Quick start").
build() {  # build DIR [cmake args...] (later -D arguments override this default)
  local dir="$1"; shift
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG" \
    "$@" >/dev/null
  cmake --build "$dir" -j "$JOBS"
}

run_tests() {  # run_tests DIR [ctest args...]
  local dir="$1"; shift
  ctest --test-dir "$dir" --output-on-failure -j "$JOBS" "$@"
}

# ---- fuzzing (tests/fuzz/README.md) ----------------------------------------------------------
FUZZ_TARGETS=(fuzz_table fuzz_vehicle fuzz_testbed fuzz_expression fuzz_radio fuzz_dds_samples fuzz_rawlog)

fuzz_one() {  # fuzz_one TARGET SECONDS: one libFuzzer run on a scratch copy of the target's corpus
  local target="$1" seconds="$2" name="${1#fuzz_}"
  local dir="$ROOT/build-fuzz/fuzz-run/$name"
  rm -rf "$dir"
  mkdir -p "$dir/corpus" "$dir/artifacts"
  cp "$ROOT/tests/fuzz/corpus/$name/"* "$dir/corpus/"  # the repo's corpus is never written
  local dict=()
  case "$name" in table|vehicle|testbed) dict=("-dict=$ROOT/tests/fuzz/yaml.dict") ;; esac
  local rc=0
  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "$ROOT/build-fuzz/tests/fuzz/$target" "${dict[@]}" -max_total_time="$seconds" -timeout=10 \
    -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$dir/artifacts/" "$dir/corpus" \
    >"$dir/log" 2>&1 || rc=$?
  echo "$rc" >"$dir/rc"
}

fuzz_stat() {  # fuzz_stat LOG NAME: a libFuzzer -print_final_stats figure
  sed -n "s/^stat::$2: *//p" "$1" | tail -n 1
}

run_fuzz() {  # run_fuzz SECONDS
  local seconds="$1"
  if ! [[ "$seconds" =~ ^[1-9][0-9]*$ ]]; then
    echo "usage: cmake/spheres.sh fuzz [SECONDS]  (a whole number of seconds per target)" >&2
    exit 2
  fi
  local start=$SECONDS
  # Only the fuzz targets and the libraries they link (target `fuzz`), at asan's -O1 -g1 but
  # without NDEBUG: a failed Eigen or libstdc++ assertion is a finding too.
  CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSPHERES_FUZZ=ON \
    -DSPHERES_BUILD_TESTS=OFF "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1" >/dev/null
  cmake --build build-fuzz -j "$JOBS" --target fuzz
  local built=$SECONDS
  echo "spheres: fuzzing ${#FUZZ_TARGETS[@]} targets for ${seconds} s each, two at a time"
  local running=0
  for t in "${FUZZ_TARGETS[@]}"; do
    if [ "$running" -ge 2 ]; then
      wait -n
      running=$((running - 1))
    fi
    fuzz_one "$t" "$seconds" &
    running=$((running + 1))
  done
  wait
  local failed=0 findings="$ROOT/build-fuzz/findings"
  mkdir -p "$findings"
  printf '%-18s %12s %8s %15s  %s\n' target executions exec/s corpus findings
  for t in "${FUZZ_TARGETS[@]}"; do
    local name="${t#fuzz_}" dir="$ROOT/build-fuzz/fuzz-run/${t#fuzz_}"
    local rc seeds corpus found=()
    rc="$(cat "$dir/rc")"
    seeds="$(find "$ROOT/tests/fuzz/corpus/$name" -type f | wc -l)"
    corpus="$(find "$dir/corpus" -type f | wc -l)"
    for f in "$dir/artifacts/"*; do
      [ -e "$f" ] || continue
      cp "$f" "$findings/$t-$(basename "$f")"  # crash-*, leak-*, timeout-*, oom-*, slow-unit-*
      found+=("$(basename "$f")")
    done
    local what="none"
    if [ "$rc" != 0 ] || [ ${#found[@]} -gt 0 ]; then
      failed=1
      what="exit $rc ${found[*]:-} (log: build-fuzz/fuzz-run/$name/log)"
    fi
    printf '%-18s %12s %8s %15s  %s\n' "$t" "$(fuzz_stat "$dir/log" number_of_executed_units)" \
      "$(fuzz_stat "$dir/log" average_exec_per_sec)" "$seeds -> $corpus" "$what"
  done
  echo "spheres: fuzz stage $((SECONDS - start)) s (build $((built - start)) s)"
  if [ "$failed" -ne 0 ]; then
    echo "spheres: fuzzing found problems; inputs kept in build-fuzz/findings/ (reproduce: build-fuzz/tests/fuzz/TARGET FILE)" >&2
    exit 1
  fi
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
    run_tests build -LE 'stress|soak'
    ;;
  stress)
    # Timing gates under CPU, memory, I/O and network load (tests/stress), one at a time:
    # SPHERES_STRESS_SECONDS per bench run (default 30; .ci/run uses a short version).
    install_deps
    build build
    sync  # the build's writeback would otherwise land in the first timing runs as an I/O load
    SPHERES_STRESS_SECONDS="${SPHERES_STRESS_SECONDS:-30}" ctest --test-dir build --output-on-failure -L stress
    ;;
  soak)
    # Three spheres for HOURS simulated hours (default 24) in lockstep (tests/soak).
    install_deps
    build build
    SPHERES_SOAK_HOURS="${2:-24}" ctest --test-dir build --output-on-failure -L soak
    ;;
  asan)
    install_deps
    # -O1 -g1 (line tables: the sanitizers' stack traces keep file:line) halves the compile time of
    # this tree against RelWithDebInfo's -O2 -g (measured: 70 s -> 32 s for the largest test file).
    build build-asan -DSPHERES_SANITIZE=ON "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG"
    # The 31 s real-time HIL flight runs in the normal suite only: under the sanitizers it shows
    # nothing the other HIL process tests do not, and CI must stay under 20 minutes. So do the
    # DDS Security sessions of several processes: under ASan's timing Fast DDS 2.9.1's AES-GCM
    # plugin crashed sphere_plant at start (a null handle in AESGCMGMAC_Transform::lookup_reader,
    # called from a receive thread while the plant was still creating its endpoints: Fast DDS's
    # own data race, src/plant/hil/README.md "DDS Security"). The in-process security tests
    # (test_hil) run here; the OpenSSL objects Fast DDS leaks on a failed authentication are
    # suppressed (tests/sanitizers/lsan.supp). The real-time fault campaign ("campaign --hil: an
    # executive killed…") also runs in the normal suite only: it asserts that nobody's 300 ms
    # heartbeat lease lapses in its nominal run, and four sanitized 1 kHz processes on 2 cores
    # missed that once in four CI runs (2026-12-25) while the same test passed in every normal
    # stage; the campaign's process handling is the same code the HIL process tests run here.
    ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
      LSAN_OPTIONS="suppressions=$ROOT/tests/sanitizers/lsan.supp" \
      run_tests build-asan -E "realtime flies example 1|secure sessions|campaign --hil: an executive killed" -LE 'stress|soak'
    ;;
  fuzz)
    install_deps
    run_fuzz "${2:-60}"
    ;;
  *)
    echo "usage: cmake/spheres.sh main|test|stress|asan|fuzz [SECONDS]|deps" >&2
    exit 2
    ;;
esac
