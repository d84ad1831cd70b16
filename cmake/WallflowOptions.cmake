# Warnings and sanitizers as INTERFACE targets, linked PRIVATE by every wallflow target.
add_library(wallflow_warnings INTERFACE)
target_compile_options(wallflow_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow=local)

add_library(wallflow_build_flags INTERFACE)
if(WALLFLOW_NATIVE)
  target_compile_options(wallflow_build_flags INTERFACE -march=native)
endif()
if(WALLFLOW_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "WALLFLOW_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++-14)")
  endif()
  # Coverage instrumentation for libFuzzer in every wallflow object; the fuzz
  # executables add -fsanitize=fuzzer (its main) at link time.
  target_compile_options(wallflow_build_flags INTERFACE
    -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  target_link_options(wallflow_build_flags INTERFACE -fsanitize=address,undefined)
elseif(WALLFLOW_SANITIZERS)
  target_compile_options(wallflow_build_flags INTERFACE
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(wallflow_build_flags INTERFACE -fsanitize=address,undefined)
endif()

# wallflow_library(NAME SOURCES... PUBLIC_DEPS ... PRIVATE_DEPS ...)
# Defines wallflow_NAME with alias wallflow::NAME, includes from the repository root.
function(wallflow_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  if(NOT ARG_SOURCES)  # header-only so far
    add_library(wallflow_${name} INTERFACE)
    add_library(wallflow::${name} ALIAS wallflow_${name})
    target_include_directories(wallflow_${name} INTERFACE ${PROJECT_SOURCE_DIR})
    target_link_libraries(wallflow_${name} INTERFACE ${ARG_PUBLIC_DEPS} wallflow_build_flags)
    return()
  endif()
  add_library(wallflow_${name} STATIC ${ARG_SOURCES})
  add_library(wallflow::${name} ALIAS wallflow_${name})
  target_include_directories(wallflow_${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(wallflow_${name}
    PUBLIC ${ARG_PUBLIC_DEPS} wallflow_build_flags
    PRIVATE ${ARG_PRIVATE_DEPS} wallflow_warnings)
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
