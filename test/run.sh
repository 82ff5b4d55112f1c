#!/usr/bin/env bash
# The test command: installs missing Debian packages, then builds and runs the whole suite twice:
# GCC (Release) and Clang with AddressSanitizer + UndefinedBehaviorSanitizer (with 15 s libFuzzer
# runs of the log readers; unit tests and tools only), then the target CPUs: the Cortex-M7 firmware (-O2) under
# qemu-system-arm and the aarch64 unit tests under qemu-user (bench/run_targets.sh; run it alone
# for the -O2 and -O3 report). Prints the seconds each phase took.
set -euo pipefail
cd "$(dirname "$0")/.."

source cmake/ensure_packages.sh
mars_ensure_packages cmake make g++ clang libclang-rt-14-dev libeigen3-dev libgtest-dev libgmock-dev libbenchmark-dev libceres-dev \
  nlohmann-json3-dev libcli11-dev doxygen clang-format

jobs=$(nproc)
export CTEST_OUTPUT_ON_FAILURE=1
t0=$SECONDS
lap() { echo "-- $1: $((SECONDS - t0)) s"; t0=$SECONDS; }

echo "== GCC, Release =="
# Without the compact-kernel copy of the estimation suite (test_estimation_compact: 3 minutes of
# compile time, half of it wall time here, in a phase at the 30-minute budget on a slow day):
# the compact kernels run here in KernelChoice.* and BlockStructure.CompactKernelMatchesDense*
# (the same estimates and covariances as the dense kernels, to rounding), in the x86 compact
# firmware (firmware_host_compact_matches) and on the Cortex-M7 below. `cmake --preset dev`
# builds it (MARS_TEST_COMPACT defaults to ON).
cmake -S . -B build/gcc-release -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=g++ \
  -DMARS_BUILD_IDENTIFY=ON -DMARS_BUILD_BENCHMARKS=ON -DMARS_TEST_COMPACT=OFF >/dev/null
cmake --build build/gcc-release -j"$jobs"
lap "gcc-release build"
ctest --test-dir build/gcc-release -j"$jobs" --timeout 900
lap "gcc-release tests"

echo "== Clang, ASan + UBSan =="
san="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
# Line tables are all a sanitizer report needs (full debug info costs a fifth more compile time).
# Left out of this build: the campaign, the demos, the header-by-header compile check and the
# compact-kernel copy of the estimation suite (the GCC build has them; each costs one to three
# minutes of compile time here and adds no code the unit tests do not run: the compact kernels
# run here in KernelChoice.* and BlockStructure.CompactKernelMatchesDense*); test_no_malloc,
# whose claim (no heap on a per-step path) does not depend on the compiler (the GCC and aarch64
# builds run it; every call it makes runs here in other tests); test_sim, whose plant, wind,
# sensors and attack injectors run here inside the closed-loop tests of test_pipeline and
# test_faults.
cmake -S . -B build/clang-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_CXX_FLAGS="$san" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -gline-tables-only -DNDEBUG" -DCMAKE_EXE_LINKER_FLAGS="$san" \
  -DMARS_BUILD_IDENTIFY=ON -DMARS_BUILD_FUZZERS=ON -DMARS_FUZZ_SECONDS=15 -DMARS_BUILD_BENCHMARKS=OFF \
  -DMARS_BUILD_CAMPAIGN=OFF -DMARS_BUILD_DEMOS=OFF -DMARS_TEST_EACH_HEADER=OFF -DMARS_TEST_COMPACT=OFF \
  -DMARS_TEST_NO_MALLOC=OFF -DMARS_TEST_SIM=OFF >/dev/null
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
# under the sanitizers), and the fits and replays of the shared real flights in
# IdentifyRealFlight.* (115 s here; identify_cli_real_flights runs the same fits here through the
# documented commands, on the same files, and identify_cli_replay_sim the replay code).
long='^((compact\.)?Robust\.(OneHour|StandardEstimatorOneHour).*|RseConsistency\..*|PipelineFaults\.ImuDropouts.*'
long+='|PipelineFaults\.AGpsOutageInNormalFlight.*'
long+='|MarsClosedLoop\.(HoverSurvivesEachAttackInTenOfTenTrials|NoFalseAlarmInTenAttackFreeHovers)|Dae\.Trains.*'
long+='|MagnetometerClosedLoop\.NoFalseAlarmInSixMetresPerSecondOfTurbulentWind'
long+='|TachometerFaultsClosedLoop\.(OneFailedTachometerWithAHealthyImu.*|AZeroOrLostTachometerDuringAnAttack.*)'
long+='|IdentifySim\.(UlogPathMatchesTheCsvPath|FullModelRecoversTheX500Coefficients|NearHoverModelMeetsTheAccuracyTargets'
long+='|CoefficientFileRoundTripsIntoTheEstimatorTypes|RotorSpeedsThatCannotExplainTheThrustAreNotAUsableFit'
long+='|HoverOnlyHoldsWhatItCannotDetermineAndWarns)|IdentifyRealFlight\..*)$'
ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --test-dir build/clang-asan -j"$jobs" --timeout 900 -E "$long"
lap "clang-asan tests"

echo "== target CPUs: Cortex-M7 firmware, aarch64 tests =="
MARS_TARGET_OPT_LEVELS=O2 MARS_HOST_BUILD_DIR=build/gcc-release bash bench/run_targets.sh  # x86 firmware from the GCC build
lap "target CPUs"
echo "all tests passed (gcc-release, clang-asan, Cortex-M7, aarch64)"
