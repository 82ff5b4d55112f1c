if(CMAKE_CROSSCOMPILING AND EXISTS /usr/src/googletest/CMakeLists.txt)
  # The host's GoogleTest libraries are built for the host CPU: build Debian's sources
  # (libgtest-dev ships them in /usr/src/googletest) with the cross compiler instead.
  set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
  add_subdirectory(/usr/src/googletest ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
  if(NOT TARGET GTest::gtest_main)  # recent GoogleTest defines the aliases itself
    add_library(GTest::gtest ALIAS gtest)
    add_library(GTest::gtest_main ALIAS gtest_main)
  endif()
else()
  find_package(GTest REQUIRED)
endif()
include(GoogleTest)

# mars_add_gtest(<name> [PREFIX <p>] <sources...>): one GoogleTest executable registered with
# CTest, its test names prefixed with <p> when given. Its sources compile as one unity
# translation unit (sources with their own COMPILE_OPTIONS apart): the test files instantiate
# the same estimator templates, compiled once instead of once per file (measured: the five
# compact estimation files 135 s together, 189 s apart, Clang + sanitizers; test_estimation's
# seven unity files 167 s, 216 s apart, GCC Release).
function(mars_add_gtest name)
  cmake_parse_arguments(arg "" "PREFIX" "" ${ARGN})
  add_executable(${name} ${arg_UNPARSED_ARGUMENTS})
  set_target_properties(${name} PROPERTIES UNITY_BUILD ON)
  target_link_libraries(${name} PRIVATE mars::mars GTest::gtest_main)
  target_compile_options(${name} PRIVATE -Wall -Wextra)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${arg_PREFIX}" PROPERTIES LABELS unit)
endfunction()

mars_add_gtest(test_core core/test_math.cpp)
mars_add_gtest(test_model model/test_rotor.cpp model/test_airframe.cpp model/test_dynamics.cpp)
# MARS_TEST_NO_MALLOC / MARS_TEST_SIM OFF leave test_no_malloc / test_sim out (test/run.sh's
# sanitizer build: the no-heap claim does not depend on the compiler, and the simulator runs
# there inside the closed-loop tests).
option(MARS_TEST_NO_MALLOC "Build test_no_malloc (no heap allocation on any per-step path)" ON)
option(MARS_TEST_SIM "Build test_sim (the simulator's plant, sensors, wind and attacks)" ON)
if(MARS_TEST_NO_MALLOC)
  mars_add_gtest(test_no_malloc test_no_malloc.cpp)
endif()
# Fault tolerance (issue 19): gaps, time stamps, outliers, IMU silence, health, failed tachometers.
mars_add_gtest(test_faults faults/test_estimator_faults.cpp faults/test_pipeline_faults.cpp faults/test_late_fixes.cpp
               faults/test_tachometer_faults.cpp)
target_link_libraries(test_faults PRIVATE mars::sim)
get_filename_component(_mars_shared ${PROJECT_SOURCE_DIR}/../shared ABSOLUTE)
target_compile_definitions(test_faults PRIVATE MARS_SHARED_DIR="${_mars_shared}")

# Every public header compiles on its own, with strict warnings, no exceptions and no RTTI, and
# the templates are instantiated for float and double (test/headers/exercise.cpp).
set(MARS_STRICT_FLAGS -Wall -Wextra -Wpedantic -Werror -fno-exceptions -fno-rtti)
file(GLOB_RECURSE MARS_PUBLIC_HEADERS RELATIVE ${PROJECT_SOURCE_DIR}/include
     CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/include/mars/*.hpp)
# MARS_TEST_EACH_HEADER=OFF keeps only the instantiation test (the cross builds: whether a header
# stands alone does not depend on the target CPU).
option(MARS_TEST_EACH_HEADER "Compile every public header on its own in test_headers_standalone" ON)
set(MARS_HEADER_TUS)
if(MARS_TEST_EACH_HEADER)
foreach(header ${MARS_PUBLIC_HEADERS})
  if(header MATCHES "^mars/io" AND NOT TARGET mars::io)
    continue()  # needs nlohmann-json
  endif()
  string(MAKE_C_IDENTIFIER ${header} id)
  set(tu ${CMAKE_CURRENT_BINARY_DIR}/headers/${id}.cpp)
  file(CONFIGURE OUTPUT ${tu} CONTENT "#include <${header}>\n#include <${header}>  // include guard\n")
  list(APPEND MARS_HEADER_TUS ${tu})
endforeach()
endif()
add_executable(test_headers_standalone headers/exercise.cpp ${MARS_HEADER_TUS})
target_link_libraries(test_headers_standalone PRIVATE mars::mars)
if(TARGET mars::io)  # mars/io/*.hpp (nlohmann-json), also without exceptions
  target_link_libraries(test_headers_standalone PRIVATE mars::io)
endif()
target_compile_options(test_headers_standalone PRIVATE ${MARS_STRICT_FLAGS})
add_test(NAME headers_standalone_no_exceptions COMMAND test_headers_standalone)
set_tests_properties(headers_standalone_no_exceptions PROPERTIES LABELS unit)

# A model or detector with a wrong signature fails with the contract's message.
if(NOT CMAKE_CROSSCOMPILING)
  add_subdirectory(compile_fail)
endif()

# Install into a temporary prefix, then build and run a separate consumer project.
if(NOT CMAKE_CROSSCOMPILING)
add_test(NAME install_and_consume
  COMMAND ${CMAKE_COMMAND}
    -DMARS_BINARY_DIR=${PROJECT_BINARY_DIR}
    -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_check
    -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
set_tests_properties(install_and_consume PROPERTIES TIMEOUT 300 LABELS integration)
endif()

mars_add_gtest(test_estimation estimation/test_resilient.cpp estimation/test_consistency.cpp
               estimation/test_jacobians.cpp estimation/test_ekf.cpp estimation/test_robustness.cpp
               estimation/test_standard.cpp estimation/test_block_structure.cpp
               estimation/test_reference_rse.cpp estimation/test_kernel_choice.cpp
               estimation/test_delayed_horizon.cpp estimation/test_heading_vote.cpp)
target_link_libraries(test_estimation PRIVATE mars::sim)
# GCC 12 false positive inside Eigen's AutoDiffScalar destructor (dynamic derivative vectors)
set_source_files_properties(estimation/test_jacobians.cpp PROPERTIES
  COMPILE_OPTIONS "$<$<CXX_COMPILER_ID:GNU>:-Wno-use-after-free>")

# The size-optimised build (MARS_COMPACT=1: run-time-dimension EKF kernels) passes the kernel-level
# suites: the EKF, the block-structure checks against the dense products, and the bad-input and
# one-hour robustness runs; CTest names carry the prefix "compact.". The estimator-level accuracy
# suites (test_standard, test_resilient) are not repeated: KernelChoice.* runs both kernels side by
# side in one program and checks the same estimates and covariances to rounding for the standard
# estimator and both resilient models (it also runs in the sanitizer build). MARS_TEST_COMPACT=OFF
# leaves this suite out (test/run.sh's sanitizer build; the compact firmware runs on the Cortex-M7).
option(MARS_TEST_COMPACT "Build test_estimation_compact (the kernel-level suites on the compact kernels)" ON)
if(MARS_TEST_COMPACT)
mars_add_gtest(test_estimation_compact PREFIX compact. estimation/test_ekf.cpp estimation/test_block_structure.cpp
               estimation/test_robustness.cpp)
target_link_libraries(test_estimation_compact PRIVATE mars::sim)
target_compile_definitions(test_estimation_compact PRIVATE MARS_COMPACT=1)
endif()

if(MARS_TEST_SIM)
  mars_add_gtest(test_sim sim/test_attacks.cpp sim/test_plant.cpp sim/test_closed_loop.cpp)
  target_link_libraries(test_sim PRIVATE mars::sim)
endif()

mars_add_gtest(test_detection detection/test_detectors.cpp recovery/test_policy.cpp)
mars_add_gtest(test_pipeline pipeline/test_mars_closed_loop.cpp pipeline/test_dae.cpp pipeline/test_external_estimator.cpp
               pipeline/test_point_detectors.cpp pipeline/test_custom_measurement.cpp pipeline/test_magnetometer.cpp
               pipeline/test_tachometer_lag.cpp pipeline/test_imu_position.cpp)
target_link_libraries(test_pipeline PRIVATE mars::sim)

# The evaluation campaign's quick protocol runs and its headline claims hold (summary.json).
# MARS_CAMPAIGN_TEST_SHARD=K/N runs only that shard of it, and registers neither the claims nor
# the shard/merge check, which need the whole protocol (test/run.sh: the sanitizer build, where
# a trial runs about 12x slower).
set(MARS_CAMPAIGN_TEST_SHARD "" CACHE STRING "Run only this shard (K/N) of the quick campaign in campaign_quick")
if(TARGET mars_campaign)
  set(_shard)
  if(MARS_CAMPAIGN_TEST_SHARD)
    set(_shard --shard ${MARS_CAMPAIGN_TEST_SHARD})
  endif()
  add_test(NAME campaign_quick COMMAND mars_campaign --quick ${_shard} --out ${CMAKE_CURRENT_BINARY_DIR}/campaign_quick)
  set_tests_properties(campaign_quick PROPERTIES TIMEOUT 900 FIXTURES_SETUP campaign LABELS campaign)
endif()
if(TARGET mars_campaign AND NOT MARS_CAMPAIGN_TEST_SHARD)
  add_test(NAME campaign_quick_claims COMMAND ${CMAKE_COMMAND}
    -DSUMMARY=${CMAKE_CURRENT_BINARY_DIR}/campaign_quick/summary.json -P ${CMAKE_CURRENT_SOURCE_DIR}/campaign/check_summary.cmake)
  set_tests_properties(campaign_quick_claims PROPERTIES FIXTURES_REQUIRED campaign LABELS campaign)

  # Sharding: two shards merged give the same summary.json as one run.
  set(_c ${CMAKE_CURRENT_BINARY_DIR})
  add_test(NAME campaign_shards COMMAND sh -c
    "$<TARGET_FILE:mars_campaign> --quick --shard 1/2 --out ${_c}/shard1 && \
     $<TARGET_FILE:mars_campaign> --quick --shard 2/2 --out ${_c}/shard2 && \
     $<TARGET_FILE:mars_campaign> --quick --merge ${_c}/shard1,${_c}/shard2 --out ${_c}/merged && \
     ${CMAKE_COMMAND} -E compare_files ${_c}/merged/summary.json ${_c}/campaign_quick/summary.json")
  set_tests_properties(campaign_shards PROPERTIES TIMEOUT 900 FIXTURES_REQUIRED campaign LABELS campaign)
endif()

# mars-identify: readers (no Ceres), fit, command line, fuzz replays.
if(TARGET mars_identify_fit)
  get_filename_component(MARS_SHARED_DIR ${PROJECT_SOURCE_DIR}/../shared ABSOLUTE)
  mars_add_gtest(test_identify_readers identify/test_readers.cpp)
  target_link_libraries(test_identify_readers PRIVATE mars_identify_io)
  # GCC 12 false positive in libstdc++'s vector::insert into an empty vector (memmove from null, length 0)
  target_compile_options(test_identify_readers PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-nonnull>)
  mars_add_gtest(test_identify_fit identify/test_fit.cpp)
  target_link_libraries(test_identify_fit PRIVATE mars_identify_fit mars_replay mars::sim)
  foreach(t test_identify_readers test_identify_fit)
    target_compile_definitions(${t} PRIVATE MARS_SOURCE_DIR="${PROJECT_SOURCE_DIR}" MARS_SHARED_DIR="${MARS_SHARED_DIR}")
  endforeach()

  foreach(target ulog csv json)
    add_test(NAME fuzz_replay_${target} COMMAND mars_fuzz_replay_${target} --mutations 4000)
    set_tests_properties(fuzz_replay_${target} PROPERTIES LABELS identify)
  endforeach()

  if(TARGET mars_sim_trial)
    set(_d ${CMAKE_CURRENT_BINARY_DIR}/identify_cli)
    # the whole tool: simulate an identification flight, fit it, files in place
    add_test(NAME identify_cli_sim COMMAND sh -c
      "rm -rf ${_d} && mkdir -p ${_d} && \
       $<TARGET_FILE:mars_sim_trial> --mission ident --seconds 90 --log ${_d}/ident.csv > /dev/null && \
       $<TARGET_FILE:mars-identify> ${_d}/ident.csv --out ${_d}/x500.json --no-plot > ${_d}/stdout.txt && \
       test -s ${_d}/x500.json && test -s ${_d}/x500_report/report.md && test -s ${_d}/x500_report/fit_series.csv")
    # bad input: exit status 1, a message naming the problem, no output file
    add_test(NAME identify_cli_bad_input COMMAND sh -c
      "mkdir -p ${_d} && printf 'ULog\\001\\022\\065\\001' > ${_d}/bad.ulg && \
       rm -f ${_d}/bad.json && \
       { $<TARGET_FILE:mars-identify> ${_d}/bad.ulg --out ${_d}/bad.json 2> ${_d}/bad.err; test $? -eq 1; } && \
       grep -q 'too short' ${_d}/bad.err && test ! -e ${_d}/bad.json && \
       { $<TARGET_FILE:mars-identify> ${_d}/missing.csv --out ${_d}/bad.json 2> ${_d}/bad.err; test $? -eq 1; } && \
       grep -q 'cannot open' ${_d}/bad.err && test ! -e ${_d}/bad.json && \
       { $<TARGET_FILE:mars-identify> ${_d}/x.csv --model bogus; test $? -eq 2; }")
    # mars-replay over the simulated flight with its own fit: report and per-tick CSV, and an
    # injected AR-DoS is alarmed (the latency column is a number, not "not detected")
    add_test(NAME identify_cli_replay_sim COMMAND sh -c
      "rm -rf ${_d}/replay ${_d}/replay_attack && \
       $<TARGET_FILE:mars-replay> ${_d}/ident.csv --coefficients ${_d}/x500.json --out ${_d}/replay > /dev/null && \
       test -s ${_d}/replay/report.md && test $(wc -l < ${_d}/replay/replay_1.csv) -gt 10000 && \
       $<TARGET_FILE:mars-replay> ${_d}/ident.csv --coefficients ${_d}/x500.json --out ${_d}/replay_attack \
         --inject ar-dos --inject-at 20 > ${_d}/replay_attack.txt && \
       grep -q 'alarm latency' ${_d}/replay_attack.txt && ! grep -q 'not detected' ${_d}/replay_attack.txt && \
       { $<TARGET_FILE:mars-replay> ${_d}/ident.csv --coefficients ${_d}/missing.json 2> ${_d}/replay.err; test $? -eq 1; } && \
       grep -q 'cannot open' ${_d}/replay.err && \
       awk -F, -v OFS=, 'NR == 2500 { $18 = \"nan\" } NR <= 5000' ${_d}/ident.csv > ${_d}/nan.csv && \
       { $<TARGET_FILE:mars-replay> ${_d}/nan.csv --coefficients ${_d}/x500.json --out ${_d}/replay_nan 2> ${_d}/nan.err; \
         test $? -eq 1; } && grep -q -- '--drop-bad-rows' ${_d}/nan.err && \
       $<TARGET_FILE:mars-replay> ${_d}/nan.csv --coefficients ${_d}/x500.json --out ${_d}/replay_nan --drop-bad-rows \
         2> ${_d}/nan.err > /dev/null && grep -q 'dropped 1 rows' ${_d}/nan.err")
    set_tests_properties(identify_cli_replay_sim PROPERTIES FIXTURES_REQUIRED identify_log LABELS identify)
    set_tests_properties(identify_cli_sim PROPERTIES FIXTURES_SETUP identify_log)
    set_tests_properties(identify_cli_bad_input PROPERTIES FIXTURES_REQUIRED identify_log)
    # hostile input (issue 21): each case exits 1 naming the problem, leaves no file, runs no command,
    # and stays under 1 GiB of address space (not under the sanitizers, which reserve terabytes)
    if(CMAKE_CXX_FLAGS MATCHES "sanitize")
      set(_memory_limit --no-memory-limit)
    endif()
    add_test(NAME identify_cli_hostile COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/identify/hostile_cli.sh
      $<TARGET_FILE:mars-identify> ${_d}/ident.csv ${CMAKE_CURRENT_BINARY_DIR}/identify_hostile ${_memory_limit})
    set_tests_properties(identify_cli_hostile PROPERTIES FIXTURES_REQUIRED identify_log)
    # the real-flight commands of docs/identify.md on the shared flights (skipped when absent)
    add_test(NAME identify_cli_real_flights COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/identify/real_flights_cli.sh
      $<TARGET_FILE:mars-identify> ${PROJECT_SOURCE_DIR} ${MARS_SHARED_DIR} ${CMAKE_CURRENT_BINARY_DIR}/identify_real)
    set_tests_properties(identify_cli_real_flights PROPERTIES SKIP_RETURN_CODE 77)
    set_tests_properties(identify_cli_sim identify_cli_bad_input identify_cli_hostile identify_cli_real_flights
      PROPERTIES LABELS identify)
  endif()
endif()
