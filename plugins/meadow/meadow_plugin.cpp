// IEnvironment plugin: the OpenGL world (a scene YAML; the generated meadow by
// default) and the 1-cos gust wind of paper Section II-A.

#include <cmath>
#include <cstdio>
#include <optional>

#include "beeloop/core/eigen.hpp"
#include "beeloop/core/plugin.hpp"
#include "beeloop/core/plugin_loader.hpp"
#include "beeloop/environment/dryden.hpp"
#include "beeloop/environment/renderer.hpp"
#include "beeloop/environment/scene.hpp"
#include "beeloop/environment/wind.hpp"

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

constexpr beeloop::ParamSpec kParams[] = {
    {"scene", beeloop::ParamType::kString, "", "\"\"", kNaN, kNaN, nullptr,
     "Scene YAML file; empty = the generated meadow in share/beeloop/scenes"},
    {"backend", beeloop::ParamType::kString, "", "\"auto\"", kNaN, kNaN, "auto|device|surfaceless",
     "EGL platform: a GPU through EGL devices, or Mesa surfaceless (llvmpipe); auto tries both"},
    {"downsample", beeloop::ParamType::kString, "", "\"auto\"", kNaN, kNaN, "auto|gpu|cpu",
     "Where pixel integration averages the supersampled frame (identical bytes either way)"},
    {"pixel_integration", beeloop::ParamType::kString, "", "\"supersample\"", kNaN, kNaN,
     "supersample|multisample",
     "supersample: shade every sample and box-average (fastest on llvmpipe); multisample: MSAA "
     "coverage with trilinear textures (cheap on GPUs)"},
    {"wind", beeloop::ParamType::kString, "", "\"impulse\"", kNaN, kNaN,
     "none|constant|impulse|step|dryden",
     "Gust shape (paper Fig. 5): 1-cos rise, then fall or hold; dryden: no gust, Dryden "
     "turbulence alone (the turbulence_ keys)"},
    {"wind_start_s", beeloop::ParamType::kDouble, "s", "2", 0, kNaN, nullptr, "Gust onset t0"},
    {"wind_rise_s", beeloop::ParamType::kDouble, "s", "1", 1e-6, kNaN, nullptr,
     "Gust rise length L (an impulse falls over another L)"},
    {"wind_peak_mps", beeloop::ParamType::kDouble, "m/s", "3", -100, 100, nullptr,
     "Peak gust speed V (Table I: 3 m/s)"},
    {"wind_direction_deg", beeloop::ParamType::kDouble, "deg", "0", -360, 360, nullptr,
     "Gust elevation above the horizontal, towards +Z; with wind_azimuth_deg 0 the angle in the "
     "X-Z plane from +X towards +Z (0 = along X as in Table I)"},
    {"wind_azimuth_deg", beeloop::ParamType::kDouble, "deg", "0", -360, 360, nullptr,
     "Gust azimuth in the horizontal plane, from +X towards +Y (0 = along X as in Table I)"},
    {"turbulence", beeloop::ParamType::kString, "", "\"none\"", kNaN, kNaN, "none|dryden",
     "Continuous turbulence added to the gust: Dryden, MIL-F-8785C low-altitude forms "
     "(docs/environment.md), seeded from run.seed"},
    {"turbulence_start_s", beeloop::ParamType::kDouble, "s", "0", 0, kNaN, nullptr,
     "When the turbulence (and its mean wind) begins"},
    {"turbulence_duration_s", beeloop::ParamType::kDouble, "s", "1e9", 1e-6, kNaN, nullptr,
     "How long it blows"},
    {"turbulence_w20_mps", beeloop::ParamType::kDouble, "m/s", "2", 0, 100, nullptr,
     "W_20, the wind at 20 ft that sets the intensities (sigma_w = 0.1 W_20)"},
    {"turbulence_mean_mps", beeloop::ParamType::kDouble, "m/s", "1", 1e-3, 100, nullptr,
     "Mean wind at the bee, added while the turbulence blows, and the speed the frozen "
     "turbulence is advected at"},
    {"turbulence_azimuth_deg", beeloop::ParamType::kDouble, "deg", "0", -360, 360, nullptr,
     "Direction the mean wind blows towards, from +X towards +Y"},
    {"turbulence_height_m", beeloop::ParamType::kDouble, "m", "0.5", 0, 304.8, nullptr,
     "Height for the scale lengths; below 10 ft (3.048 m) the 10 ft scales (the specification "
     "starts there)"},
};

namespace env = beeloop::environment;

