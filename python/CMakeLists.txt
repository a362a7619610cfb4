# The Python package `dvio` (pybind11): dvio/_core (src/*.cc, one file per area so they
# compile in parallel and rebuild alone) plus the pure-Python part in dvio/*.py. Built by
# default when pybind11 and a Python 3 interpreter with headers are found; otherwise a
# status line says why it is skipped.
#
# Interpreter: /usr/bin/python3 unless Python3_EXECUTABLE is given (on Debian it is the one
# with python3-numpy, python3-pytest and python3-matplotlib; the extension only loads in
# the interpreter it was built for).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter the dvio module is built for")
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
if(Python3_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(STATUS "dvio Python module: not built (needs Python 3 headers and pybind11; Debian: "
                 "python3-dev pybind11-dev python3-pybind11, see scripts/install_deps.sh)")
  return()
endif()
message(STATUS "dvio Python module: for ${Python3_EXECUTABLE} (${Python3_VERSION}), pybind11 ${pybind11_VERSION}")

# Where `cmake --install` puts the package, relative to the prefix. Debian's interpreter
# reads <prefix>/lib/python3.X/dist-packages for /usr/local, others site-packages.
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import sysconfig; print(sysconfig.get_default_scheme())"
                OUTPUT_VARIABLE dvio_py_scheme OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(dvio_py_scheme STREQUAL "posix_local" OR dvio_py_scheme MATCHES "deb")
  set(dvio_py_site dist-packages)
else()
  set(dvio_py_site site-packages)
endif()
set(DVIO_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/${dvio_py_site}"
    CACHE STRING "Install folder of the dvio Python package, relative to the prefix")

set(DVIO_PYTHON_BUILD_DIR ${PROJECT_BINARY_DIR}/python CACHE INTERNAL "")
file(GLOB binding_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
# NO_EXTRAS: no link-time optimization (it serializes the link on a 2-core machine); the
# bindings are glue, compiled for size (pybind11::opt_size); the work runs in dvio's libraries.
pybind11_add_module(dvio_python MODULE NO_EXTRAS ${binding_srcs})
target_link_libraries(dvio_python PRIVATE dvio_harness dvio_backend dvio_frontend dvio_solvers dvio_factors
                      dvio_io dvio_graph pybind11::opt_size $<BUILD_INTERFACE:dvio_warnings>)
if(TARGET dvio_vio)
  target_link_libraries(dvio_python PRIVATE dvio_vio)
  # On that one file only, so the other binding files do not rebuild when vio/ appears.
  set_source_files_properties(src/bind_system.cc PROPERTIES COMPILE_DEFINITIONS DVIO_PYTHON_HAS_VIO=1)
endif()
# The compiled module sits inside the package folder of the build tree: PYTHONPATH=build/python.
file(RELATIVE_PATH dvio_py_rpath /p/${DVIO_PYTHON_INSTALL_DIR}/dvio /p/${CMAKE_INSTALL_LIBDIR})
set_target_properties(dvio_python PROPERTIES OUTPUT_NAME _core
                      LIBRARY_OUTPUT_DIRECTORY ${DVIO_PYTHON_BUILD_DIR}/dvio
                      INSTALL_RPATH "$ORIGIN/${dvio_py_rpath}")

# The pure-Python files, copied next to it at build time (an edit needs no re-configure).
file(GLOB dvio_py_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dvio/*.py)
set(dvio_py_outputs "")
foreach(src ${dvio_py_files})
  get_filename_component(name ${src} NAME)
  set(out ${DVIO_PYTHON_BUILD_DIR}/dvio/${name})
  add_custom_command(OUTPUT ${out} COMMAND ${CMAKE_COMMAND} -E copy_if_different ${src} ${out} DEPENDS ${src})
  list(APPEND dvio_py_outputs ${out})
endforeach()
add_custom_target(dvio_python_files ALL DEPENDS ${dvio_py_outputs})
add_dependencies(dvio_python dvio_python_files)

if(DVIO_INSTALL)
  install(TARGETS dvio_python LIBRARY DESTINATION ${DVIO_PYTHON_INSTALL_DIR}/dvio)
  install(FILES ${dvio_py_files} DESTINATION ${DVIO_PYTHON_INSTALL_DIR}/dvio)
endif()

# pytest, one CTest per file (python/tests/test_*.py), against the build tree (from tests/, so
# the source folder python/dvio, which has no compiled module, does not shadow it).
if(DVIO_BUILD_TESTS)
  file(GLOB py_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.py)
  foreach(test ${py_tests})
    get_filename_component(name ${test} NAME_WE)
    add_test(NAME python.${name}
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${test}
             WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/tests)
    set_tests_properties(python.${name} PROPERTIES ENVIRONMENT
      "PYTHONPATH=${DVIO_PYTHON_BUILD_DIR};DVIO_DEFAULT_DATA_DIR=${PROJECT_SOURCE_DIR}/../shared/data;DVIO_BIN_DIR=${PROJECT_BINARY_DIR}/bin;MPLBACKEND=Agg"
      TIMEOUT 600)
  endforeach()
endif()
