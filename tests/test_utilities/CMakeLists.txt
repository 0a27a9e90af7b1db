# Helpers that the test programs of several parts share (a temporary folder,
# a whole-file read, running a command line), kept in one place so that a fix
# reaches every test. Header-only and for tests only: never installed or
# exported, and it depends on no beeloop library, so any part's tests can use it.
add_library(beeloop_test_utilities INTERFACE)
add_library(beeloop::test_utilities ALIAS beeloop_test_utilities)
target_include_directories(beeloop_test_utilities INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(beeloop_test_utilities INTERFACE cxx_std_20)
