// ISensor plugin: the virtual Centeye FireflySmall (paper Section II-B-2).
// Renders the world at the sensor's pose through the environment, then runs
// the chip model: calibrated intensity LUT, binning, noise, 8-bit ADC.

#include <fmt/format.h>

#include <cmath>
#include <memory>

#include "beeloop/core/plugin.hpp"
#include "beeloop/core/plugin_loader.hpp"
#include "beeloop/core/sensor_mount.hpp"
#include "beeloop/sensors/default_lut.hpp"
#include "beeloop/sensors/firefly_cost.hpp"
#include "beeloop/sensors/firefly_model.hpp"
#include "beeloop/sensors/intensity_lut.hpp"

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
/// How far a given fov_y_deg may be from the one fov_deg implies, deg: room
/// for a value rounded to two decimals (53.13 for 53.1301).
constexpr double kFovYToleranceDeg = 0.05;

namespace sensors = beeloop::sensors;

// Ranges from the model's and the camera's limits (firefly_model.hpp,
// core/types.hpp); the default texts are checked against the constants by
// tests/plugin_contract_test.cpp.
constexpr beeloop::ParamSpec kOwnParams[] = {
    {"array", beeloop::ParamType::kString, "", "\"square\"", kNaN, kNaN, "square|firefly_small",
     "Pixel array: square = a virtual resolution_px x resolution_px array (Table I); "
     "firefly_small = the real chip, 128 rows x 256 columns of square pixels"},
    {"resolution_px", beeloop::ParamType::kInt, "px", "64", sensors::kMinSquareResolutionPx,
     sensors::kMaxSquareResolutionPx, nullptr,
     "Side of the square (virtual) pixel array before binning (Table I: 32..256); array: square "
     "only (firefly_small ignores it)"},
    {"fov_deg", beeloop::ParamType::kDouble, "deg", "90", beeloop::kMinFovDeg, beeloop::kMaxFovDeg,
     nullptr,
     "Full field of view of the pinhole lens across the columns (Table I: 70, 90, 110); it sets "
     "the optics"},
    {"fov_y_deg", beeloop::ParamType::kDouble, "deg", "0", 0, beeloop::kMaxFovDeg, nullptr,
     "Full field of view across the rows: 0 = follows from fov_deg and the square pixels (53.13 "
     "for firefly_small at 90); otherwise a check that must agree with that within 0.05 deg"},
    {"supersample", beeloop::ParamType::kInt, "", "0", beeloop::kSupersampleBySize,
     beeloop::kMaxSupersample, nullptr,
     "Pixel integration: rendered samples per pixel along each axis; 0 = by the rendered image's "
     "size, 3 under 128 px and 2 from 128 px, the least within 1 ADC code of an 8 x 8 reference "
     "(docs/environment.md)"},
    {"bin_rows", beeloop::ParamType::kInt, "px", "1", sensors::kMinBinning, sensors::kMaxBinning,
     nullptr,
     "Superpixel binning M: 1, 2, 4 or 8 (the chip's binning network; the model refuses 3, 5-7)"},
    {"bin_cols", beeloop::ParamType::kInt, "px", "1", sensors::kMinBinning, sensors::kMaxBinning,
     nullptr, "Superpixel binning N: 1, 2, 4 or 8 (as bin_rows)"},
    {"lut", beeloop::ParamType::kString, "", "\"\"", kNaN, kNaN, nullptr,
     "Intensity LUT file; empty = the synthetic default built with beeloop"},
    {"fpn_offset_sigma_codes", beeloop::ParamType::kDouble, "ADC codes", "0", 0,
     sensors::kMaxNoiseSigmaCodes, nullptr, "Fixed-pattern offset noise (seeded; 0 = off)"},
    {"fpn_gain_sigma", beeloop::ParamType::kDouble, "", "0", 0, sensors::kMaxFpnGainSigma, nullptr,
     "Fixed-pattern relative gain mismatch (seeded; 0 = off)"},
    {"temporal_noise_sigma_codes", beeloop::ParamType::kDouble, "ADC codes", "0", 0,
     sensors::kMaxNoiseSigmaCodes, nullptr, "Temporal read noise per frame (seeded; 0 = off)"},
    {"keep_response", beeloop::ParamType::kBool, "", "false", kNaN, kNaN, nullptr,
     "Also hand on each pixel's value before the 8-bit ADC (SensorFrame::response, ADC codes), "
     "for flow with `input: response`: the ADC's quantisation out of the loop (a model-only "
     "experiment; docs/sensor.md)"},
};
constexpr auto kParams =
    beeloop::JoinParams(kOwnParams, sensors::kFireflyCostParams, beeloop::kSensorMountParams);

