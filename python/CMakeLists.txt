# The Python module `wallflow` (pybind11, numpy arrays) over the libraries, built
# into build/python/: PYTHONPATH=build/python /usr/bin/python3 -c 'import wallflow'.
# `sim` runs the command line's own `wallflow sim` (apps/cli/cmd_sim*.cpp) in the
# process, so that its keywords are the command line's options.
pybind11_add_module(wallflow_python MODULE NO_EXTRAS
  module.cpp
  arrays.cpp
  world_render.cpp
  control_bindings.cpp
  sim_bindings.cpp
  ${PROJECT_SOURCE_DIR}/apps/cli/cmd_sim.cpp
  ${PROJECT_SOURCE_DIR}/apps/cli/cmd_sim3d.cpp)
set_target_properties(wallflow_python PROPERTIES
  OUTPUT_NAME wallflow
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_link_libraries(wallflow_python PRIVATE wallflow::wallflow wallflow::cli wallflow_warnings)
