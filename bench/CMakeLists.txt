# Google Benchmark microbenchmarks of every per-step function (float and double) and a
# dynamic-size reference RSE for the side-by-side speed-up.
find_package(benchmark REQUIRED)
add_executable(mars_bench bench_mars.cpp)
target_link_libraries(mars_bench PRIVATE mars::mars benchmark::benchmark)
target_compile_options(mars_bench PRIVATE -Wall -Wextra)
if(MARS_BUILD_TESTS)
  # keeps the benchmark binary from rotting: it must run (briefly), exit cleanly and report no
  # error (a benchmark whose estimator refuses a call stops with SkipWithError; Google Benchmark
  # still exits 0, so its "ERROR OCCURRED" line is what fails the test)
  add_test(NAME bench_smoke COMMAND sh -c
    "$<TARGET_FILE:mars_bench> --benchmark_min_time=0.01 > bench_smoke.txt 2>&1 && ! grep -q 'ERROR OCCURRED' bench_smoke.txt")
endif()
add_subdirectory(firmware)
