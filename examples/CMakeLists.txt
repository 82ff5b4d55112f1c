# MARS_BUILD_DEMOS / MARS_BUILD_CAMPAIGN OFF leave only mars_sim_trial (the identification
# tests' log source): test/run.sh's sanitizer build, where each of them costs a minute to compile
# and repeats code paths the unit tests run.
option(MARS_BUILD_DEMOS "Build the demos (attack demo, autopilot callbacks, hover wrench table)" ON)
option(MARS_BUILD_CAMPAIGN "Build mars-campaign, the evaluation campaign" ON)

find_package(CLI11 2 REQUIRED CONFIG)  # command lines (Debian libcli11-dev)
find_package(nlohmann_json 3 REQUIRED)  # the campaign's summary.json

add_executable(mars_sim_trial sim_trial.cpp)
target_link_libraries(mars_sim_trial PRIVATE mars::sim CLI11::CLI11)
target_compile_options(mars_sim_trial PRIVATE -Wall -Wextra)

if(MARS_BUILD_DEMOS)
  add_executable(mars_hover_wrench hover_wrench.cpp)
  target_link_libraries(mars_hover_wrench PRIVATE mars::mars)
  add_executable(mars_autopilot_callbacks autopilot_callbacks.cpp)
  target_link_libraries(mars_autopilot_callbacks PRIVATE mars::sim)
  add_executable(mars_attack_demo attack_demo.cpp)
  target_link_libraries(mars_attack_demo PRIVATE mars::sim)
  add_executable(mars_custom_measurement custom_measurement.cpp)
  target_link_libraries(mars_custom_measurement PRIVATE mars::sim)
  # The demos run as tests (exit status 1 when their claims fail): the attack demo's MARS
  # column, the callbacks example's recovery, the wrench signs, the barometer's altitude bound.
  foreach(example attack_demo autopilot_callbacks hover_wrench custom_measurement)
    target_compile_options(mars_${example} PRIVATE -Wall -Wextra)
    if(MARS_BUILD_TESTS)
      add_test(NAME example_${example} COMMAND mars_${example})
      set_tests_properties(example_${example} PROPERTIES LABELS integration)
    endif()
  endforeach()
endif()

if(MARS_BUILD_CAMPAIGN)
  find_package(Threads REQUIRED)
  add_executable(mars_campaign campaign/main.cpp)
  target_link_libraries(mars_campaign PRIVATE mars::sim mars::io CLI11::CLI11 Threads::Threads)
  target_compile_options(mars_campaign PRIVATE -Wall -Wextra)
  install(TARGETS mars_campaign RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} RENAME mars-campaign)
endif()
