# The one `dvio` program: main.cc plus one <name>_command.cc per subcommand.
file(GLOB app_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(dvio ${app_srcs})
target_link_libraries(dvio PRIVATE dvio_vio dvio_harness dvio_synth dvio_frontend dvio_backend dvio_solvers dvio_factors
                      dvio_io dvio_graph CLI11::CLI11 dvio_warnings)
# The revision is taken at build time (not at configure time) into a generated header.
set(dvio_revision_header ${CMAKE_CURRENT_BINARY_DIR}/generated/dvio_revision.h)
add_custom_target(dvio_revision
                  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${dvio_revision_header}
                          -P ${PROJECT_SOURCE_DIR}/cmake/DvioRevision.cmake
                  BYPRODUCTS ${dvio_revision_header}
                  COMMENT "dvio git revision")
add_dependencies(dvio dvio_revision)
target_include_directories(dvio PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated ${PROJECT_SOURCE_DIR})
target_compile_definitions(dvio PRIVATE DVIO_VERSION="${PROJECT_VERSION}")
if(DVIO_LTO_ACTIVE)  # the program's own files too (CMakeLists.txt, DVIO_LTO)
  target_compile_options(dvio PRIVATE -flto=auto)
  target_link_options(dvio PRIVATE -flto=auto)
endif()

# Installed layout: <prefix>/bin/dvio, with the files it finds beside itself under
# <prefix>/share/dvio (plot scripts for --plot, published results for `dvio bench`; see
# FindPlotScript in benchmarks/harness/eval_report.h and FindPublishedResults in bench.h).
include(GNUInstallDirs)
install(TARGETS dvio RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/plot_trajectory.py ${PROJECT_SOURCE_DIR}/scripts/plot_biases.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/dvio/scripts)
install(FILES ${PROJECT_SOURCE_DIR}/benchmarks/reference/euroc_published.csv
        DESTINATION ${CMAKE_INSTALL_DATADIR}/dvio/reference)
