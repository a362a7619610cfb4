# Harness library (evaluation, run outputs, benchmark tables) and one executable per *_bench.cc.
dvio_add_library(dvio_harness benchmarks/harness DEPS dvio_io dvio_factors dvio_graph)

if(DVIO_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
  foreach(src ${bench_srcs})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} PRIVATE dvio_harness dvio_synth dvio_frontend dvio_backend dvio_solvers
                          dvio_factors dvio_io dvio_graph benchmark::benchmark dvio_warnings)
    target_compile_definitions(${name} PRIVATE DVIO_DEFAULT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  endforeach()
endif()
