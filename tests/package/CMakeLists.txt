# A consumer of the installed package, as a user's project would be: configured
# against CMAKE_PREFIX_PATH=<prefix of cmake --install>, never against the source
# tree. Driven by tests/package/run_consumer.cmake (ctest package_consumer).
cmake_minimum_required(VERSION 3.25)
project(wallflow_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(wallflow ${EXPECTED_VERSION} EXACT REQUIRED CONFIG)
foreach(target wallflow::control wallflow::vision wallflow::render wallflow::worlds wallflow::sim)
  if(NOT TARGET ${target})
    message(FATAL_ERROR "the package lacks ${target}")
  endif()
endforeach()

add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE wallflow::wallflow)
target_compile_definitions(consumer PRIVATE EXPECTED_VERSION="${EXPECTED_VERSION}")

# One library alone links too (its dependencies come with it).
add_executable(control_only control_only.cpp)
target_link_libraries(control_only PRIVATE wallflow::control)
