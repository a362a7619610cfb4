# Debian ships OpenCVConfig.cmake only in the libopencv-dev metapackage (about 1.4 GB with
# its dependencies), so dvio locates the three module packages it installs by hand and
# defines imported targets opencv_core, opencv_imgproc and opencv_imgcodecs.
find_path(DVIO_OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(module core imgproc imgcodecs)
  find_library(DVIO_OPENCV_${module}_LIBRARY opencv_${module} REQUIRED)
  add_library(opencv_${module} SHARED IMPORTED)
  set_target_properties(opencv_${module} PROPERTIES
    IMPORTED_LOCATION ${DVIO_OPENCV_${module}_LIBRARY}
    INTERFACE_INCLUDE_DIRECTORIES ${DVIO_OPENCV_INCLUDE_DIR})
endforeach()
set_property(TARGET opencv_imgproc PROPERTY INTERFACE_LINK_LIBRARIES opencv_core)
set_property(TARGET opencv_imgcodecs PROPERTY INTERFACE_LINK_LIBRARIES opencv_core)
