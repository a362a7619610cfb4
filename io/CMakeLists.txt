# ROS1 bags through Debian's librosbag-storage-dev + libroslz4-dev (no ROS install). Their
# pkg-config file requires pluginlib's, which Debian does not ship, and rosbag/bag.h pulls
# in Debian's pluginlib headers, which live one folder deeper (/usr/include/<pkg>/<pkg>/),
# so libraries and include folders are found directly.
find_library(DVIO_ROSBAG_STORAGE_LIBRARY rosbag_storage REQUIRED)
find_library(DVIO_ROSTIME_LIBRARY rostime REQUIRED)
find_library(DVIO_ROSCPP_SERIALIZATION_LIBRARY roscpp_serialization REQUIRED)
find_library(DVIO_CPP_COMMON_LIBRARY cpp_common REQUIRED)
find_library(DVIO_ROSLZ4_LIBRARY roslz4 REQUIRED)
find_path(DVIO_ROSBAG_INCLUDE_DIR rosbag/bag.h REQUIRED)
set(dvio_rosbag_includes ${DVIO_ROSBAG_INCLUDE_DIR})
foreach(pkg pluginlib class_loader rcpputils rcutils ament_index_cpp)
  find_path(DVIO_${pkg}_INCLUDE_DIR ${pkg} PATH_SUFFIXES ${pkg} NO_CACHE REQUIRED)
  list(APPEND dvio_rosbag_includes ${DVIO_${pkg}_INCLUDE_DIR})
endforeach()
add_library(dvio_rosbag INTERFACE)
target_include_directories(dvio_rosbag SYSTEM INTERFACE ${dvio_rosbag_includes})
target_link_libraries(dvio_rosbag INTERFACE ${DVIO_ROSBAG_STORAGE_LIBRARY} ${DVIO_ROSCPP_SERIALIZATION_LIBRARY}
                      ${DVIO_ROSTIME_LIBRARY} ${DVIO_CPP_COMMON_LIBRARY} ${DVIO_ROSLZ4_LIBRARY})
dvio_add_library(dvio_io io DEPS dvio_config dvio_factors dvio_graph yaml-cpp urdfdom::urdfdom_model opencv_core opencv_imgcodecs
                 opencv_imgproc dvio_rosbag ZLIB::ZLIB)
# Optional: libdeflate (Debian libdeflate-dev) for the PNG fast path's inflate (~2.5x zlib's
# speed, the same bytes); without it zlib inflates. DVIO_USE_LIBDEFLATE=OFF skips the search.
option(DVIO_USE_LIBDEFLATE "inflate PNG images with libdeflate when it is found" ON)
if(DVIO_USE_LIBDEFLATE)
  find_library(DVIO_LIBDEFLATE_LIBRARY deflate)
  find_path(DVIO_LIBDEFLATE_INCLUDE_DIR libdeflate.h)
endif()
if(DVIO_USE_LIBDEFLATE AND DVIO_LIBDEFLATE_LIBRARY AND DVIO_LIBDEFLATE_INCLUDE_DIR)
  message(STATUS "dvio: PNG inflate with libdeflate (${DVIO_LIBDEFLATE_LIBRARY})")
  target_compile_definitions(dvio_io PRIVATE DVIO_HAVE_LIBDEFLATE)
  target_include_directories(dvio_io SYSTEM PRIVATE ${DVIO_LIBDEFLATE_INCLUDE_DIR})
  target_link_libraries(dvio_io PUBLIC ${DVIO_LIBDEFLATE_LIBRARY})
  set_property(GLOBAL PROPERTY DVIO_PC_EXTRA_LIBS "-ldeflate")
else()
  message(STATUS "dvio: PNG inflate with zlib (libdeflate-dev not found or DVIO_USE_LIBDEFLATE=OFF)")
endif()
