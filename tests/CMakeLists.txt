# One GoogleTest executable per *_test.cpp; the folder names the library it tests.
# Files named *_e2e_test.cpp drive the `wallflow` binary and carry the label e2e;
# *_slow_test.cpp carry the label slow (left out of the sanitizer run; they may drive
# the binary too); *_slurm_test.cpp
# the label slurm (they submit jobs to a Slurm scheduler and skip without one).
set(area_libs
  control wallflow::control
  vision  wallflow::vision
  render  wallflow::render
  worlds  wallflow::worlds
  apps    wallflow::cli)
list(LENGTH area_libs n)
math(EXPR last "${n} - 1")
foreach(i RANGE 0 ${last} 2)
  math(EXPR j "${i} + 1")
  list(GET area_libs ${i} area)
  list(GET area_libs ${j} lib)
  file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/*_test.cpp)
  foreach(src ${tests})
    get_filename_component(name ${src} NAME_WE)
    set(labels unit)
    if(name MATCHES "_e2e_test$")
      set(labels e2e)
    elseif(name MATCHES "_slow_test$")
      set(labels slow)
    elseif(name MATCHES "_slurm_test$")  # needs a Slurm scheduler (./run slurm-up)
      set(labels slurm)
    endif()
    wallflow_test(${area}_${name} SOURCES ${src} LIBS ${lib} GTest::gmock LABELS ${labels})
    if(labels STREQUAL "e2e" OR labels STREQUAL "slurm" OR labels STREQUAL "slow")
      add_dependencies(${area}_${name} wallflow)
      target_compile_definitions(${area}_${name} PRIVATE
        WALLFLOW_EXE="$<TARGET_FILE:wallflow>")
    endif()
  endforeach()
endforeach()

if(WALLFLOW_PYTHON)
  add_subdirectory(python)  # pytest of the Python module (label python)
endif()

# The installed CMake package: cmake --install into a fresh prefix, then the consumer
# project tests/package/ configured, built and run against it (label package). Not in
# sanitizer builds (the consumer would inherit their flags and runtime).
if(NOT WALLFLOW_SANITIZERS)
  add_test(NAME package_consumer
    COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
            -DWORK_DIR=${PROJECT_BINARY_DIR}/package_test -DEXPECTED_VERSION=${PROJECT_VERSION}
            -P ${PROJECT_SOURCE_DIR}/tests/package/run_consumer.cmake)
  set_tests_properties(package_consumer PROPERTIES LABELS package TIMEOUT 900)
endif()
