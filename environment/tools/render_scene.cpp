// Renders one frame of a scene file to a PNG: a way to look at a scene, and how
// docs/images/meadow_hover.png is made.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "beeloop/environment/renderer.hpp"

int main(int argc, char** argv) {
  // One render thread unless the user chose, as beeloop runs (docs/environment.md, "Threads").
  ::setenv("LP_NUM_THREADS", "0", /*overwrite=*/0);
  namespace env = beeloop::environment;
  CLI::App app{"Render one frame of a beeloop scene file to a PNG"};
  std::string scene_file, out_file;
  double x_m = 0.0, y_m = 0.0, z_m = 0.5, psi_deg = 0.0;
  env::CameraSpec spec;
  spec.resolution_px = 256;
  app.add_option("scene", scene_file, "scene YAML")->required();
  app.add_option("output", out_file, "output PNG")->required();
  app.add_option("--x", x_m, "camera X (m)");
  app.add_option("--y", y_m, "camera Y (m)");
  app.add_option("--z", z_m, "camera Z (m)");
  app.add_option("--psi", psi_deg, "body angle psi (deg)");
  app.add_option("--resolution", spec.resolution_px, "image side (px)");
  app.add_option("--fov", spec.fov_deg, "full field of view (deg)");
  app.add_option("--supersample", spec.supersample, "pixel integration factor");
  CLI11_PARSE(app, argc, argv);
  // Bad input (the scene, or a model or image it names) exits 2 before any
  // rendering; a failure of the machine (no EGL context, no disk) exits 1.
  env::SceneDescription scene;
  try {
    scene = env::LoadSceneFile(scene_file);
  } catch (const std::exception& e) {
    std::cerr << "render_scene: " << e.what() << "\n";
    return 2;
  }
  try {
    auto renderer = env::Renderer::Create();
    std::cerr << renderer->Description() << "\n";
    try {
      renderer->LoadScene(scene);
    } catch (const env::SceneError& e) {
      std::cerr << "render_scene: " << scene_file << ": " << e.what() << "\n";
      return 2;
    }
    const beeloop::Image img = renderer->Render(
        spec, env::CameraPose::Planar({x_m, y_m, z_m}, psi_deg * 3.14159265358979323846 / 180.0));
    cv::Mat rgb(img.height(), img.width(), CV_8UC3, const_cast<std::uint8_t*>(img.data()));
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    if (!cv::imwrite(out_file, bgr)) throw std::runtime_error("cannot write '" + out_file + "'");
  } catch (const std::exception& e) {
    std::cerr << "render_scene: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
