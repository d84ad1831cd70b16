# The paper's mathematics and the vehicle models. Eigen only.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
wallflow_library(control SOURCES ${sources} PUBLIC_DEPS Eigen3::Eigen)
