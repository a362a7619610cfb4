# One GoogleTest executable per test folder (tests/<folder>/*_test.cc), each test registered
# with CTest. Tests that need ../shared/data read DVIO_DATA_DIR and skip when it is absent.
find_package(GTest REQUIRED)
include(GoogleTest)

set(DVIO_DATA_DIR_DEFAULT "${PROJECT_SOURCE_DIR}/../shared/data")

file(GLOB support_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cc)
add_library(dvio_test_support STATIC ${support_srcs})
target_include_directories(dvio_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dvio_test_support PUBLIC dvio_graph GTest::gtest PRIVATE dvio_warnings)
target_compile_definitions(dvio_test_support PUBLIC DVIO_DEFAULT_DATA_DIR="${DVIO_DATA_DIR_DEFAULT}"
                           DVIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# dvio_add_test_executable(NAME SOURCES... LIBS libs...): one GoogleTest executable.
function(dvio_add_test_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} dvio_test_support GTest::gtest_main dvio_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "DVIO_BIN_DIR=${PROJECT_BINARY_DIR}/bin")
endfunction()

# dvio_add_test_folder(folder libs...): tests/<folder>/*_test.cc -> <folder>_tests linking
# `libs`, the library under test and what it depends on. A test of that folder that also
# reads files through io/ is named *_io_test.cc and goes into <folder>_io_tests, which links
# dvio_io as well: the plain executable builds from exactly the layers the folder needs
# (factors_tests: graph + factors, no io/OpenCV/rosbag).
function(dvio_add_test_folder folder)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cc)
  file(GLOB io_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_io_test.cc)
  if(io_srcs)
    list(REMOVE_ITEM srcs ${io_srcs})
    dvio_add_test_executable(${folder}_io_tests SOURCES ${io_srcs} LIBS dvio_io ${ARGN})
  endif()
  if(srcs)
    dvio_add_test_executable(${folder}_tests SOURCES ${srcs} LIBS ${ARGN})
  endif()
endfunction()

dvio_add_test_folder(config dvio_config)
dvio_add_test_folder(graph dvio_factors dvio_graph)
dvio_add_test_folder(camera dvio_camera dvio_graph)
dvio_add_test_folder(factors dvio_factors dvio_graph)
dvio_add_test_folder(solvers dvio_solvers dvio_factors dvio_graph)
dvio_add_test_folder(io dvio_io dvio_graph)
dvio_add_test_folder(harness dvio_harness dvio_io dvio_graph)
dvio_add_test_folder(frontend dvio_frontend dvio_synth dvio_factors dvio_io dvio_graph)
dvio_add_test_folder(backend dvio_backend dvio_solvers dvio_factors dvio_io dvio_graph)
dvio_add_test_folder(synth dvio_synth dvio_frontend dvio_io dvio_graph)
dvio_add_test_folder(app dvio_harness dvio_frontend dvio_io dvio_graph)
# A counting malloc replaces glibc's in this one executable only (steady-state allocations).
dvio_add_test_folder(alloc dvio_frontend dvio_backend dvio_solvers dvio_factors dvio_io dvio_graph)
dvio_add_test_folder(vio dvio_vio dvio_frontend dvio_backend dvio_harness dvio_synth dvio_solvers dvio_factors dvio_io dvio_graph)

# The examples that check themselves (exit code 0 iff their checks pass) run as tests too.
foreach(name custom_factor gps_factor)
  if(TARGET example_${name})
    add_test(NAME example.${name} COMMAND example_${name})
  endif()
endforeach()

# dvio as an outside project uses it (install + find_package, pkg-config, add_subdirectory)
# and the documentation check (README/docs point at nothing outside the repository).
if(DVIO_INSTALL)
  add_subdirectory(package)
endif()
add_subdirectory(docs)
