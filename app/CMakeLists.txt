# The one `dvio` program: main.cc plus one <name>_command.cc per subcommand.
file(GLOB app_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(dvio ${app_srcs})
target_link_libraries(dvio PRIVATE dvio_harness dvio_synth dvio_frontend dvio_backend dvio_solvers dvio_factors
                      dvio_io dvio_graph CLI11::CLI11 dvio_warnings)
execute_process(COMMAND git -C ${CMAKE_SOURCE_DIR} rev-parse --short HEAD
                OUTPUT_VARIABLE DVIO_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT DVIO_GIT_REVISION)
  set(DVIO_GIT_REVISION "unknown")
endif()
target_compile_definitions(dvio PRIVATE DVIO_VERSION="${PROJECT_VERSION}" DVIO_GIT_REVISION="${DVIO_GIT_REVISION}")