class VirtualFireflyPlugin final : public beeloop::ISensor {
 private:
  void DoConfigure(const beeloop::ParameterSet& p) override {
    mount_ = beeloop::ReadSensorMount(p);
    config_ = {};
    config_.array_mode = p.GetChoice<sensors::PixelArrayMode>(
        "array", {{"square", sensors::PixelArrayMode::kSquare},
                  {"firefly_small", sensors::PixelArrayMode::kChip}});
    config_.square_resolution_px = static_cast<int>(p.GetInt("resolution_px"));
    config_.bin_rows = static_cast<int>(p.GetInt("bin_rows"));
    config_.bin_cols = static_cast<int>(p.GetInt("bin_cols"));
    config_.field_of_view_deg = p.GetDouble("fov_deg");
    config_.fpn_offset_sigma_codes = p.GetDouble("fpn_offset_sigma_codes");
    config_.fpn_gain_sigma = p.GetDouble("fpn_gain_sigma");
    config_.temporal_noise_sigma_codes = p.GetDouble("temporal_noise_sigma_codes");
    supersample_ = static_cast<int>(p.GetInt("supersample"));
    keep_response_ = p.GetBool("keep_response");
    cost_ = sensors::ReadFireflyCostModel(p);
    const std::string& lut = p.GetString("lut");
    try {
      const std::filesystem::path path =
          lut.empty() ? sensors::FindLut() : std::filesystem::path(lut);
      if (path.string() != lut_path_) {
        lut_ = std::make_shared<const sensors::IntensityLut>(sensors::IntensityLut::Load(path));
        lut_path_ = path.string();
      }
    } catch (const std::exception& e) {
      throw beeloop::ParameterError("lut", e.what());
    }
    try {
      model_ = std::make_unique<sensors::FireflyModel>(lut_, config_);  // validates the config
    } catch (const beeloop::InvalidConfigField& e) {
      // The model's field names, as this plugin's parameters spell them.
      const std::string& f = e.field();
      throw beeloop::ParameterError(f == "square_resolution_px" ? "resolution_px"
                                    : f == "field_of_view_deg"  ? "fov_deg"
                                                                : f,
                                    e.what());
    }
    CheckVerticalFov(p.GetDouble("fov_y_deg"));
  }
  /// fov_deg sets the lens; a given fov_y_deg must be the one the array's
  /// square pixels imply, so that a config cannot ask for optics the pinhole
  /// does not have.
  void CheckVerticalFov(double fov_y_deg) const {
    if (fov_y_deg == 0.0) return;
    const double implied = model_->vertical_field_of_view_deg();
    if (!(std::abs(fov_y_deg - implied) <= kFovYToleranceDeg)) {
      throw beeloop::ParameterError(
          "fov_y_deg",
          fmt::format("expected 0 (derived) or the {:.4f} deg that fov_deg {} gives across {} rows "
                      "of square pixels ({} columns), within {} deg; found {}",
                      implied, config_.field_of_view_deg, model_->input_height_px(),
                      model_->input_width_px(), kFovYToleranceDeg, fov_y_deg));
    }
  }
  void DoStart() override {
    // Noise streams restart from this run's seed: same config and seed, same frames.
    config_.noise_seed = context().seed;
    model_ = std::make_unique<sensors::FireflyModel>(lut_, config_);
  }
  beeloop::Pose DoMount() const override { return mount_; }
  beeloop::CameraSpec DoCamera() const override {
    beeloop::CameraSpec c;
    c.width_px = model_->input_width_px();
    c.height_px = model_->input_height_px();
    c.fov_deg = config_.field_of_view_deg;
    c.supersample = beeloop::ResolveSupersample(supersample_, c.width_px, c.height_px);
    return c;
  }
  void DoCapture(double, const beeloop::Pose& pose, beeloop::IEnvironment& environment,
                 beeloop::SensorFrame* frame) override {
    environment.Render(DoCamera(), pose, &rgb_);
    if (keep_response_) {
      model_->Process(rgb_, &frame->image, &frame->response);
    } else {
      model_->Process(rgb_, &frame->image);
      frame->response.clear();
    }
    // Square physical pixels: one focal length in input pixels, divided by each axis' binning.
    frame->focal_x_px = model_->output_focal_x_px();
    frame->focal_y_px = model_->output_focal_y_px();
  }
  std::vector<beeloop::MetadataEntry> DoMetadata() const override {
    return {{"lut", lut_path_, {}, 0, 0},
            {"output_px",
             "",
             {double(model_->output_width_px()), double(model_->output_height_px())},
             1,
             2},
            {"focal_length_px", "", {model_->focal_length_px()}, 1, 1},
            {"supersample", "", {double(DoCamera().supersample)}, 1, 1}};
  }

  /// docs/cost-models.md: one sample per superpixel per frame, at the loop rate.
  beeloop::CostEstimate DoCost() const override {
    const double samples =
        model_ ? double(model_->output_width_px()) * model_->output_height_px() : 0.0;
    return {cost_.Mass_mg(), cost_.Power_mW(samples, 1.0 / context().loop_period_s)};
  }

  sensors::FireflyConfig config_;
  sensors::FireflyCostModel cost_;
  int supersample_ = beeloop::kSupersampleBySize;
  bool keep_response_ = false;
  std::shared_ptr<const sensors::IntensityLut> lut_;
  std::string lut_path_;
  std::unique_ptr<sensors::FireflyModel> model_;
  beeloop::Image rgb_;
  beeloop::Pose mount_;
};
BEELOOP_REGISTER_CLASS(beeloop::ISensor, VirtualFireflyPlugin, "virtual_firefly",
                       "Virtual Centeye FireflySmall: calibrated LUT, binning, noise, 8-bit ADC",
                       kParams)

}  // namespace
