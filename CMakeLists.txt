# dvio: direct visual-inertial odometry research framework.
cmake_minimum_required(VERSION 3.22)
project(dvio VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(DVIO_WERROR "Treat warnings as errors (on in CI)" OFF)
option(DVIO_MARCH_NATIVE "Compile with -march=native (opt-in; results may differ across machines)" OFF)
option(DVIO_BUILD_TESTS "Build the GoogleTest suite" ON)
option(DVIO_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(DVIO_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
if(DVIO_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(yaml-cpp REQUIRED)
include(${PROJECT_SOURCE_DIR}/cmake/DvioOpenCV.cmake)
find_package(urdfdom REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(Threads REQUIRED)
# SuiteSparse 5 on Debian 12 has no CMake config or pkg-config file for CHOLMOD.
find_path(DVIO_CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(DVIO_CHOLMOD_LIBRARY cholmod REQUIRED)
add_library(dvio_cholmod INTERFACE)
target_include_directories(dvio_cholmod SYSTEM INTERFACE ${DVIO_CHOLMOD_INCLUDE_DIR})
target_link_libraries(dvio_cholmod INTERFACE ${DVIO_CHOLMOD_LIBRARY})

# Warnings on every dvio target, never on third-party headers (included as SYSTEM).
add_library(dvio_warnings INTERFACE)
# -Wno-restrict: GCC 12 false positive on std::string operator+ (GCC bug 105329).
target_compile_options(dvio_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-deprecated-copy -Wno-restrict)
if(DVIO_WERROR)
  target_compile_options(dvio_warnings INTERFACE -Werror)
endif()
if(DVIO_MARCH_NATIVE)
  target_compile_options(dvio_warnings INTERFACE -march=native)
endif()

# Library headers are included as "dvio/<folder>/<file>.h", the path they are installed
# under. In the build tree, <build>/include/dvio is a symlink to the source root, and that
# include directory is the only one a library exports: a short "graph/factor.h" include
# does not compile in a library (it would collide with a user's own graph/ folder).
set(DVIO_BUILD_INCLUDE_DIR ${PROJECT_BINARY_DIR}/include)
file(MAKE_DIRECTORY ${DVIO_BUILD_INCLUDE_DIR})
if(NOT EXISTS ${DVIO_BUILD_INCLUDE_DIR}/dvio)
  file(CREATE_LINK ${PROJECT_SOURCE_DIR} ${DVIO_BUILD_INCLUDE_DIR}/dvio SYMBOLIC)
endif()

# dvio_add_library(NAME folder DEPS ...): one library per top-level folder, sources globbed
# so that adding a file needs no edit here.
function(dvio_add_library name folder)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${folder}/*.cc)
  if(NOT srcs)  # a folder that has only headers so far
    add_library(${name} INTERFACE)
    target_include_directories(${name} INTERFACE $<BUILD_INTERFACE:${DVIO_BUILD_INCLUDE_DIR}>)
    target_link_libraries(${name} INTERFACE ${ARG_DEPS})
    return()
  endif()
  add_library(${name} STATIC ${srcs})
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${DVIO_BUILD_INCLUDE_DIR}>)
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE dvio_warnings)
endfunction()

add_subdirectory(graph)
add_subdirectory(factors)
add_subdirectory(solvers)
add_subdirectory(io)
add_subdirectory(frontend)
add_subdirectory(synth)
add_subdirectory(backend)
add_subdirectory(vio)
add_subdirectory(benchmarks)
add_subdirectory(app)
add_subdirectory(examples)
if(DVIO_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
