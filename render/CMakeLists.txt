# Worlds -> images: Embree BVH, textures, camera rays, depth, true optic flow.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
wallflow_library(render SOURCES ${sources}
  PUBLIC_DEPS wallflow::vision Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE_DEPS embree TBB::tbb)
