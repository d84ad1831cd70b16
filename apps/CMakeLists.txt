# Everything above the libraries, in layers (../shared/DESIGN.md), each its own target:
#   sim/  the closed-loop library: the rendered sensors, the 2D and 3D loops;
#         no CLI11, no FFmpeg (tests drive it directly)
#   io/   output staging, plots, video reading and writing, overlays, value parsing,
#         progress and the stop flag
#   run/  one runner per subcommand
#   cli/  argument parsing (CLI11), config files, main and the cmd_*.cpp subcommands
file(GLOB sim_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sim/*.cpp)
wallflow_library(sim SOURCES ${sim_sources}
  PUBLIC_DEPS wallflow::control wallflow::vision wallflow::render wallflow::worlds
  PRIVATE_DEPS fmt::fmt nlohmann_json::nlohmann_json TBB::tbb)

# FFmpeg's own libraries for video reading and writing (apps/io/video_reader.h says why
# not cv::VideoCapture); Debian's libopencv-dev already depends on them.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBAV REQUIRED IMPORTED_TARGET libavformat libavcodec libavutil libswscale)
file(GLOB io_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/io/*.cpp)
wallflow_library(io SOURCES ${io_sources}
  PUBLIC_DEPS wallflow::sim fmt::fmt nlohmann_json::nlohmann_json
  PRIVATE_DEPS PkgConfig::LIBAV)

file(GLOB run_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/run/*.cpp)
wallflow_library(run SOURCES ${run_sources}
  PUBLIC_DEPS wallflow::sim wallflow::io nlohmann_json::nlohmann_json fmt::fmt yaml-cpp
  PRIVATE_DEPS TBB::tbb)
# `wallflow video --camera auto` finds the shipped calibrations here
# (apps/run/video_run.h: PickCamera; $WALLFLOW_DATA_DIR overrides).
target_compile_definitions(wallflow_run PRIVATE WALLFLOW_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
list(FILTER cli_sources EXCLUDE REGEX "/(main|cmd_[a-z0-9_]+)\\.cpp$")
wallflow_library(cli SOURCES ${cli_sources}
  PUBLIC_DEPS wallflow::run CLI11::CLI11 yaml-cpp)

file(GLOB cmd_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/cmd_*.cpp)
add_executable(wallflow cli/main.cpp ${cmd_sources})
target_link_libraries(wallflow PRIVATE wallflow::cli wallflow_warnings)
