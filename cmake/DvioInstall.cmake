# Install rules and the dvio CMake package (included by the top-level CMakeLists.txt after
# every library is defined). `cmake --install build --prefix P` puts:
#   P/lib/libdvio_<x>.a (.so with BUILD_SHARED_LIBS=ON)   the libraries
#   P/include/dvio/<folder>/*.h                             their headers
#   P/lib/cmake/dvio/                                       dvioConfig.cmake, version file,
#                                                           targets, find modules
#   P/lib/pkgconfig/dvio.pc                                 pkg-config
#   P/bin/dvio                                              the program (DVIO_BUILD_APP)
#   P/share/dvio/scripts, reference/ (app/CMakeLists.txt)   what the program reads beside it
#   P/lib/python3/dist-packages/dvio/ (python/CMakeLists.txt) the Python package
#   P/share/doc/dvio/                                       LICENSE, README.md, docs
include(CMakePackageConfigHelpers)
set(DVIO_CMAKE_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/dvio)

get_property(dvio_libraries GLOBAL PROPERTY DVIO_LIBRARIES)
set(DVIO_EXPORTED_COMPONENTS "")
foreach(lib ${dvio_libraries})
  get_property(folder GLOBAL PROPERTY DVIO_LIBRARY_FOLDER_${lib})
  get_target_property(short ${lib} EXPORT_NAME)
  list(APPEND DVIO_EXPORTED_COMPONENTS ${short})
  install(TARGETS ${lib} EXPORT dvioTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${folder}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dvio/${folder}
          FILES_MATCHING PATTERN "*.h")
endforeach()
# Helper INTERFACE targets the libraries link (absolute paths of Debian libraries without a
# CMake config; io/CMakeLists.txt's dvio_rosbag): exported with them as dvio::<x>.
set(dvio_pc_helper_libs "")
foreach(helper dvio_rosbag)
  if(TARGET ${helper})
    string(REGEX REPLACE "^dvio_" "" short ${helper})
    set_target_properties(${helper} PROPERTIES EXPORT_NAME ${short})
    install(TARGETS ${helper} EXPORT dvioTargets)
    get_target_property(helper_libs ${helper} INTERFACE_LINK_LIBRARIES)
    foreach(l ${helper_libs})
      string(APPEND dvio_pc_helper_libs " ${l}")
    endforeach()
  endif()
endforeach()
install(EXPORT dvioTargets NAMESPACE dvio:: DESTINATION ${DVIO_CMAKE_INSTALL_DIR})

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/dvioConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/package/dvioConfig.cmake
                              INSTALL_DESTINATION ${DVIO_CMAKE_INSTALL_DIR})
# 0.x: a minor version may break the API, so only the same major.minor is compatible.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/package/dvioConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/package/dvioConfig.cmake
              ${PROJECT_BINARY_DIR}/package/dvioConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/DvioOpenCV.cmake
              ${PROJECT_SOURCE_DIR}/cmake/DvioCholmod.cmake
        DESTINATION ${DVIO_CMAKE_INSTALL_DIR})

# dvio.pc: relocatable (prefix relative to the file's own folder, so `cmake --install
# --prefix P` and a moved tree both work); the libraries in link order (each before the dvio libraries it uses).
function(_dvio_visit lib)
  get_property(visited GLOBAL PROPERTY _DVIO_VISITED_${lib})
  if(visited)
    return()
  endif()
  set_property(GLOBAL PROPERTY _DVIO_VISITED_${lib} TRUE)
  get_property(deps GLOBAL PROPERTY DVIO_LIBRARY_DEPS_${lib})
  foreach(dep ${deps})
    _dvio_visit(${dep})
  endforeach()
  get_target_property(type ${lib} TYPE)
  if(NOT type STREQUAL "INTERFACE_LIBRARY")
    set_property(GLOBAL APPEND PROPERTY _DVIO_LINK_ORDER ${lib})
  endif()
endfunction()
foreach(lib ${dvio_libraries})
  _dvio_visit(${lib})
endforeach()
get_property(link_order GLOBAL PROPERTY _DVIO_LINK_ORDER)
list(REVERSE link_order)
set(DVIO_PC_LIBS "")
foreach(lib ${link_order})
  string(APPEND DVIO_PC_LIBS " -l${lib}")
endforeach()
string(STRIP "${DVIO_PC_LIBS}" DVIO_PC_LIBS)
# Dependencies without a pkg-config file on Debian 12: Ceres, CHOLMOD, OpenCV's modules.
get_property(dvio_pc_extra GLOBAL PROPERTY DVIO_PC_EXTRA_LIBS)  # -ldeflate when io/ found it
set(dvio_pc_external "-lceres -lgflags -lcholmod -lopencv_imgcodecs -lopencv_imgproc -lopencv_core -lz ${dvio_pc_extra} -pthread")
string(APPEND dvio_pc_external "${dvio_pc_helper_libs}")
get_target_property(dvio_opencv_includes opencv_core INTERFACE_INCLUDE_DIRECTORIES)
set(DVIO_PC_CFLAGS "")
foreach(dir ${dvio_opencv_includes})
  string(APPEND DVIO_PC_CFLAGS " -I${dir}")
endforeach()
string(STRIP "${DVIO_PC_CFLAGS}" DVIO_PC_CFLAGS)
if(BUILD_SHARED_LIBS)
  set(DVIO_PC_REQUIRES_SUFFIX ".private")
  set(DVIO_PC_LIBS_PRIVATE "${dvio_pc_external}")
else()
  # Static libraries: every dependency is on the link line of `pkg-config --libs dvio`.
  set(DVIO_PC_REQUIRES_SUFFIX "")
  string(APPEND DVIO_PC_LIBS " ${dvio_pc_external}")
  set(DVIO_PC_LIBS_PRIVATE "")
endif()
file(RELATIVE_PATH DVIO_PC_PREFIX_FROM_PCFILEDIR /p/${CMAKE_INSTALL_LIBDIR}/pkgconfig /p)
string(REGEX REPLACE "/$" "" DVIO_PC_PREFIX_FROM_PCFILEDIR "${DVIO_PC_PREFIX_FROM_PCFILEDIR}")
configure_file(${PROJECT_SOURCE_DIR}/cmake/dvio.pc.in ${PROJECT_BINARY_DIR}/package/dvio.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/package/dvio.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

# The dvio program, its plot scripts and published results: app/CMakeLists.txt.
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs)
