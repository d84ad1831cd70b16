# Worlds -> images: Embree BVH, textures, camera rays, depth, true optic flow.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
wallflow_library(render SOURCES ${sources}
  PUBLIC_DEPS wallflow::vision Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE_DEPS embree TBB::tbb)
# No errno from libm and no FP-exception side effects (render/ reads neither):
# lets the compiler vectorise the loops that call std::sqrt and select between
# results (the panoramic true flow). Values and bits are unchanged by these flags.
# No contraction of a product and a sum into one FMA (GCC's default is to
# contract where the target has FMA, which the AVX-512 kernels' target does):
# the SIMD kernels must round as the portable code does (render/simd.h).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(wallflow_render PRIVATE -fno-math-errno -fno-trapping-math -ffp-contract=off)
endif()
