#!/usr/bin/env bash
# Target CPUs: the Cortex-M7 firmware under qemu-system-arm (mps2-an500) and the unit tests for
# aarch64 Linux under qemu-user. Installs the Debian cross toolchains it misses.
#   1. host:  mars_record_inputs flies a mars::sim hover with an attack and records the sensor
#             input; mars_firmware_host replays it through the float MARS step (x86 checksum)
#   2. M7:    the same firmware for -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard, run with
#             -icount shift=0: instructions per control-rate step, GPS and compass update;
#             .text/.data/.bss of the MARS step's object and of the whole image; checksum vs x86;
#             then the same for the size-optimised build (MARS_COMPACT=1), for the deployment
#             next to the autopilot's own EKF (ExternalEstimator) and for both together
#   3. aarch64: core, model, detection, no-malloc and header-instantiation tests, run through qemu-aarch64
# Writes $MARS_TARGETS_DIR/report.md (default build/targets); MARS_TARGET_OPT_LEVELS (default
# "O2 O3") picks the firmware's optimisation levels; MARS_HOST_BUILD_DIR an existing host build for
# the x86 side. Fails on a checksum mismatch or a
# failed run; the instruction and size targets are reported, not asserted.
set -euo pipefail
cd "$(dirname "$0")/.."

source cmake/ensure_packages.sh
mars_ensure_packages cmake make g++ libeigen3-dev libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev nlohmann-json3-dev gcc-arm-none-eabi \
      libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm g++-aarch64-linux-gnu qemu-user

out=${MARS_TARGETS_DIR:-build/targets}
jobs=$(nproc)
mkdir -p "$out"

echo "== host: recorded inputs and the x86 reference =="
# MARS_HOST_BUILD_DIR: an existing Release build with benchmarks on (test/run.sh passes its GCC
# build, which has these targets built already); default a host build of its own
host=${MARS_HOST_BUILD_DIR:-$out/host}
if [ -z "${MARS_HOST_BUILD_DIR:-}" ]; then
  cmake -S . -B "$host" -DCMAKE_BUILD_TYPE=Release -DMARS_BUILD_TESTS=OFF -DMARS_BUILD_EXAMPLES=OFF \
    -DMARS_BUILD_IDENTIFY=OFF -DMARS_BUILD_BENCHMARKS=ON >/dev/null
fi
variants=("" _compact _external _compact_external)  # bench/firmware/CMakeLists.txt, _default as ""
cmake --build "$host" -j"$jobs" --target "${variants[@]/#/mars_firmware_host}"
inputs=$(cd "$host/bench/firmware" && pwd)/inputs.inc
for v in "${variants[@]}"; do "$host/bench/firmware/mars_firmware_host$v" > "$out/host$v.txt"; done
cat "$out/host.txt"

