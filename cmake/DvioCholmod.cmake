# CHOLMOD (SuiteSparse) as the imported target SuiteSparse::CHOLMOD. Ceres' config (run
# before this) defines that target through its FindSuiteSparse module, and SuiteSparse 7
# ships it in its own config; SuiteSparse 5 on Debian 12 has no CMake config or pkg-config
# file, so it is found by hand when still missing. Used by the build and by the installed
# dvioConfig.cmake. Sets DVIO_CHOLMOD_FOUND.
set(DVIO_CHOLMOD_FOUND TRUE)
if(NOT TARGET SuiteSparse::CHOLMOD)
  find_path(DVIO_CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
  find_library(DVIO_CHOLMOD_LIBRARY cholmod)
  if(DVIO_CHOLMOD_INCLUDE_DIR AND DVIO_CHOLMOD_LIBRARY)
    add_library(SuiteSparse::CHOLMOD UNKNOWN IMPORTED)
    set_target_properties(SuiteSparse::CHOLMOD PROPERTIES
      IMPORTED_LOCATION ${DVIO_CHOLMOD_LIBRARY}
      INTERFACE_INCLUDE_DIRECTORIES ${DVIO_CHOLMOD_INCLUDE_DIR})
  else()
    set(DVIO_CHOLMOD_FOUND FALSE)
  endif()
endif()
