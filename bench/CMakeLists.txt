# Google Benchmark programs: one executable per *_bench.cpp, linked against everything.
file(GLOB benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(src ${benches})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE wallflow::run benchmark::benchmark embree
    wallflow_warnings wallflow_build_flags)
endforeach()

# Not a Google Benchmark: the single-plane flow accuracy table of docs/generalization.md.
add_executable(single_plane_flow single_plane_flow.cpp)
target_link_libraries(single_plane_flow PRIVATE wallflow::run wallflow_warnings wallflow_build_flags)