class MeadowPlugin final : public beeloop::IEnvironment {
 private:
  /// The world is not carried: nothing to weigh or power (a zero, not unknown).
  beeloop::CostEstimate DoCost() const override { return {0, 0}; }
  void DoConfigure(const beeloop::ParameterSet& p) override {
    env::GustSpec gust;
    try {
      // `wind: dryden` is the turbulence alone: no gust.
      const bool dryden_only = p.GetString("wind") == "dryden";
      gust.kind = dryden_only ? env::GustKind::kNone : env::ParseGustKind(p.GetString("wind"));
      gust.start_s = p.GetDouble("wind_start_s");
      gust.rise_s = p.GetDouble("wind_rise_s");
      gust.peak_mps = p.GetDouble("wind_peak_mps");
      gust.direction_world = env::GustSpec::DirectionFromAzimuthElevation(
          p.GetDouble("wind_azimuth_deg"), p.GetDouble("wind_direction_deg"));
      wind_ = env::WindModel(gust);
      turbulence_spec_.reset();
      const bool turbulence = p.GetChoice<bool>("turbulence", {{"none", false}, {"dryden", true}});
      if (dryden_only || turbulence) {
        env::DrydenSpec d;
        d.start_s = p.GetDouble("turbulence_start_s");
        d.duration_s = p.GetDouble("turbulence_duration_s");
        d.w20_mps = p.GetDouble("turbulence_w20_mps");
        d.mean_speed_mps = p.GetDouble("turbulence_mean_mps");
        d.azimuth_deg = p.GetDouble("turbulence_azimuth_deg");
        d.height_m = p.GetDouble("turbulence_height_m");
        d.Validate();
        turbulence_spec_ = d;
      }
    } catch (const std::invalid_argument& e) {
      throw beeloop::ParameterError("wind", e.what());
    }
    const std::string& scene = p.GetString("scene");
    std::filesystem::path scene_path;
    try {
      scene_path = scene.empty() ? env::DefaultScenePath(beeloop::DataDirectory())
                                 : std::filesystem::path(scene);
      scene_ = env::LoadSceneFile(scene_path);
    } catch (const std::exception& e) {
      throw beeloop::ParameterError("scene", e.what());
    }
    env::RendererOptions options;
    const std::string& backend = p.GetString("backend");
    options.backend =
        p.GetChoice<env::Backend>("backend", {{"auto", env::Backend::kAuto},
                                              {"device", env::Backend::kDevice},
                                              {"surfaceless", env::Backend::kSurfaceless}});
    const std::string& down = p.GetString("downsample");
    options.downsample =
        p.GetChoice<env::Downsample>("downsample", {{"auto", env::Downsample::kAuto},
                                                    {"gpu", env::Downsample::kGpu},
                                                    {"cpu", env::Downsample::kCpu}});
    // Checked before a context is made or the scene drawn into it.
    const env::PixelIntegration integration = p.GetChoice<env::PixelIntegration>(
        "pixel_integration", {{"supersample", env::PixelIntegration::kSupersample},
                              {"multisample", env::PixelIntegration::kMultisample}});
    // One context per component, created once: a sweep reuses it across runs.
    if (!renderer_ || backend != backend_name_ || down != downsample_name_) {
      // No OpenGL context (no EGL, no GPU behind backend: device) is a failure
      // of this machine, not of the configuration: the run fails (exit 1).
      renderer_ = env::Renderer::Create(options);
      backend_name_ = backend;
      downsample_name_ = down;
      std::fprintf(stderr, "meadow: renderer %s\n", renderer_->Description().c_str());
    }
    try {
      renderer_->LoadScene(scene_);
    } catch (const env::SceneError& e) {
      // A model, texture, height map or sky face the scene names is bad input
      // like the scene file itself; GL failures stay errors of the machine.
      throw beeloop::ParameterError("scene", scene_path.string() + ": " + e.what());
    }
    integration_ = integration;
    scene_path_ = scene_path.string();
  }
  void DoStart() override {
    turbulence_.reset();
    if (turbulence_spec_) {
      env::DrydenSpec d = *turbulence_spec_;
      d.seed = context().seed;  // the environment's own stream of run.seed
      turbulence_.emplace(d);
    }
  }
  beeloop::Wind DoWindAt(double t_s, const beeloop::BodyState&) override {
    Eigen::Vector3d w = wind_.WindVelocityWorld(t_s);
    if (turbulence_) w += turbulence_->WindWorld(t_s);
    return {beeloop::FromEigen(w)};
  }
  void DoRender(const beeloop::CameraSpec& camera, const beeloop::Pose& pose,
                beeloop::Image* out) override {
    // Square pixels, fov_deg across the width (beeloop::CameraSpec): the
    // renderer's camera is the same pinhole, so a 256 x 128 array gets the
    // vertical field of view its pixel geometry implies.
    env::CameraSpec spec;
    spec.resolution_px = camera.width_px;
    spec.height_px = camera.height_px;
    spec.fov_deg = camera.fov_deg;
    spec.supersample = camera.supersample;
    spec.integration = integration_;
    // A planar pose renders through the paper's planar axes (cos and sin of psi, the 0.x
    // arithmetic); any other through its quaternion's rotation matrix.
    const double psi = pose.planar_psi_rad;
    env::CameraPose camera_pose;
    if (beeloop::IsPlanarOrientationOf(pose.orientation, psi)) {
      camera_pose = env::CameraPose::Planar(beeloop::ToEigen(pose.position_world_m), psi);
    } else {
      camera_pose.position_world_m = beeloop::ToEigen(pose.position_world_m);
      camera_pose.rotation_world_body = beeloop::RotationMatrix(pose.orientation);
    }
    renderer_->RenderInto(spec, camera_pose, *out);
  }
  std::vector<beeloop::MetadataEntry> DoMetadata() const override {
    return {
        {"renderer", renderer_ ? renderer_->Description() : "", {}, 0, 0},
        {"scene", scene_path_, {}, 0, 0},
        {"scene_triangles", "", {double(renderer_ ? renderer_->SceneTriangleCount() : 0)}, 1, 1}};
  }

  env::WindModel wind_;
  std::optional<env::DrydenSpec> turbulence_spec_;
  std::optional<env::DrydenTurbulence> turbulence_;
  env::SceneDescription scene_;
  std::unique_ptr<env::Renderer> renderer_;
  std::string backend_name_;
  std::string downsample_name_;
  std::string scene_path_;
  env::PixelIntegration integration_ = env::PixelIntegration::kSupersample;
};
BEELOOP_REGISTER_CLASS(beeloop::IEnvironment, MeadowPlugin, "meadow",
                       "OpenGL world (skybox, height-map ground, 3DS flowers) and 1-cos gusts",
                       kParams)

}  // namespace
