# A downstream project that uses an installed mars, as a user would.
cmake_minimum_required(VERSION 3.20)
project(mars_consumer LANGUAGES CXX)
find_package(mars 0.1 REQUIRED)
add_executable(app main.cpp)
target_link_libraries(app PRIVATE mars::mars)
