# Images -> flow samples: camera models, OpenCV dense flow, derotation, resampling.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
wallflow_library(vision SOURCES ${sources}
  PUBLIC_DEPS wallflow::control Eigen3::Eigen ${OpenCV_LIBS} yaml-cpp
  PRIVATE_DEPS TBB::tbb fmt::fmt)