val() { awk -v k="$1" '$1 == k { print $2 }' "$2"; }
us() { awk -v n="$1" 'BEGIN { printf "%.1f", n / 480.0 }'; }  # at 480 MHz, one instruction per cycle
met() { [ "$1" -le "$2" ] && echo met || echo "NOT met"; }
# compare X86_SUM M7_SUM: sets rel (relative difference) and same (yes within 1e-5), clears ok otherwise
compare() {
  rel=$(awk -v a="$1" -v b="$2" 'BEGIN { d = a - b; if (d < 0) d = -d; print d / (a < 0 ? -a : a) }')
  same=$(awk -v r="$rel" 'BEGIN { print (r <= 1e-5) ? "yes" : "no" }')
  [ "$same" = yes ] || ok=no
}
# run_variant SUFFIX: runs mars_firmware_m7SUFFIX.elf (SUFFIX "", _compact, _external or _compact_external) under
# qemu; sets res (its output), elf, step_text/step_data/step_bss (the MARS step object), ref
# (the x86 checksum of mars_firmware_hostSUFFIX), m7_sum, rel/same (via compare), ctl and gps
run_variant() {
  elf="$out/m7-$opt/bench/firmware/mars_firmware_m7$1.elf"
  res="$out/m7-$opt${1/_/-}.txt"
  timeout 600 qemu-system-arm -M mps2-an500 -nographic -monitor none -semihosting -icount shift=0 -kernel "$elf" > "$res" 2>&1
  local obj
  obj=$(find "$out/m7-$opt/bench/firmware" -path "*mars_firmware_m7$1.dir*" \( -name 'mars_step.cpp.obj' -o -name 'mars_step.cpp.o' \) | head -1)
  read -r step_text step_data step_bss _ < <(arm-none-eabi-size "$obj" | tail -1)
  ref=$(val checksum "$out/host$1.txt")
  m7_sum=$(val checksum "$res")
  compare "$ref" "$m7_sum"
  ctl=$(val control_step_insn_mean "$res")
  gps=$(val gps_update_insn_mean "$res")
}
# short_report TITLE SCOPE [ROW]: the last run_variant as a short table (SCOPE names the EKFs
# updated; ROW, if given, goes under the step)
short_report() {
  {
    echo
    echo "### -$opt, $1"
    echo
    echo "| Cortex-M7, float, instructions | mean | max | target | at 480 MHz |"
    echo "|---|---|---|---|---|"
    echo "| control-rate step | $ctl | $(val control_step_insn_max "$res") | 15000: $(met "$ctl" 15000) | $(us "$ctl") us |"
    [ -z "${3:-}" ] || echo "$3"
    echo "| GPS position/velocity update ($2) | $gps | $(val gps_update_insn_max "$res") | 30000: $(met "$gps" 30000) | $(us "$gps") us |"
    echo "| compass update ($2) | $(val compass_update_insn_mean "$res") | $(val compass_update_insn_max "$res") | | |"
    echo
    echo "MARS step object .text $step_text, .data $step_data, .bss $step_bss; core .text target 24576: $(met "$step_text" 24576); checksum x86 $ref, Cortex-M7 $m7_sum, relative difference $rel (<= 1e-5: $same)"
  } >> "$out/report.md"
}
ok=yes
{
  echo "# Target CPUs ($(date -u +%Y-%m-%d), arm-none-eabi-gcc $(arm-none-eabi-gcc -dumpversion), $(qemu-system-arm --version | head -1))"
  echo
  echo "Instructions counted by qemu-system-arm -M mps2-an500 -icount shift=0 (SysTick, calibrated by a"
  echo "loop of known length); float; 750 recorded control ticks (250 Hz) with an AR-DoS attack from 1.5 s."
} > "$out/report.md"
for opt in ${MARS_TARGET_OPT_LEVELS:-O2 O3}; do
  echo "== Cortex-M7 (qemu-system-arm mps2-an500), -$opt =="
  cmake -S . -B "$out/m7-$opt" -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/cortex-m7.cmake -DCMAKE_BUILD_TYPE=Release \
    -DMARS_FIRMWARE_INPUTS="$inputs" -DMARS_FW_OPT_LEVEL=-$opt >/dev/null
  cmake --build "$out/m7-$opt" -j"$jobs"
  # Mars with its bundled standard EKF, default (fastest) kernels: the full table
  run_variant ""
  cat "$res"
  read -r fw_text fw_data fw_bss _ < <(arm-none-eabi-size "$elf" | tail -1)
  mag=$(val compass_update_insn_mean "$res")
  {
    echo
    echo "## -$opt"
    echo
    echo "| Cortex-M7, float, instructions | mean | max | target | at 480 MHz (1 instr/cycle) |"
    echo "|---|---|---|---|---|"
    echo "| control-rate step (IMU + tachometers + policy) | $ctl | $(val control_step_insn_max "$res") | 15000: $(met "$ctl" 15000) | $(us "$ctl") us |"
    echo "| of which IMU (standard EKF predict, residual, CUSUM, window) | $(val imu_part_insn_mean "$res") | | | |"
    echo "| of which tachometers (RSE predict) | $(val tach_part_insn_mean "$res") | | | |"
    echo "| of which policy | $(val policy_part_insn_mean "$res") | | | |"
    echo "| GPS position/velocity update (both EKFs) | $gps | $(val gps_update_insn_max "$res") | 30000: $(met "$gps" 30000) | $(us "$gps") us |"
    echo "| compass update (both EKFs) | $mag | $(val compass_update_insn_max "$res") | | $(us "$mag") us |"
    echo
    echo "| size, bytes | .text | .data | .bss |"
    echo "|---|---|---|---|"
    echo "| MARS step object (every core template it instantiates) | $step_text | $step_data | $step_bss |"
    echo "| whole image (startup, newlib libm, 750 recorded inputs) | $fw_text | $fw_data | $fw_bss |"
    echo
    echo "core .text target 24576: $(met "$step_text" 24576); checksum x86 $ref, Cortex-M7 $m7_sum, relative difference $rel (<= 1e-5: $same)"
  } >> "$out/report.md"
  # the same bundled configuration, size-optimised (MARS_COMPACT=1, EIGEN_UNROLLING_LIMIT=8)
  run_variant _compact
  short_report "size-optimised (MARS_COMPACT=1, EIGEN_UNROLLING_LIMIT=8), bundled standard EKF" "both EKFs" \
    "| of which IMU / tachometers / policy | $(val imu_part_insn_mean "$res") / $(val tach_part_insn_mean "$res") / $(val policy_part_insn_mean "$res") | | | |"
  # next to the autopilot's own EKF (ExternalEstimator): the MARS module alone, as the paper measured it
  run_variant _external
  short_report "next to the autopilot's own EKF (ExternalEstimator: no IMU-driven EKF inside Mars)" "RSE"
  # both: the flash-first build of the paper's deployment
  run_variant _compact_external
  short_report "size-optimised, next to the autopilot's own EKF" "RSE"
done
cat "$out/report.md"
[ "$ok" = yes ] || { echo "checksum mismatch between x86 and Cortex-M7"; exit 1; }

echo "== aarch64 (qemu-user) =="
cmake -S . -B "$out/aarch64" -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/aarch64-linux-gnu.cmake -DCMAKE_BUILD_TYPE=Release \
  -DMARS_BUILD_EXAMPLES=OFF -DMARS_BUILD_IDENTIFY=OFF -DMARS_BUILD_BENCHMARKS=OFF -DMARS_TEST_EACH_HEADER=OFF >/dev/null
cmake --build "$out/aarch64" -j"$jobs" --target test_core test_model test_detection test_no_malloc test_headers_standalone
ctest --test-dir "$out/aarch64" -j"$jobs" --timeout 900 --output-on-failure -E "_NOT_BUILT$" | tee "$out/aarch64.txt"
echo "aarch64: $(grep -E 'tests passed' "$out/aarch64.txt")" | tee -a "$out/report.md"
