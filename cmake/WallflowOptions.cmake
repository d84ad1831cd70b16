# Warnings and sanitizers as INTERFACE targets, linked PRIVATE by every wallflow target.
add_library(wallflow_warnings INTERFACE)
# -Wshadow=local is GCC's (clang, which builds the fuzz targets, has no such option).
target_compile_options(wallflow_warnings INTERFACE -Wall -Wextra -Wpedantic
  $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local>)
set_target_properties(wallflow_warnings PROPERTIES EXPORT_NAME warnings)

add_library(wallflow_build_flags INTERFACE)
if(WALLFLOW_NATIVE)
  target_compile_options(wallflow_build_flags INTERFACE -march=native)
endif()
if(WALLFLOW_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "WALLFLOW_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++-14)")
  endif()
  # Coverage instrumentation for libFuzzer in every wallflow object; the fuzz
  # executables add -fsanitize=fuzzer (its main) at link time. The sanitizers
  # beside it: ASan and UBSan unless set (UBSan alone for a long run of a target
  # whose time goes into fork(), which ASan's shadow memory makes slow).
  set(WALLFLOW_FUZZ_SANITIZERS "address,undefined" CACHE STRING
      "Sanitizers of the fuzz build, as -fsanitize= takes them")
  target_compile_options(wallflow_build_flags INTERFACE
    -fsanitize=fuzzer-no-link,${WALLFLOW_FUZZ_SANITIZERS} -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  target_link_options(wallflow_build_flags INTERFACE -fsanitize=${WALLFLOW_FUZZ_SANITIZERS})
elseif(WALLFLOW_SANITIZERS)
  target_compile_options(wallflow_build_flags INTERFACE
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(wallflow_build_flags INTERFACE -fsanitize=address,undefined)
endif()
set_target_properties(wallflow_build_flags PROPERTIES EXPORT_NAME build_flags)
# Linked by the installed static libraries, so part of the package too (the
# warnings only as a LINK_ONLY entry: they never reach a consumer's compiler).
install(TARGETS wallflow_warnings wallflow_build_flags EXPORT wallflowTargets)

# The libraries that `cmake --install` installs, with their headers, as the CMake
# package wallflow (cmake/WallflowPackage.cmake): wallflow::control, ... and
# wallflow::wallflow, all of them. io, run and cli stay inside the command line.
set(WALLFLOW_PACKAGE_LIBRARIES control vision render worlds sim)
include(GNUInstallDirs)

# wallflow_library(NAME SOURCES... PUBLIC_DEPS ... PRIVATE_DEPS ...)
# Defines wallflow_NAME with alias wallflow::NAME, includes from the repository root
# (installed: from include/wallflow, so "control/x.h" works the same in both).
# A library of WALLFLOW_PACKAGE_LIBRARIES is installed with the headers of its folder.
function(wallflow_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(includes $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
               $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/wallflow>)
  if(NOT ARG_SOURCES)  # header-only so far
    add_library(wallflow_${name} INTERFACE)
    target_include_directories(wallflow_${name} INTERFACE ${includes})
    target_link_libraries(wallflow_${name} INTERFACE ${ARG_PUBLIC_DEPS} wallflow_build_flags)
  else()
    add_library(wallflow_${name} STATIC ${ARG_SOURCES})
    target_include_directories(wallflow_${name} PUBLIC ${includes})
    target_link_libraries(wallflow_${name}
      PUBLIC ${ARG_PUBLIC_DEPS} wallflow_build_flags
      PRIVATE ${ARG_PRIVATE_DEPS} wallflow_warnings)
  endif()
  add_library(wallflow::${name} ALIAS wallflow_${name})
  set_target_properties(wallflow_${name} PROPERTIES EXPORT_NAME ${name})
  if(name IN_LIST WALLFLOW_PACKAGE_LIBRARIES)
    install(TARGETS wallflow_${name} EXPORT wallflowTargets
      ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
    # The folder's headers, at the same path below include/wallflow as below the root.
    file(RELATIVE_PATH folder ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
    if(ARG_SOURCES)
      list(GET ARG_SOURCES 0 first)
      get_filename_component(dir ${first} DIRECTORY)
      file(RELATIVE_PATH folder ${PROJECT_SOURCE_DIR} ${dir})
    endif()
    install(DIRECTORY ${PROJECT_SOURCE_DIR}/${folder}/
      DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/wallflow/${folder}
      FILES_MATCHING PATTERN "*.h")
  endif()
endfunction()

# wallflow_test(NAME SOURCES... LIBS ...): one GoogleTest executable, discovered by ctest.
# Tests run from the repository root so that data/ paths are stable.
function(wallflow_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main
    wallflow_warnings wallflow_build_flags)
  target_compile_definitions(${name} PRIVATE
    WALLFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    WALLFLOW_BINARY_DIR="${PROJECT_BINARY_DIR}")
  set(labels unit)
  if(ARG_LABELS)
    set(labels ${ARG_LABELS})
  endif()
  gtest_discover_tests(${name} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    PROPERTIES LABELS "${labels}" DISCOVERY_TIMEOUT 60)
endfunction()
