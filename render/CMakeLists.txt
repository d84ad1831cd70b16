# Worlds -> images: Embree BVH, textures, camera rays, depth, true optic flow.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
wallflow_library(render SOURCES ${sources}
  PUBLIC_DEPS wallflow::vision Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE_DEPS embree TBB::tbb)
# No errno from libm and no FP-exception side effects (render/ reads neither):
# lets the compiler vectorise the loops that call std::sqrt and select between
# results (the panoramic true flow). Values and bits are unchanged by these flags.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(wallflow_render PRIVATE -fno-math-errno -fno-trapping-math)
endif()
