add_executable(mars_hover_wrench hover_wrench.cpp)
target_link_libraries(mars_hover_wrench PRIVATE mars::mars)
target_compile_options(mars_hover_wrench PRIVATE -Wall -Wextra)
