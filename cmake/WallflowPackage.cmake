# The installed CMake package: `cmake --install build --prefix P` puts the
# libraries of WALLFLOW_PACKAGE_LIBRARIES (installed where wallflow_library
# defines them) under P/lib, their headers under P/include/wallflow/, the
# umbrella header <wallflow/wallflow.h> and P/lib/cmake/wallflow/ with
# wallflowConfig.cmake, so that a consumer writes
#
#     find_package(wallflow 0.1 REQUIRED)
#     target_link_libraries(app PRIVATE wallflow::wallflow)   # or wallflow::control, ...
#
# Included by the top CMakeLists.txt after every library is defined.
include(CMakePackageConfigHelpers)

# <wallflow/wallflow.h>: wallflow::version() and every public header of the package.
set(umbrella_includes "")
foreach(lib ${WALLFLOW_PACKAGE_LIBRARIES})
  get_target_property(lib_sources wallflow_${lib} SOURCES)
  list(GET lib_sources 0 first)
  get_filename_component(dir ${first} DIRECTORY)
  file(GLOB headers CONFIGURE_DEPENDS ${dir}/*.h)
  foreach(h ${headers})
    file(RELATIVE_PATH rel ${PROJECT_SOURCE_DIR} ${h})
    string(APPEND umbrella_includes "#include \"${rel}\"\n")
  endforeach()
endforeach()
set(WALLFLOW_UMBRELLA_INCLUDES "${umbrella_includes}")
configure_file(${PROJECT_SOURCE_DIR}/cmake/wallflow.h.in
  ${PROJECT_BINARY_DIR}/include/wallflow/wallflow.h @ONLY)

add_library(wallflow_wallflow INTERFACE)
add_library(wallflow::wallflow ALIAS wallflow_wallflow)
set_target_properties(wallflow_wallflow PROPERTIES EXPORT_NAME wallflow)
target_include_directories(wallflow_wallflow INTERFACE
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
foreach(lib ${WALLFLOW_PACKAGE_LIBRARIES})
  target_link_libraries(wallflow_wallflow INTERFACE wallflow::${lib})
endforeach()
install(TARGETS wallflow_wallflow EXPORT wallflowTargets)
install(FILES ${PROJECT_BINARY_DIR}/include/wallflow/wallflow.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/wallflow)

set(config_dir ${CMAKE_INSTALL_LIBDIR}/cmake/wallflow)
install(EXPORT wallflowTargets NAMESPACE wallflow:: DESTINATION ${config_dir})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/wallflowConfig.cmake.in
  ${PROJECT_BINARY_DIR}/wallflowConfig.cmake INSTALL_DESTINATION ${config_dir})
# 0.x: a minor version may change the API, so only the same minor is compatible.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/wallflowConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/wallflowConfig.cmake
  ${PROJECT_BINARY_DIR}/wallflowConfigVersion.cmake DESTINATION ${config_dir})
