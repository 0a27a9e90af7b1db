# What a bench operator runs and looks at: the stimulus display on an X
# server (optional at build time), `beeloop hardware` (probe, fpn, latency,
# capture, validate-sensor) and the capture journal it resumes from.

# The stimulus display on an X server. Without it (-DBEELOOP_WITH_X11=OFF) the
# bench still runs offscreen and with `display: none`, and `display: x11` is
# refused naming the option.
option(BEELOOP_WITH_X11 "Build the X11 stimulus display (display: x11)" ON)
if(BEELOOP_WITH_X11)
  find_package(X11)
  find_package(PkgConfig)
  if(PkgConfig_FOUND)
    pkg_check_modules(XPRESENT IMPORTED_TARGET xpresent)
  endif()
  if(NOT X11_FOUND OR NOT X11_Xrandr_FOUND OR NOT X11_Xext_FOUND OR NOT XPRESENT_FOUND)
    message(FATAL_ERROR
      "The X11 stimulus display needs Xlib with XRandR, Xext and Present: "
      "apt-get install libx11-dev libxrandr-dev libxext-dev libxpresent-dev pkg-config; "
      "or configure with -DBEELOOP_WITH_X11=OFF to build without display: x11")
  endif()
  beeloop_add_library(NAME x11_display
    SOURCES src/x11_display.cpp
    DEPS beeloop::hardware
    PRIVATE_DEPS fmt::fmt X11::X11 X11::Xrandr X11::Xext PkgConfig::XPRESENT)
  if(BEELOOP_BUILD_TESTS)
    beeloop_add_test(NAME x11_display_test SOURCES test/x11_display_test.cpp
      DEPS beeloop::x11_display fmt::fmt)
  endif()
endif()

# `beeloop hardware probe|fpn|latency|capture CONFIG`, `beeloop calibrate
# capture|fpn|latency` and `beeloop validate-sensor` dispatch to it
# (git-style). It reads a configuration as the centeye_firefly plugin does,
# through the plugin's settings library (plugins/centeye_firefly).
if(NOT "plugins" IN_LIST BEELOOP_PARTS)
  return()
endif()
add_executable(beeloop-hardware tool/beeloop_hardware.cpp tool/capture_journal.cpp)
target_compile_options(beeloop-hardware PRIVATE ${BEELOOP_WARNING_FLAGS})
target_include_directories(beeloop-hardware PRIVATE ${PROJECT_SOURCE_DIR}/core/cli)
target_link_libraries(beeloop-hardware PRIVATE centeye_firefly_settings CLI11::CLI11 fmt::fmt)
add_dependencies(beeloop-hardware centeye_firefly)
install(TARGETS beeloop-hardware RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# validate-sensor fits the model-to-chip alignment with OpenCV's ECC and draws Fig. 9.
find_package(OpenCV REQUIRED COMPONENTS core imgproc video)
target_link_libraries(beeloop-hardware PRIVATE ${OpenCV_LIBS})
configure_file(tool/python/beeloop_fig9.py
               ${PROJECT_BINARY_DIR}/share/beeloop/python/beeloop_fig9.py COPYONLY)
install(FILES tool/python/beeloop_fig9.py DESTINATION ${CMAKE_INSTALL_DATADIR}/beeloop/python)
