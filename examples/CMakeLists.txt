# One executable per examples/*.cc.
file(GLOB example_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
foreach(src ${example_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(example_${name} ${src})
  set_target_properties(example_${name} PROPERTIES OUTPUT_NAME ${name})
  target_link_libraries(example_${name} PRIVATE dvio_solvers dvio_factors dvio_graph Ceres::ceres dvio_warnings)
endforeach()

