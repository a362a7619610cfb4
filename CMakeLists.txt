# dvio: direct visual-inertial odometry research framework.
cmake_minimum_required(VERSION 3.22)
project(dvio VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND PROJECT_IS_TOP_LEVEL)
  set(CMAKE_BUILD_TYPE Release)
endif()

# Used as a library through add_subdirectory(dvio), only the libraries are built by default
# (the tests, benchmarks, the dvio program, the Python module and the install rules are
# the top-level project's defaults; each can be switched on).
option(DVIO_WERROR "Treat warnings as errors (on in CI)" OFF)
option(DVIO_MARCH_NATIVE "Compile with -march=native (opt-in; results may differ across machines)" OFF)
option(DVIO_BUILD_TESTS "Build the GoogleTest suite" ${PROJECT_IS_TOP_LEVEL})
option(DVIO_BUILD_BENCHMARKS "Build the benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(DVIO_BUILD_APP "Build the dvio program and the examples" ${PROJECT_IS_TOP_LEVEL})
option(DVIO_BUILD_PYTHON "Build the Python module (python/) when pybind11 is found" ${PROJECT_IS_TOP_LEVEL})
option(DVIO_INSTALL "Generate the install rules and the dvio CMake package" ${PROJECT_IS_TOP_LEVEL})
# BUILD_SHARED_LIBS (CMake's own switch, default OFF) builds the dvio libraries shared.
# The libraries are position-independent code either way (dvio_add_library), so the static
# ones link into the Python module and into a user's own shared libraries.
include(GNUInstallDirs)
# libFuzzer targets of every text reader (tests/fuzz; clang only; scripts/fuzz.sh builds and
# runs them in build-fuzz/, never in CI).
option(DVIO_BUILD_FUZZERS "Build the libFuzzer targets (clang, with -fsanitize=fuzzer-no-link in CMAKE_CXX_FLAGS)" OFF)
option(DVIO_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer (scripts/sanitize.sh)" OFF)
if(DVIO_SANITIZE)
  # -fno-sanitize-recover: a UB report ends the program (the test fails), not a log line.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
# Installed programs and the Python module find the installed shared libraries.
if(NOT DEFINED CMAKE_INSTALL_RPATH)
  set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(yaml-cpp REQUIRED)
include(${PROJECT_SOURCE_DIR}/cmake/DvioOpenCV.cmake)
if(NOT DVIO_OPENCV_FOUND)
  message(FATAL_ERROR "OpenCV core/imgproc/imgcodecs not found (Debian: libopencv-core-dev "
                      "libopencv-imgproc-dev libopencv-imgcodecs-dev; scripts/install_deps.sh)")
endif()
find_package(urdfdom REQUIRED)
# zlib: io/png_decoder's inflate (libpng, which OpenCV uses, needs it anyway).
find_package(ZLIB REQUIRED)
if(DVIO_BUILD_APP)
  find_package(CLI11 CONFIG REQUIRED)
endif()
find_package(Threads REQUIRED)
include(${PROJECT_SOURCE_DIR}/cmake/DvioCholmod.cmake)
if(NOT DVIO_CHOLMOD_FOUND)
  message(FATAL_ERROR "CHOLMOD not found (Debian: libsuitesparse-dev; scripts/install_deps.sh)")
endif()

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
# Link-time optimization (issue 14; GCC Release builds): the libraries are compiled to fat
# LTO objects (GIMPLE and ordinary code). GCC's linker plugin runs the whole-program pass at
# every GCC link of them (the dvio program, the tests, benchmarks, examples and the Python
# module, so the tests run the code the program runs); a toolchain without the plugin, or a
# consumer's link with -fno-lto, uses the ordinary code. Same results (GCC keeps IEEE
# semantics across inlining; no -ffast-math here): the ten segments' outputs are equal with
# and without it; ~1 % faster (docs/DESIGN.md, "Page faults, huge pages, LTO").
option(DVIO_LTO "Compile the libraries for link-time optimization (GCC Release builds)" ON)
set(DVIO_LTO_ACTIVE OFF)
if(DVIO_LTO AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_BUILD_TYPE STREQUAL "Release" AND NOT DVIO_SANITIZE)
  set(DVIO_LTO_ACTIVE ON)
  # At the LTO links GCC 12 repeats its std::string operator+ false positive (the one
  # -Wno-restrict answers at compile time, GCC bug 105329) as -Wstringop-overflow.
  target_link_options(dvio_warnings INTERFACE -Wno-stringop-overflow)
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
# so that adding a file needs no edit here. NAME is dvio_<x>; it is exported (and aliased
# in the build tree, for add_subdirectory users) as dvio::<x>, its headers are installed
# under include/dvio/<folder>/. Static by default, shared with BUILD_SHARED_LIBS=ON.
function(dvio_add_library name folder)
  # SOURCES: only these files of the folder (default: every .cc); EXCLUDE: not these.
  cmake_parse_arguments(ARG "" "" "DEPS;SOURCES;EXCLUDE" ${ARGN})
  string(REGEX REPLACE "^dvio_" "" short ${name})
  if(ARG_SOURCES)
    list(TRANSFORM ARG_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/${folder}/ OUTPUT_VARIABLE srcs)
  else()
    file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${folder}/*.cc)
  endif()
  foreach(x ${ARG_EXCLUDE})
    list(REMOVE_ITEM srcs ${PROJECT_SOURCE_DIR}/${folder}/${x})
  endforeach()
  if(NOT srcs)  # a folder that has only headers so far
    add_library(${name} INTERFACE)
    set(scope INTERFACE)
  else()
    add_library(${name} ${srcs})
    set(scope PUBLIC)
    target_link_libraries(${name} PRIVATE $<BUILD_INTERFACE:dvio_warnings>)
    # PIC (for the Python module and users' shared libraries) without letting every global
    # function be interposed at load time, which would stop GCC inlining within a file.
    set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
    target_compile_options(${name} PRIVATE -fno-semantic-interposition)
    if(DVIO_LTO_ACTIVE)
      target_compile_options(${name} PRIVATE -flto=auto -ffat-lto-objects)
    endif()
  endif()
  add_library(dvio::${short} ALIAS ${name})
  set_target_properties(${name} PROPERTIES EXPORT_NAME ${short})
  target_compile_features(${name} ${scope} cxx_std_20)
  target_include_directories(${name} ${scope} $<BUILD_INTERFACE:${DVIO_BUILD_INCLUDE_DIR}>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${name} ${scope} ${ARG_DEPS})
  # For the install rules and dvio.pc (cmake/DvioInstall.cmake): the libraries in order of
  # definition, each one's folder, and its dvio dependencies.
  set_property(GLOBAL APPEND PROPERTY DVIO_LIBRARIES ${name})
  set_property(GLOBAL PROPERTY DVIO_LIBRARY_FOLDER_${name} ${folder})
  set(dvio_deps "")
  foreach(dep ${ARG_DEPS})
    if(dep MATCHES "^dvio_")
      list(APPEND dvio_deps ${dep})
    endif()
  endforeach()
  set_property(GLOBAL PROPERTY DVIO_LIBRARY_DEPS_${name} "${dvio_deps}")
endfunction()

add_subdirectory(config)
add_subdirectory(graph)
add_subdirectory(factors)
add_subdirectory(solvers)
add_subdirectory(io)
add_subdirectory(camera)
add_subdirectory(frontend)
add_subdirectory(synth)
add_subdirectory(backend)
add_subdirectory(vio)
add_subdirectory(benchmarks)
if(DVIO_BUILD_APP)
  add_subdirectory(app)
  add_subdirectory(examples)
endif()
if(DVIO_BUILD_TESTS)
  enable_testing()
endif()
if(DVIO_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(DVIO_INSTALL)
  include(${PROJECT_SOURCE_DIR}/cmake/DvioInstall.cmake)
endif()
if(DVIO_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(DVIO_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
