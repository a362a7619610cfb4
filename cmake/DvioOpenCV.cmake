# Debian ships OpenCVConfig.cmake only in the libopencv-dev metapackage (about 1.4 GB with
# its dependencies), so dvio locates the three module packages it installs by hand and
# defines imported targets opencv_core, opencv_imgproc and opencv_imgcodecs: the names
# OpenCV's own config uses, so a project that already ran find_package(OpenCV) keeps its
# targets (they are not redefined). Used by the build and by the installed dvioConfig.cmake.
# Sets DVIO_OPENCV_FOUND; the caller decides whether a miss is an error.
set(DVIO_OPENCV_FOUND TRUE)
if(NOT TARGET opencv_core OR NOT TARGET opencv_imgproc OR NOT TARGET opencv_imgcodecs)
  find_path(DVIO_OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4)
  if(NOT DVIO_OPENCV_INCLUDE_DIR)
    set(DVIO_OPENCV_FOUND FALSE)
  endif()
  foreach(module core imgproc imgcodecs)
    if(TARGET opencv_${module})
      continue()
    endif()
    find_library(DVIO_OPENCV_${module}_LIBRARY opencv_${module})
    if(NOT DVIO_OPENCV_${module}_LIBRARY OR NOT DVIO_OPENCV_FOUND)
      set(DVIO_OPENCV_FOUND FALSE)
      continue()
    endif()
    add_library(opencv_${module} SHARED IMPORTED)
    set_target_properties(opencv_${module} PROPERTIES
      IMPORTED_LOCATION ${DVIO_OPENCV_${module}_LIBRARY}
      INTERFACE_INCLUDE_DIRECTORIES ${DVIO_OPENCV_INCLUDE_DIR})
    if(NOT module STREQUAL "core")
      set_property(TARGET opencv_${module} PROPERTY INTERFACE_LINK_LIBRARIES opencv_core)
    endif()
  endforeach()
endif()
