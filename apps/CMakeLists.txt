# The closed-loop library (world + vehicle + sensor + controller + run outputs),
# driven by tests directly, and the thin `wallflow` command line over it.
file(GLOB loop_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/loop/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/io/*.cpp)
# FFmpeg's own libraries for `wallflow video` (apps/loop/video_reader.h says why
# not cv::VideoCapture); Debian's libopencv-dev already depends on them.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBAV REQUIRED IMPORTED_TARGET libavformat libavcodec libavutil libswscale)
wallflow_library(loop SOURCES ${loop_sources}
  PUBLIC_DEPS wallflow::control wallflow::vision wallflow::render wallflow::worlds
              nlohmann_json::nlohmann_json fmt::fmt yaml-cpp CLI11::CLI11
  PRIVATE_DEPS TBB::tbb PkgConfig::LIBAV)

# `wallflow video --camera auto` finds the shipped calibrations here
# (apps/loop/video_run.h: PickCamera; $WALLFLOW_DATA_DIR overrides).
target_compile_definitions(wallflow_loop PRIVATE WALLFLOW_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

file(GLOB cmd_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_executable(wallflow main.cpp ${cmd_sources})
target_link_libraries(wallflow PRIVATE wallflow::loop CLI11::CLI11 wallflow_warnings)
