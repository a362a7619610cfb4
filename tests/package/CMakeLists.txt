# Tests that use dvio as an outside project would (tests/package/consumer): install this
# build into a prefix, then configure, build and run the consumer against it through
# find_package(dvio) and through pkg-config, and against the source tree through
# add_subdirectory. The consumer checks its own factor's Jacobians and solves a pose graph
# with LM; each test fails if configuring, building or running it fails.
set(prefix ${CMAKE_CURRENT_BINARY_DIR}/prefix)
set(consumer ${CMAKE_CURRENT_SOURCE_DIR}/consumer)
# ccache (when the developer's environment sets it) shortens the rebuilds. The consumers
# are built with build type None (no optimization flags): they test the packaging, and
# compile fastest that way.
set(launcher "")
if(CMAKE_CXX_COMPILER_LAUNCHER)
  set(launcher -DCMAKE_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER})
endif()

add_test(NAME package.install
         COMMAND ${CMAKE_COMMAND} -E env --unset=DESTDIR
                 ${CMAKE_COMMAND} --install ${PROJECT_BINARY_DIR} --prefix ${prefix})
set_tests_properties(package.install PROPERTIES FIXTURES_SETUP dvio_installed)

add_test(NAME package.find_package
         COMMAND ${CMAKE_CTEST_COMMAND}
                 --build-and-test ${consumer} ${CMAKE_CURRENT_BINARY_DIR}/find_package
                 --build-generator ${CMAKE_GENERATOR}
                 --build-options -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=None
                                 -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER} ${launcher}
                 --test-command consumer)
set_tests_properties(package.find_package PROPERTIES FIXTURES_REQUIRED dvio_installed
                     PASS_REGULAR_EXPRESSION "consumer: ok" TIMEOUT 600)

add_test(NAME package.pkg_config
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/pkg_config_test.sh ${prefix} ${consumer}
                 ${CMAKE_CURRENT_BINARY_DIR}/pkg_config ${CMAKE_CXX_COMPILER})
set_tests_properties(package.pkg_config PROPERTIES FIXTURES_REQUIRED dvio_installed
                     PASS_REGULAR_EXPRESSION "consumer: ok" TIMEOUT 600)

# Builds dvio's graph, factors, io and solvers again from the source tree (only what the
# consumer links: EXCLUDE_FROM_ALL), unoptimized (build type None: no -O flags, about 3x
# faster to compile than Release; the consumer's small problem does not need speed).
add_test(NAME package.add_subdirectory
         COMMAND ${CMAKE_CTEST_COMMAND}
                 --build-and-test ${consumer} ${CMAKE_CURRENT_BINARY_DIR}/add_subdirectory
                 --build-generator ${CMAKE_GENERATOR}
                 --build-options -DDVIO_CONSUMER_MODE=add_subdirectory -DDVIO_SOURCE_DIR=${PROJECT_SOURCE_DIR}
                                 -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER} ${launcher}
                 --build-target consumer --build-noclean
                 --test-command consumer)
set_tests_properties(package.add_subdirectory PROPERTIES PASS_REGULAR_EXPRESSION "consumer: ok"
                     TIMEOUT 1200 ENVIRONMENT "MAKEFLAGS=-j2")

# The Python package from the install prefix (not the build tree): import, a solve, a
# Python factor through the checker.
if(TARGET dvio_python)
  add_test(NAME package.python_import
           COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${prefix}/${DVIO_PYTHON_INSTALL_DIR}
                   ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python_import_test.py ${prefix})
  set_tests_properties(package.python_import PROPERTIES FIXTURES_REQUIRED dvio_installed
                       PASS_REGULAR_EXPRESSION "python_import: ok")
endif()
