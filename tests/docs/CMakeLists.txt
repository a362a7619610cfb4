# docs.standalone: README.md and docs/ point at nothing outside the repository
# (check_standalone.py says what it rejects). Any Python 3 runs it (standard library only).
find_package(Python3 COMPONENTS Interpreter QUIET)
if(Python3_Interpreter_FOUND)
  add_test(NAME docs.standalone COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_standalone.py
                                        ${PROJECT_SOURCE_DIR})
endif()
