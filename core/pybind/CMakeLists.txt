# The `beeloop` Python package: beeloop/__init__.py and the _core extension,
# side by side in build/python/beeloop (importable from build/python) and in
# the install tree's lib/python3/dist-packages/beeloop. docs/python.md.
set(package_dir ${PROJECT_BINARY_DIR}/python/beeloop)
pybind11_add_module(beeloop_python_core module.cpp)
set_target_properties(beeloop_python_core PROPERTIES
  OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY ${package_dir}
  # Installed beside the package: libbeeloop_core three levels up, in lib/.
  INSTALL_RPATH "$ORIGIN/../../..")
target_compile_options(beeloop_python_core PRIVATE ${BEELOOP_WARNING_FLAGS})
target_link_libraries(beeloop_python_core PRIVATE beeloop::core beeloop::control)
set(package_files __init__.py control.py plugin.py examples/__init__.py examples/hover_law.py
                  examples/image_interpolation.py)
foreach(file IN LISTS package_files)
  configure_file(beeloop/${file} ${package_dir}/${file} COPYONLY)
endforeach()

set(BEELOOP_PYTHON_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/python3/dist-packages/beeloop"
    CACHE STRING "Where the beeloop Python package is installed, under the prefix")
install(TARGETS beeloop_python_core LIBRARY DESTINATION ${BEELOOP_PYTHON_INSTALL_DIR})
install(DIRECTORY beeloop/ DESTINATION ${BEELOOP_PYTHON_INSTALL_DIR}
        FILES_MATCHING PATTERN "*.py" PATTERN "__pycache__" EXCLUDE)

# pytest (Debian's python3-pytest) against the CLI: same bytes, same messages.
if(BEELOOP_BUILD_TESTS)
  add_test(NAME python.package
           COMMAND ${BEELOOP_TEST_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/test)
  set_tests_properties(python.package PROPERTIES TIMEOUT 600 ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;BEELOOP_CLI=$<TARGET_FILE:beeloop>;BEELOOP_SOURCE_DIR=${PROJECT_SOURCE_DIR};LP_NUM_THREADS=0")
endif()
