# libFuzzer targets (WALLFLOW_FUZZ=ON, clang): every fuzz_*.cpp here becomes
# one executable, built with -fsanitize=fuzzer,address,undefined. A target
# names what it links on a line "// fuzz-link: LIB..." (one of the small
# libraries below, or any wallflow::NAME library, then built instrumented);
# the small libraries keep the fuzz build to the sources the loaders need.
# `./run fuzz [SECONDS]` builds and runs them on their corpora in corpus/NAME/.
set(root ${PROJECT_SOURCE_DIR})
function(fuzz_library name)
  add_library(${name} STATIC ${ARGN})
  target_include_directories(${name} PUBLIC ${root})
  target_link_libraries(${name} PUBLIC wallflow_build_flags Eigen3::Eigen ${OpenCV_LIBS}
    yaml-cpp fmt::fmt)
endfunction()
file(GLOB world_sources CONFIGURE_DEPENDS ${root}/worlds/*.cpp)
fuzz_library(fuzzlib_worlds ${world_sources} ${root}/render/mesh.cpp ${root}/render/image_io.cpp)
target_link_libraries(fuzzlib_worlds PUBLIC assimp::assimp)
# As the worlds library: its data folder, and no FMA contraction (worlds/CMakeLists.txt).
target_compile_definitions(fuzzlib_worlds PRIVATE
  $<TARGET_PROPERTY:wallflow_worlds,COMPILE_DEFINITIONS>)
target_compile_options(fuzzlib_worlds PRIVATE -ffp-contract=off)
fuzz_library(fuzzlib_vision ${root}/vision/camera_model.cpp ${root}/vision/calibration_file.cpp
  ${root}/vision/gyro_log.cpp)
file(GLOB parse_source ${root}/apps/*/parse.cpp)
fuzz_library(fuzzlib_parse ${parse_source})
file(GLOB config_source ${root}/apps/*/config.cpp)
fuzz_library(fuzzlib_config ${config_source})
target_link_libraries(fuzzlib_config PUBLIC CLI11::CLI11)

add_custom_target(fuzz)
file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${fuzz_sources})
  get_filename_component(name ${src} NAME_WE)
  file(STRINGS ${src} link_lines REGEX "^// fuzz-link:")
  set(libs)
  foreach(line ${link_lines})
    string(REGEX REPLACE "^// fuzz-link:[ ]*" "" line "${line}")
    separate_arguments(more UNIX_COMMAND "${line}")
    list(APPEND libs ${more})
  endforeach()
  if(NOT libs)
    message(FATAL_ERROR "${src}: no '// fuzz-link: LIB' line")
  endif()
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE ${libs} wallflow_build_flags)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(fuzz ${name})
endforeach()
