# A project outside dvio that uses it as a user would: either the installed package
# (find_package(dvio), CMAKE_PREFIX_PATH=<prefix>) or the source tree
# (add_subdirectory(<dvio checkout>)), chosen by DVIO_CONSUMER_MODE. Built and run by the
# package.* tests (tests/package/CMakeLists.txt). It sets no C++ standard and no include
# path for dvio: both must come from the dvio:: targets.
cmake_minimum_required(VERSION 3.22)
project(dvio_consumer LANGUAGES CXX)

set(DVIO_CONSUMER_MODE "find_package" CACHE STRING "find_package or add_subdirectory")
if(DVIO_CONSUMER_MODE STREQUAL "add_subdirectory")
  if(NOT DVIO_SOURCE_DIR)
    message(FATAL_ERROR "add_subdirectory mode needs -DDVIO_SOURCE_DIR=<dvio checkout>")
  endif()
  add_subdirectory(${DVIO_SOURCE_DIR} dvio EXCLUDE_FROM_ALL)
else()
  find_package(dvio 0.1 REQUIRED COMPONENTS graph factors solvers)
  message(STATUS "dvio ${dvio_VERSION} from ${dvio_DIR}")
endif()

add_executable(consumer consumer.cc)
# The user's own graph/factor.h (same relative name as dvio's) must not collide.
target_include_directories(consumer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(consumer PRIVATE dvio::solvers dvio::factors dvio::graph)
