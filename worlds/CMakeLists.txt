# Scene descriptions and built-in worlds; loads meshes (assimp) and YAML scenes.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
wallflow_library(worlds SOURCES ${sources}
  PUBLIC_DEPS wallflow::render
  PRIVATE_DEPS assimp::assimp yaml-cpp fmt::fmt)
