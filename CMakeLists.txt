cmake_minimum_required(VERSION 3.20)
project(mars VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Model-based anomaly detection and recovery for multirotor IMU attacks")

if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(MARS_TOP_LEVEL ON)
else()
  set(MARS_TOP_LEVEL OFF)
endif()

option(MARS_BUILD_TESTS "Build the mars unit tests" ${MARS_TOP_LEVEL})
option(MARS_BUILD_EXAMPLES "Build the mars examples" ${MARS_TOP_LEVEL})
option(MARS_BUILD_BENCHMARKS "Build the mars benchmarks (Google Benchmark)" ${MARS_TOP_LEVEL})
option(MARS_BUILD_IDENTIFY "Build mars-identify (needs Ceres)" ${MARS_TOP_LEVEL})

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_library(mars INTERFACE)
add_library(mars::mars ALIAS mars)
target_include_directories(mars INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(mars INTERFACE cxx_std_17)
target_link_libraries(mars INTERFACE Eigen3::Eigen)

# Bare metal (cmake/toolchains/cortex-m7.cmake): the core and the firmware benchmark only.
if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  enable_testing()
  add_subdirectory(bench/firmware)
  return()
endif()

# The simulator (include/mars/sim): header-only, uses the core; not part of mars.hpp.
add_library(mars_sim INTERFACE)
add_library(mars::sim ALIAS mars_sim)
set_target_properties(mars_sim PROPERTIES EXPORT_NAME sim)
target_link_libraries(mars_sim INTERFACE mars)

# The file I/O component (include/mars/io: JSON coefficient files) through nlohmann-json; not part
# of the core, which includes only Eigen and the standard library.
find_package(nlohmann_json 3 QUIET)
if(nlohmann_json_FOUND)
  add_library(mars_io INTERFACE)
  add_library(mars::io ALIAS mars_io)
  set_target_properties(mars_io PROPERTIES EXPORT_NAME io)
  target_link_libraries(mars_io INTERFACE mars nlohmann_json::nlohmann_json)
  set(MARS_IO_TARGET mars_io)
endif()

# ---- install and package config -------------------------------------------
set(MARS_CMAKE_DIR ${CMAKE_INSTALL_DATADIR}/mars/cmake)
install(DIRECTORY include/mars DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS mars mars_sim ${MARS_IO_TARGET} EXPORT marsTargets)
install(EXPORT marsTargets NAMESPACE mars:: DESTINATION ${MARS_CMAKE_DIR})
configure_package_config_file(cmake/marsConfig.cmake.in
  ${PROJECT_BINARY_DIR}/marsConfig.cmake INSTALL_DESTINATION ${MARS_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/marsConfigVersion.cmake
  COMPATIBILITY SameMajorVersion ARCH_INDEPENDENT)
install(FILES ${PROJECT_BINARY_DIR}/marsConfig.cmake ${PROJECT_BINARY_DIR}/marsConfigVersion.cmake
  DESTINATION ${MARS_CMAKE_DIR})

if(MARS_BUILD_TESTS)
  enable_testing()  # before examples/ and identify/, which register tests
endif()
if(MARS_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(MARS_BUILD_IDENTIFY)
  add_subdirectory(identify)
endif()
if(MARS_BUILD_TESTS)
  add_subdirectory(test)
endif()
if(MARS_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

# ---- source format (.clang-format; clang-format -i on the files to fix) ------
find_program(MARS_CLANG_FORMAT NAMES clang-format-14 clang-format)
if(MARS_BUILD_TESTS AND MARS_CLANG_FORMAT)
  file(GLOB_RECURSE _mars_sources CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}
       ${PROJECT_SOURCE_DIR}/include/*.hpp ${PROJECT_SOURCE_DIR}/examples/*.hpp ${PROJECT_SOURCE_DIR}/examples/*.cpp
       ${PROJECT_SOURCE_DIR}/identify/*.hpp ${PROJECT_SOURCE_DIR}/identify/*.cpp ${PROJECT_SOURCE_DIR}/bench/*.hpp
       ${PROJECT_SOURCE_DIR}/bench/*.cpp ${PROJECT_SOURCE_DIR}/test/*.hpp ${PROJECT_SOURCE_DIR}/test/*.cpp)
  add_test(NAME clang_format COMMAND ${MARS_CLANG_FORMAT} --dry-run -Werror ${_mars_sources}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(clang_format PROPERTIES LABELS unit)
endif()

# ---- API reference (Doxygen, warnings are errors) ----------------------------
find_package(Doxygen QUIET)
option(MARS_BUILD_DOCS "Add the mars_docs target (Doxygen API reference)" ${DOXYGEN_FOUND})
if(MARS_BUILD_DOCS AND DOXYGEN_FOUND)
  set(MARS_DOCS_OUTPUT ${PROJECT_BINARY_DIR}/docs/api)
  configure_file(docs/api/Doxyfile.in ${PROJECT_BINARY_DIR}/docs/Doxyfile @ONLY)
  add_custom_target(mars_docs COMMAND Doxygen::doxygen ${PROJECT_BINARY_DIR}/docs/Doxyfile
    WORKING_DIRECTORY ${PROJECT_BINARY_DIR} COMMENT "Doxygen API reference in ${MARS_DOCS_OUTPUT}/html")
  # the host's doxygen by path (a target would run under CMAKE_CROSSCOMPILING_EMULATOR); the
  # reference does not depend on the target CPU, so cross builds leave it out
  if(MARS_BUILD_TESTS AND NOT CMAKE_CROSSCOMPILING)
    add_test(NAME api_reference COMMAND ${DOXYGEN_EXECUTABLE} ${PROJECT_BINARY_DIR}/docs/Doxyfile
      WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
    set_tests_properties(api_reference PROPERTIES LABELS "docs;unit")
  endif()
endif()
