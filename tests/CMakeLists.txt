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

function(dvio_add_test_folder folder)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cc)
  if(NOT srcs)
    return()
  endif()
  add_executable(${folder}_tests ${srcs})
  target_link_libraries(${folder}_tests PRIVATE ${ARGN} dvio_test_support GTest::gtest_main dvio_warnings)
  gtest_discover_tests(${folder}_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "DVIO_BIN_DIR=${PROJECT_BINARY_DIR}/bin")
endfunction()

dvio_add_test_folder(graph dvio_factors dvio_graph)
dvio_add_test_folder(factors dvio_factors dvio_graph)
dvio_add_test_folder(solvers dvio_solvers dvio_factors dvio_graph)
dvio_add_test_folder(io dvio_io dvio_graph)
dvio_add_test_folder(harness dvio_harness dvio_io dvio_graph)
dvio_add_test_folder(frontend dvio_frontend dvio_synth dvio_factors dvio_io dvio_graph)
dvio_add_test_folder(backend dvio_backend dvio_solvers dvio_factors dvio_io dvio_graph)
dvio_add_test_folder(synth dvio_synth dvio_frontend dvio_io dvio_graph)
dvio_add_test_folder(app dvio_harness dvio_frontend dvio_io dvio_graph)
dvio_add_test_folder(vio dvio_vio dvio_frontend dvio_backend dvio_harness dvio_synth dvio_solvers dvio_factors dvio_io dvio_graph)

# dvio as an outside project uses it (install + find_package, pkg-config, add_subdirectory)
# and the documentation check (README/docs point at nothing outside the repository).
if(DVIO_INSTALL)
  add_subdirectory(package)
endif()
add_subdirectory(docs)
