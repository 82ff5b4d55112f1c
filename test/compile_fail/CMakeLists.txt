# Contracts fail to compile with the concept's one-line message (mars/concepts.hpp): each file
# here must fail, and the compiler's output must contain the message (PASS_REGULAR_EXPRESSION).
set(_mars_eigen "$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>")
function(mars_compile_fail name regex)
  add_test(NAME compile_fail.${name}
    COMMAND ${CMAKE_CXX_COMPILER} -std=c++17 -fsyntax-only -I${PROJECT_SOURCE_DIR}/include
            "$<$<BOOL:${_mars_eigen}>:-I$<JOIN:${_mars_eigen},;-I>>" ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp
    COMMAND_EXPAND_LISTS)
  set_tests_properties(compile_fail.${name} PROPERTIES PASS_REGULAR_EXPRESSION "${regex}" LABELS unit)
endfunction()
mars_compile_fail(bad_detector "Point must meet the point-detector contract")
mars_compile_fail(bad_process "Process must meet the process-model contract")
mars_compile_fail(bad_measurement "Meas must be a measurement model of the resilient state")
mars_compile_fail(bad_blocks "kJacobianBlocks must be a valid BlockPattern<DoF/3>")
mars_compile_fail(bad_block_kind "kJacobianBlocks must be a valid BlockPattern<DoF/3>")
mars_compile_fail(bad_noise_blocks "kNoiseBlocks must be a valid, symmetric BlockPattern<DoF/3>")
mars_compile_fail(bad_standard "Standard must meet the standard-estimator contract")
