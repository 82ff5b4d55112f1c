# The firmware benchmark: the float MARS step replaying recorded sensor input.
#   host:        mars_record_inputs (mars::sim flight -> inputs.inc) and mars_firmware_host (x86 result)
#   Cortex-M7:   mars_firmware_m7 (cmake/toolchains/cortex-m7.cmake, -DMARS_FIRMWARE_INPUTS=…/inputs.inc)
# The Cortex-M7 build fuses multiply-adds (vfma.f32, GCC's default -ffp-contract=fast, as a
# flight-controller build does); the x86 reference is built for baseline x86-64, which has no
# FMA. bench/run_targets.sh compares their checksums to a relative 1e-5.
set(MARS_FW_SOURCES firmware.cpp mars_step.cpp)
set(MARS_FW_OPT_LEVEL -O2 CACHE STRING "Optimisation flags of the firmware benchmark")
set(MARS_FW_OPTIONS ${MARS_FW_OPT_LEVEL} -ffp-contract=fast -Wall -Wextra)
# Four configurations of the same step, each as <base><suffix> (_default: no suffix):
#   _default    Mars with its bundled IMU-driven StandardEstimator, fastest kernels (the default)
#   _compact    the same, size-optimised: MARS_COMPACT=1 (rolled run-time-dimension EKF kernels,
#               no flattening) and EIGEN_UNROLLING_LIMIT=8 (Eigen's fixed-size loops not unrolled
#               past 8 operations)
#   _external   next to an autopilot's own EKF (ExternalEstimator): no IMU-driven EKF in Mars
#   _compact_external   both: the flash-first build of the paper's deployment
set(MARS_FW_VARIANTS _default _compact _external _compact_external)
set(MARS_FW_DEFS__default "")
set(MARS_FW_DEFS__compact MARS_COMPACT=1 EIGEN_UNROLLING_LIMIT=8)
set(MARS_FW_DEFS__external MARS_FW_EXTERNAL_STANDARD)
set(MARS_FW_DEFS__compact_external ${MARS_FW_DEFS__compact} ${MARS_FW_DEFS__external})
# mars_fw_add(<name> <inputs.inc> <variant> <sources...>): one firmware executable
function(mars_fw_add name inputs variant)
  string(REPLACE _default "" name ${name})
  add_executable(${name} ${MARS_FW_SOURCES} ${ARGN})
  target_link_libraries(${name} PRIVATE mars::mars)
  target_compile_definitions(${name} PRIVATE MARS_FIRMWARE_INPUTS="${inputs}" NDEBUG ${MARS_FW_DEFS_${variant}})
  target_compile_options(${name} PRIVATE ${MARS_FW_OPTIONS})
endfunction()
if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  if(NOT MARS_FIRMWARE_INPUTS)
    message(FATAL_ERROR "set MARS_FIRMWARE_INPUTS to an inputs.inc made by the host's mars_record_inputs")
  endif()
  foreach(variant ${MARS_FW_VARIANTS})
    string(REPLACE _default "" v ${variant})
    mars_fw_add(mars_firmware_m7${variant} ${MARS_FIRMWARE_INPUTS} ${variant} platform_m7.cpp)
    target_link_libraries(mars_firmware_m7${v} PRIVATE m)
    target_link_options(mars_firmware_m7${v} PRIVATE -T${CMAKE_CURRENT_SOURCE_DIR}/mps2_an500.ld
                        -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/mars_firmware_m7${v}.map)
    set_target_properties(mars_firmware_m7${v} PROPERTIES SUFFIX ".elf")
  endforeach()
  add_test(NAME firmware_m7 COMMAND mars_firmware_m7)
  set_tests_properties(firmware_m7 PROPERTIES TIMEOUT 300 PASS_REGULAR_EXPRESSION "control_step_insn_mean")
else()
  find_package(CLI11 2 REQUIRED CONFIG)
  add_executable(mars_record_inputs record_inputs.cpp)
  target_link_libraries(mars_record_inputs PRIVATE mars::sim CLI11::CLI11)
  set(_inputs ${CMAKE_CURRENT_BINARY_DIR}/inputs.inc)
  add_custom_command(OUTPUT ${_inputs} COMMAND mars_record_inputs ${_inputs} 3.0 DEPENDS mars_record_inputs
                     COMMENT "recording firmware inputs from a mars::sim flight")
  add_custom_target(mars_firmware_inputs DEPENDS ${_inputs})
  foreach(variant ${MARS_FW_VARIANTS})
    string(REPLACE _default "" v ${variant})
    mars_fw_add(mars_firmware_host${variant} ${_inputs} ${variant} platform_host.cpp)
    add_dependencies(mars_firmware_host${v} mars_firmware_inputs)
    target_compile_options(mars_firmware_host${v} PRIVATE -fno-exceptions -fno-rtti)
  endforeach()
  if(MARS_BUILD_TESTS)
    add_test(NAME firmware_host COMMAND mars_firmware_host)
    set_tests_properties(firmware_host PROPERTIES PASS_REGULAR_EXPRESSION "checksum [0-9]")
    # the size-optimised build computes the same outputs: checksum to a relative 1e-6, and the
    # same alarm ticks and highest recovery mode
    add_test(NAME firmware_host_compact_matches COMMAND sh -c
      "$<TARGET_FILE:mars_firmware_host> > fw_fast.txt && $<TARGET_FILE:mars_firmware_host_compact> > fw_compact.txt && \
       cat fw_fast.txt fw_compact.txt && grep -E '^(alarm_ticks|max_mode) ' fw_fast.txt > fw_alarms_fast.txt && \
       grep -E '^(alarm_ticks|max_mode) ' fw_compact.txt > fw_alarms_compact.txt && cmp fw_alarms_fast.txt fw_alarms_compact.txt && \
       awk '$1 == \"checksum\" { v[n++] = $2 } END { d = v[0] - v[1]; if (d < 0) d = -d; \
            r = d / (v[0] < 0 ? -v[0] : v[0]); print \"relative difference\", r; exit !(n == 2 && r <= 1e-6) }' \
           fw_fast.txt fw_compact.txt")
  endif()
endif()
