add_executable(mars_hover_wrench hover_wrench.cpp)
target_link_libraries(mars_hover_wrench PRIVATE mars::mars)
target_compile_options(mars_hover_wrench PRIVATE -Wall -Wextra)

add_executable(mars_sim_trial sim_trial.cpp)
target_link_libraries(mars_sim_trial PRIVATE mars::sim)
target_compile_options(mars_sim_trial PRIVATE -Wall -Wextra)
