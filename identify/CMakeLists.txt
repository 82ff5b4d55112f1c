# mars-identify: log readers (ULog, mapped CSV, simulation CSV), Ceres fit, report.
find_package(Ceres REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 2 REQUIRED CONFIG)
include(GNUInstallDirs)

# Readers and JSON need no Ceres: a separate library so that fuzzers and reader tests stay light.
add_library(mars_identify_io STATIC csv_reader.cpp ulog.cpp output_set.cpp inputs.cpp)
target_include_directories(mars_identify_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mars_identify_io PUBLIC mars::io)
target_compile_options(mars_identify_io PRIVATE -Wall -Wextra)

add_library(mars_identify_fit STATIC preprocess.cpp fit.cpp report.cpp)
target_link_libraries(mars_identify_fit PUBLIC mars_identify_io Ceres::ceres)
target_compile_options(mars_identify_fit PRIVATE -Wall -Wextra)

add_executable(mars-identify main.cpp)
target_link_libraries(mars-identify PRIVATE mars_identify_fit CLI11::CLI11)
target_compile_definitions(mars-identify PRIVATE
  MARS_IDENTIFY_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  MARS_IDENTIFY_DATA_DIR="${CMAKE_INSTALL_FULL_DATADIR}/mars")
target_compile_options(mars-identify PRIVATE -Wall -Wextra)

# mars-replay: the MARS pipeline offline over real logs (the same readers)
add_library(mars_replay STATIC replay_core.cpp)
target_link_libraries(mars_replay PUBLIC mars_identify_io mars::mars mars::sim)
target_compile_options(mars_replay PRIVATE -Wall -Wextra)
add_executable(mars-replay replay.cpp)
target_link_libraries(mars-replay PRIVATE mars_replay CLI11::CLI11)
target_compile_options(mars-replay PRIVATE -Wall -Wextra)

install(TARGETS mars-identify mars-replay RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES plot_fit.py DESTINATION ${CMAKE_INSTALL_DATADIR}/mars)
install(DIRECTORY mappings/ DESTINATION ${CMAKE_INSTALL_DATADIR}/mars/mappings)

# Fuzz targets (libFuzzer): built with Clang when MARS_BUILD_FUZZERS is on; every build also
# compiles them against a replay driver that runs a generated corpus (test/identify).
option(MARS_BUILD_FUZZERS "Build libFuzzer targets for the log readers (Clang)" OFF)
set(MARS_FUZZ_SECONDS 20 CACHE STRING "How long each libFuzzer CTest run lasts, s")
if(MARS_BUILD_FUZZERS)
  # coverage feedback from the readers themselves, not only from the fuzz entry points
  target_compile_options(mars_identify_io PRIVATE -fsanitize=fuzzer-no-link)
endif()
# the replay driver is the same for every target: compiled once
add_library(mars_fuzz_replay_main OBJECT fuzz/replay_main.cpp)
target_link_libraries(mars_fuzz_replay_main PRIVATE CLI11::CLI11)
foreach(target ulog csv json)
  add_executable(mars_fuzz_replay_${target} fuzz/fuzz_${target}.cpp $<TARGET_OBJECTS:mars_fuzz_replay_main>)
  target_link_libraries(mars_fuzz_replay_${target} PRIVATE mars_identify_io CLI11::CLI11)
  if(MARS_BUILD_FUZZERS)
    add_executable(mars_fuzz_${target} fuzz/fuzz_${target}.cpp)
    target_link_libraries(mars_fuzz_${target} PRIVATE mars_identify_io)
    target_compile_options(mars_fuzz_${target} PRIVATE -fsanitize=fuzzer)
    target_link_options(mars_fuzz_${target} PRIVATE -fsanitize=fuzzer)
    if(MARS_BUILD_TESTS)
      set(_corpus ${CMAKE_CURRENT_BINARY_DIR}/corpus_${target})
      add_test(NAME fuzz_${target} COMMAND sh -c
        "rm -rf ${_corpus} && mkdir -p ${_corpus} && \
         $<TARGET_FILE:mars_fuzz_replay_${target}> --write-seeds ${_corpus} && \
         $<TARGET_FILE:mars_fuzz_${target}> -max_total_time=${MARS_FUZZ_SECONDS} -seed=1 -max_len=8192 ${_corpus}")
    endif()
  endif()
endforeach()
