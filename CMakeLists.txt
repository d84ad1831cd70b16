cmake_minimum_required(VERSION 3.25)
project(wallflow VERSION 0.1.0 LANGUAGES CXX)

# One project; each top-level folder is one library target (see ../shared/DESIGN.md).
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Position-independent code everywhere: the Python module is a shared object
# that links the static libraries.
if(NOT DEFINED CMAKE_POSITION_INDEPENDENT_CODE)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(WALLFLOW_SANITIZERS "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(WALLFLOW_NATIVE "Compile with -march=native (off: numbers comparable across machines)" OFF)
option(WALLFLOW_BENCHMARKS "Build the Google Benchmark programs in bench/" ON)
option(WALLFLOW_FUZZ "Build the libFuzzer targets tests/fuzz/fuzz_*.cpp (clang; ASan + UBSan)" OFF)
include(CTest)  # provides BUILD_TESTING

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(WallflowOptions)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs video videoio optflow)
find_package(embree 3 REQUIRED)
find_package(assimp REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(fmt REQUIRED)
find_package(TBB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(control)
add_subdirectory(vision)
add_subdirectory(render)
add_subdirectory(worlds)
add_subdirectory(apps)
include(WallflowPackage)  # cmake --install: the libraries as the CMake package wallflow

if(WALLFLOW_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(WALLFLOW_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
