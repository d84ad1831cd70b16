# Scene descriptions and built-in worlds; loads meshes (assimp) and YAML scenes.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
wallflow_library(worlds SOURCES ${sources}
  PUBLIC_DEPS wallflow::render
  PRIVATE_DEPS assimp::assimp yaml-cpp fmt::fmt)
# The generated worlds crop photographs from data/ (override: $WALLFLOW_DATA_DIR).
target_compile_definitions(wallflow_worlds PRIVATE WALLFLOW_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
# No fused multiply-add contraction: generated worlds are the same bits on
# every target (GCC contracts by default where the target has FMA, e.g. arm64).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(wallflow_worlds PRIVATE -ffp-contract=off)
endif()
