# The `python` controller and flow plugins: an embedded interpreter running a
# class from a Python module (docs/python.md, "Plugins in Python"). Built with
# the Python package, whose beeloop.plugin types it hands to the class.
if(BEELOOP_PYTHON)
  set(PYBIND11_FINDPYTHON ON)
  set(Python_EXECUTABLE ${BEELOOP_TEST_PYTHON})
  find_package(pybind11 CONFIG REQUIRED)
  beeloop_add_plugin(NAME python SOURCES python_plugin.cpp python_interpreter.cpp
                     LIBRARIES pybind11::embed)
  # The library's file name is its soname on Debian (libpython3.11.so.1.0):
  # the plugin makes that library's symbols global for numpy's extensions.
  file(REAL_PATH "${Python_LIBRARY_RELEASE}" libpython_file)
  if(NOT libpython_file)
    file(REAL_PATH "${Python_LIBRARIES}" libpython_file)
  endif()
  get_filename_component(libpython_soname "${libpython_file}" NAME)
  target_compile_definitions(python PRIVATE BEELOOP_LIBPYTHON_SONAME="${libpython_soname}")
endif()

if(BEELOOP_PYTHON AND BEELOOP_BUILD_TESTS)
  add_test(NAME python.plugins
           COMMAND ${BEELOOP_TEST_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/test)
  set_tests_properties(python.plugins PROPERTIES TIMEOUT 900 ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;BEELOOP_CLI=$<TARGET_FILE:beeloop>;BEELOOP_SOURCE_DIR=${PROJECT_SOURCE_DIR};LP_NUM_THREADS=0")
endif()
