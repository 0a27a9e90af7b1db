# The virtual world (paper Section II-A): headless OpenGL renderer, scene files,
# the generated default meadow scene, and the discrete gust wind model.
find_package(OpenGL REQUIRED COMPONENTS EGL OpenGL)
find_package(assimp REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)

beeloop_add_library(NAME environment
  SOURCES src/wind.cpp src/dryden.cpp src/scene.cpp src/three_ds.cpp src/model_loader.cpp
          src/meadow_assets.cpp src/egl_context.cpp src/renderer.cpp
  DEPS Eigen3::Eigen
  PRIVATE_DEPS beeloop::core OpenGL::EGL OpenGL::OpenGL assimp::assimp yaml-cpp opencv_core
               opencv_imgproc beeloop_image_io)
# Renderer returns beeloop::Image, header-only in core; image files are checked
# with core's image header reader before they are decoded.
target_include_directories(beeloop_environment PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/core/include>)
target_include_directories(beeloop_environment SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

# The default scene is generated at build time, never downloaded.
set(BEELOOP_MEADOW_DIR "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_DATADIR}/beeloop/scenes/meadow")
set(BEELOOP_MEADOW_FILES meadow.yaml ground_texture.png ground_height.png flower_yellow.3ds
    flower_violet.3ds sky_pos_x.png sky_neg_x.png sky_pos_y.png sky_neg_y.png sky_pos_z.png
    sky_neg_z.png)
list(TRANSFORM BEELOOP_MEADOW_FILES PREPEND "${BEELOOP_MEADOW_DIR}/" OUTPUT_VARIABLE meadow_outputs)
add_executable(beeloop_make_meadow tools/make_meadow.cpp)
target_compile_options(beeloop_make_meadow PRIVATE ${BEELOOP_WARNING_FLAGS})
target_link_libraries(beeloop_make_meadow PRIVATE beeloop::environment)
add_custom_command(OUTPUT ${meadow_outputs}
  COMMAND beeloop_make_meadow "${BEELOOP_MEADOW_DIR}"
  DEPENDS beeloop_make_meadow
  COMMENT "Generating the default meadow scene in ${BEELOOP_MEADOW_DIR}"
  VERBATIM)
add_custom_target(beeloop_meadow_assets ALL DEPENDS ${meadow_outputs})
# A viewer: renders one frame of a scene file to a PNG.
add_executable(beeloop_render_scene tools/render_scene.cpp)
target_compile_options(beeloop_render_scene PRIVATE ${BEELOOP_WARNING_FLAGS})
target_include_directories(beeloop_render_scene SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(beeloop_render_scene PRIVATE beeloop::environment CLI11::CLI11 ${OpenCV_LIBS})
install(TARGETS beeloop_render_scene RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${meadow_outputs} DESTINATION ${CMAKE_INSTALL_DATADIR}/beeloop/scenes/meadow)

if(BEELOOP_BUILD_TESTS)
  beeloop_add_test(NAME environment_test
    SOURCES test/wind_test.cpp test/dryden_test.cpp test/scene_test.cpp test/three_ds_test.cpp
            test/renderer_test.cpp
            test/model_hardening_test.cpp
    DEPS beeloop::environment Threads::Threads)
  target_compile_definitions(environment_test PRIVATE
    BEELOOP_TEST_DATA_ROOT="${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_DATADIR}/beeloop")
  add_dependencies(environment_test beeloop_meadow_assets)
endif()
