# The C++ programs behind the figures and numbers of docs/ (paper-3d.md): one
# executable per *.cpp here, linked against the libraries, built into bin/ when
# WALLFLOW_DOC_SCRIPTS is on. The shell scripts beside them configure, build and run
# them (docs/scripts/paper3d.sh, paper3d_flights.sh).
file(GLOB programs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${programs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE wallflow::run wallflow_warnings wallflow_build_flags)
endforeach()
