#!/usr/bin/env bash
# The test command: installs missing Debian packages, then builds and runs the whole suite twice:
# GCC (Release) and Clang with AddressSanitizer + UndefinedBehaviorSanitizer (with 15 s libFuzzer
# runs of the log readers; unit tests and tools only), then the target CPUs: the Cortex-M7 firmware (-O2) under
# qemu-system-arm and the aarch64 unit tests under qemu-user (bench/run_targets.sh; run it alone
# for the -O2 and -O3 report). Prints the seconds each phase took.
#
# Two lanes run side by side, each with -j$(nproc): GCC build, GCC tests, target CPUs in the
# foreground; Clang build and tests in the background (its output in build/clang-asan.log, printed
# when the lane ends). Every phase ends on a single job for a while (its last long compile, link
# or test, the qemu runs); the other lane fills those cores. The work is the same as run one after
# the other.
set -euo pipefail
cd "$(dirname "$0")/.."

source cmake/ensure_packages.sh
# bench/run_targets.sh's packages too, so that no install runs while the lanes compile
mars_ensure_packages cmake make g++ clang libclang-rt-14-dev libeigen3-dev libgtest-dev libgmock-dev libbenchmark-dev libceres-dev \
  nlohmann-json3-dev libcli11-dev doxygen clang-format gcc-arm-none-eabi libnewlib-arm-none-eabi \
  libstdc++-arm-none-eabi-newlib qemu-system-arm g++-aarch64-linux-gnu qemu-user

jobs=$(nproc)
export CTEST_OUTPUT_ON_FAILURE=1
start=$SECONDS
t0=$SECONDS
lap() { echo "-- $1: $((SECONDS - t0)) s"; t0=$SECONDS; }

clang_lane() {
  echo "== Clang, ASan + UBSan =="
  san="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
  # Line tables are all a sanitizer report needs (full debug info costs a fifth more compile time).
  # Left out of this build: the campaign, the demos, the header-by-header compile check and the
  # compact-kernel copy of the estimation suite (the GCC build has them; each costs one to three
  # minutes of compile time here and adds no code the unit tests do not run: the compact kernels
  # run here in KernelChoice.* and BlockStructure.CompactKernelMatchesDense*).
  cmake -S . -B build/clang-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
    -DCMAKE_CXX_FLAGS="$san" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -gline-tables-only -DNDEBUG" -DCMAKE_EXE_LINKER_FLAGS="$san" \
    -DMARS_BUILD_IDENTIFY=ON -DMARS_BUILD_FUZZERS=ON -DMARS_FUZZ_SECONDS=15 -DMARS_BUILD_BENCHMARKS=OFF \
    -DMARS_BUILD_CAMPAIGN=OFF -DMARS_BUILD_DEMOS=OFF -DMARS_TEST_EACH_HEADER=OFF -DMARS_TEST_COMPACT=OFF >/dev/null
  cmake --build build/clang-asan -j"$jobs"
  lap "clang-asan build"
  # Under the sanitizers the numerics run 10-50x slower. Left to the Release run: tests that repeat
  # one code path many times to make a statistical claim (the one-hour runs of both builds of the
  # EKF, the NEES/NIS Monte Carlo of both RSE models, the closed-loop 10-of-10 hover trials and
  # 6 m/s wind flights, the IMU-dropout and GPS-outage sweeps (the outage sweep 47 s here), the
  # 10-seed tachometer-fault sweeps (223 s and 80 s), the DAE training, the full identification fits of the simulated x500
  # (22-50 s each here)); their single-trial neighbours run here (MarsClosedLoop.ReturnsToNominal*,
  # Tracking*, PipelineFaults.DetectionResumes* and the rest of PipelineFaults.*,
  # TachometerFaultsClosedLoop.{AZeroTachometer*,Hexarotor*}, the IdentifySim.* error paths, the
  # fuzzers and identify_cli_*, whose fits of 90 s and 20 s of the simulated log run the fit code
  # under the sanitizers).
  long='^((compact\.)?Robust\.(OneHour|StandardEstimatorOneHour).*|RseConsistency\..*|PipelineFaults\.ImuDropouts.*'
  long+='|PipelineFaults\.AGpsOutageInNormalFlight.*'
  long+='|MarsClosedLoop\.(HoverSurvivesEachAttackInTenOfTenTrials|NoFalseAlarmInTenAttackFreeHovers)|Dae\.Trains.*'
  long+='|MagnetometerClosedLoop\.NoFalseAlarmInSixMetresPerSecondOfTurbulentWind'
  long+='|TachometerFaultsClosedLoop\.(OneFailedTachometerWithAHealthyImu.*|AZeroOrLostTachometerDuringAnAttack.*)'
  long+='|IdentifySim\.(UlogPathMatchesTheCsvPath|FullModelRecoversTheX500Coefficients|NearHoverModelMeetsTheAccuracyTargets'
  long+='|CoefficientFileRoundTripsIntoTheEstimatorTypes|RotorSpeedsThatCannotExplainTheThrustAreNotAUsableFit'
  long+='|HoverOnlyHoldsWhatItCannotDetermineAndWarns))$'
  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest --test-dir build/clang-asan -j"$jobs" --timeout 900 -E "$long"
  lap "clang-asan tests"
}
mkdir -p build
clang_log=build/clang-asan.log
set -m  # the lane gets a process group of its own: a failed foreground lane stops all of it
(t0=$SECONDS; clang_lane) > "$clang_log" 2>&1 &
clang_pid=$!
set +m
trap 'kill -- "-$clang_pid" 2>/dev/null || true' EXIT

echo "== GCC, Release =="
cmake -S . -B build/gcc-release -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=g++ \
  -DMARS_BUILD_IDENTIFY=ON -DMARS_BUILD_BENCHMARKS=ON >/dev/null
cmake --build build/gcc-release -j"$jobs"
lap "gcc-release build"
ctest --test-dir build/gcc-release -j"$jobs" --timeout 900
lap "gcc-release tests"

echo "== target CPUs: Cortex-M7 firmware, aarch64 tests =="
MARS_TARGET_OPT_LEVELS=O2 MARS_HOST_BUILD_DIR=build/gcc-release bash bench/run_targets.sh  # x86 firmware from the GCC build
lap "target CPUs"

echo "== Clang, ASan + UBSan (background lane, $clang_log) =="
if ! wait "$clang_pid"; then
  tail -n 300 "$clang_log"
  echo "the Clang ASan/UBSan lane failed (whole log: $clang_log)"
  exit 1
fi
trap - EXIT
grep -E '^-- clang-asan' "$clang_log"
echo "-- total: $((SECONDS - start)) s"
echo "all tests passed (gcc-release, clang-asan, Cortex-M7, aarch64)"
