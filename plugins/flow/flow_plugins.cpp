// IFlow plugins for the flow library: lucas_kanade (ours, fast, dense),
// lucas_kanade_opencv (the paper's OpenCV reference) and image_interpolation
// (Srinivasan). Each remembers the previous frame and reports px/s.

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "beeloop/core/cost_model.hpp"
#include "beeloop/core/measured_instructions.hpp"
#include "beeloop/core/plugin.hpp"
#include "beeloop/flow/image_interpolation.hpp"
#include "beeloop/flow/lucas_kanade.hpp"
#include "beeloop/flow/lucas_kanade_opencv.hpp"
#include "beeloop/flow/rigid_motion.hpp"

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Joined to every flow plugin's parameters.
constexpr beeloop::ParamSpec kFlowRecordParams[] = {
    {"record_frame_turn", beeloop::ParamType::kBool, "", "false", kNaN, kNaN, nullptr,
     "Record flow_frame_turn_rad: the turn between the two frames of each flow, from their "
     "attitudes (the imu slot's reading), the turn prior whether used or not"},
    {"input", beeloop::ParamType::kString, "", "image", kNaN, kNaN, "image|response",
     "What the flow reads: `image`, the sensor's 8-bit frame; `response`, its values before "
     "the ADC (SensorFrame::response: virtual_firefly's keep_response), the ADC's rounding "
     "left out; lucas_kanade and image_interpolation, without dense_field or rate_fit"},
};

/// Joined to the parameters of the plugins with a per-pixel field (the LKs).
constexpr beeloop::ParamSpec kRateFitParams[] = {
    {"rate_fit", beeloop::ParamType::kString, "", "off", kNaN, kNaN,
     "off|optical_axis|three_axes|translation",
     "Fit the rigid-motion model to the per-pixel field (docs/flow-algorithms.md): the body "
     "rates about the optical axis alone (a planar body) or all three (FlowEstimate::"
     "rate_radps; `imu: none` flies on them), or, with `translation`, the rates held at the "
     "attitude source's and the translation alone; every mode gives the translation over the "
     "plane's distance (FlowEstimate::translation_over_depth_per_s)"},
    {"rate_fit_plane_normal", beeloop::ParamType::kDoubleList, "", "[0, 0, 1]", -1, 1, nullptr,
     "The fit's depth plane: its normal in image axes (right, down, the optical axis), towards "
     "the plane; [0, 0, 1] a wall facing the sensor, [0, 1, 0] the ground under a level sensor "
     "(rays above its horizon are taken as far)"},
    {"rate_fit_plane", beeloop::ParamType::kString, "", "normal", kNaN, kNaN, "normal|ground",
     "Where the depth plane is: `normal`, rate_fit_plane_normal in the sensor's image axes "
     "(fixed to the sensor); `ground`, the world's ground under the sensor, turned into its "
     "axes by each frame's attitude (the imu slot's), so the plane's distance is the height at "
     "any tilt and mount"},
    {"rate_fit_passes", beeloop::ParamType::kInt, "", "2", 1, 5, nullptr,
     "Passes through the warp per frame pair: the first warps by the attitude source's turn "
     "(without one, the last pair's fitted rate), each next by the last fit; the per-pixel "
     "field reads what the warp leaves with a gain above 1 on fine texture"},
};

/// Shared adapter: frame pairs in, px/s out.
class FlowPlugin : public beeloop::IFlow {
 protected:
  std::unique_ptr<beeloop::flow::FlowAlgorithm> algorithm_;

 private:
  void DoStart() override {
    have_previous_ = false;
    have_dense_ = false;
    last_turn_rad_ = kNaN;
    last_rate_ = last_rate_sigma_ = last_translation_ = {kNaN, kNaN, kNaN};
  }
  /// The turn about the optical axis between the two frames of the last
  /// flow, from their attitudes (the imu slot's reading in the sensor's
  /// axes): the turn prior, whether or not it is used. NaN before a pair.
  /// Only with record_frame_turn: a planar run keeps exactly its columns.
  /// With rate_fit: each solved axis's fitted rate and its sigma, in the
  /// sensor's axes (rate_z_radps, rate_sigma_z_radps, ...).
  std::vector<std::string> DoRecordColumns() const override {
    std::vector<std::string> columns;
    if (record_turn_) columns.emplace_back("frame_turn_rad");
    for (int a = 0; a < 3; ++a) {
      if (!rate_options_.solve_rate[a] || !fit_rates_) continue;
      columns.push_back(std::string("rate_") + "xyz"[a] + "_radps");
      columns.push_back(std::string("rate_sigma_") + "xyz"[a] + "_radps");
    }
    if (known_rates_) {
      for (const char* c : {"translation_x_per_s", "translation_y_per_s", "translation_z_per_s"}) {
        columns.emplace_back(c);
      }
    }
    return columns;
  }
  void DoRecordValues(std::vector<double>* out) const override {
    if (record_turn_) out->push_back(last_turn_rad_);
    if (!fit_rates_) return;
    const double rate[] = {last_rate_.x, last_rate_.y, last_rate_.z};
    const double sigma[] = {last_rate_sigma_.x, last_rate_sigma_.y, last_rate_sigma_.z};
    for (int a = 0; a < 3; ++a) {
      if (!rate_options_.solve_rate[a]) continue;
      out->push_back(rate[a]);
      out->push_back(sigma[a]);
    }
    if (known_rates_) {
      out->insert(out->end(), {last_translation_.x, last_translation_.y, last_translation_.z});
    }
  }
  /// field_ (px per frame) into dense_ (px/s).
  void KeepField(double rate_hz) {
    dense_.width = field_.width;
    dense_.height = field_.height;
    dense_.u_px_per_s.resize(field_.u_px.size());
    dense_.v_px_per_s.resize(field_.v_px.size());
    for (std::size_t i = 0; i < field_.u_px.size(); ++i) {
      dense_.u_px_per_s[i] = static_cast<float>(field_.u_px[i] * rate_hz);
      dense_.v_px_per_s[i] = static_cast<float>(field_.v_px[i] * rate_hz);
    }
    dense_.valid = field_.valid;
    have_dense_ = true;
  }
  /// The flow of a frame pair with its body rates fitted, the turn iterated
  /// through the warp (flow::FitRatesThroughWarp), starting from the
  /// attitude source's turn or, with none, the last pair's fitted rate.
  beeloop::flow::FlowResult FitRatePasses(const beeloop::SensorFrame& frame, double rate_hz,
                                          double attitude_turn_rad, beeloop::FlowEstimate* out) {
    const double initial = turn_prior_ && std::isfinite(attitude_turn_rad) ? attitude_turn_rad
                           : std::isfinite(last_rate_.z)                   ? last_rate_.z / rate_hz
                                                                           : 0.0;
    beeloop::flow::RigidFlowView geometry;
    // A sensor that does not know its optics: square pixels over 90 deg.
    const double fallback_px = 0.5 * frame.image.width();
    geometry.focal_x_px = std::isfinite(frame.focal_x_px) ? frame.focal_x_px : fallback_px;
    geometry.focal_y_px = std::isfinite(frame.focal_y_px) ? frame.focal_y_px : geometry.focal_x_px;
    geometry.plane_normal_camera = plane_normal_;
    if (const beeloop::Quaternion& q = frame.attitude.orientation;
        ground_plane_ && std::isfinite(q.w + q.x + q.y + q.z)) {
      // Down (world -Z) in the sensor's axes (x_s up, y_s right, z_s the
      // optical axis), then in image axes (c_u = y_s, c_v = -x_s, c_z = z_s).
      const beeloop::Vec3 down = q.Conjugate().Rotate(beeloop::Vec3{0, 0, -1});
      geometry.plane_normal_camera = {down.y, -down.x, down.z};
    }
    beeloop::flow::RigidMotionOptions options = rate_options_;
    if (known_rates_) {
      // The attitude source's rates, in the sensor's axes (the view's own).
      const beeloop::Vec3& w = frame.attitude.angular_velocity_radps;
      options.known_rate_body_radps = {w.x, w.y, w.z};
    }
    const beeloop::flow::WarpedRateFit result = beeloop::flow::FitRatesThroughWarp(
        *algorithm_, previous_.view(), frame.image.view(), rate_hz, initial, geometry, options,
        known_rates_ ? 1 : rate_fit_passes_, &field_, &dense_.u_px_per_s, &dense_.v_px_per_s);
    dense_.width = field_.width;
    dense_.height = field_.height;
    dense_.valid = field_.valid;
    have_dense_ = true;
    const auto& fit = result.fit;
    out->rate_radps = {fit.rate_radps[0], fit.rate_radps[1], fit.rate_radps[2]};
    out->rate_sigma_radps = {fit.rate_sigma_radps[0], fit.rate_sigma_radps[1],
                             fit.rate_sigma_radps[2]};
    const auto& t = fit.translation_over_depth_per_s.front();
    const auto& ts = fit.translation_sigma_per_s.front();
    out->translation_over_depth_per_s = {t[0], t[1], t[2]};
    out->translation_sigma_per_s = {ts[0], ts[1], ts[2]};
    last_translation_ = out->translation_over_depth_per_s;
    last_rate_ = out->rate_radps;
    last_rate_sigma_ = out->rate_sigma_radps;
    return result.flow;
  }

  beeloop::ResponseView PreviousResponse() const {
    return {previous_response_.data(), previous_.width(), previous_.height(), previous_.width()};
  }

  beeloop::FlowEstimate DoStep(const beeloop::SensorFrame& frame) override {
    if (read_response_ && frame.response.empty()) {
      throw beeloop::Error(
          "flow input: response, but the sensor hands on no response (virtual_firefly's, with "
          "keep_response: true)");
    }
    beeloop::FlowEstimate out;
    if (have_previous_ && previous_.width() == frame.image.width() &&
        previous_.height() == frame.image.height()) {
      // The measured interval between exposures when the device timestamps them
      // (hardware), else the loop periods between the two frames' ticks: one,
      // exactly, unless frames were lost between them.
      const double interval_s = frame.exposure_time_s - previous_exposure_s_;
      const double periods =
          std::max(1.0, std::round((frame.time_s - previous_time_s_) / context().loop_period_s));
      const double rate_hz =
          interval_s > 0 ? 1.0 / interval_s : 1.0 / (periods * context().loop_period_s);
      // Square pixels unless the sensor says otherwise (the rotational response's field shape).
      const double ratio = frame.focal_x_px / frame.focal_y_px;
      algorithm_->SetFocalRatio(std::isfinite(ratio) && ratio > 0 ? ratio : 1.0);
      // The turn since the previous frame from the attitude source: a linearisation point.
      const double turn = beeloop::TurnAboutOpticalAxis(previous_attitude_, frame.attitude);
      last_turn_rad_ = turn;
      algorithm_->SetTurnPrior(turn_prior_ && std::isfinite(turn) ? turn : 0.0);
      beeloop::flow::FlowResult r;
      if (read_response_) {
        r = algorithm_->ComputeResponse(PreviousResponse(), frame.response_view());
      } else if (fit_rates_) {
        r = FitRatePasses(frame, rate_hz, turn, &out);
      } else if (keep_dense_) {
        r = algorithm_->ComputeDense(previous_.view(), frame.image.view(), &field_);
        KeepField(rate_hz);
      } else {
        r = algorithm_->Compute(previous_.view(), frame.image.view());
      }
      out.flow_x_px_per_s = r.dx_px * rate_hz;
      out.flow_y_px_per_s = r.dy_px * rate_hz;
      out.confidence = r.confidence;
      out.valid_pixels = r.valid_pixels;
      // px per rad of turn between frames is px/s per rad/s of yaw rate.
      out.rotation_x_px_per_s_per_radps = r.rotation_dx_px_per_rad;
      out.rotation_y_px_per_s_per_radps = r.rotation_dy_px_per_rad;
    }
    if (read_response_) previous_response_ = frame.response;
    previous_ = frame.image;  // same size each frame: a copy into existing storage
    previous_exposure_s_ = frame.exposure_time_s;
    previous_time_s_ = frame.time_s;
    previous_attitude_ = frame.attitude;
    have_previous_ = true;
    return out;
  }
  std::vector<beeloop::MetadataEntry> DoMetadata() const override {
    const double ops = OperationsPerFrame();
    const double rate_hz = 1.0 / context().loop_period_s;
    const beeloop::McuEnergyModel mcu = PricedModel();
    return {{"algorithm", algorithm_ ? algorithm_->Name() : "", {}, 0, 0},
            {"operations_per_frame", "", {ops}, 1, 1},
            {"cost_basis",
             mcu_.basis == beeloop::CostBasis::kInstructions ? "instructions" : "operations",
             {},
             0,
             0},
            {"cycles_per_operation", "", {mcu.cycles_per_op}, 1, 1},
            {"required_clock_MHz", "", {mcu.RequiredClock_MHz(ops * rate_hz)}, 1, 1}};
  }
  /// The cost model (docs/cost-models.md): the microcontroller's package and
  /// static power, and the arithmetic of each frame at the loop rate: the
  /// counted operations priced at the measured instructions of the same code.
  beeloop::CostEstimate DoCost() const override {
    beeloop::CostEstimate c;
    c.mass_mg = mcu_mass_mg_;
    c.power_mW =
        mcu_static_mW_ + PricedModel().Power_mW(OperationsPerFrame() / context().loop_period_s);
    return c;
  }
  /// The energy model for the last run's frames: cost_basis instructions
  /// takes the measured instructions per operation of the algorithm's code on
  /// the ARM binary at this frame size (the nearest measured code for a
  /// three-level LK and OpenCV's: one-level LK's ratio, an estimate).
  beeloop::McuEnergyModel PricedModel() const {
    const double pixels = static_cast<double>(previous_.width()) * previous_.height();
    if (pixels == 0) return mcu_.ForCode(kNaN);
    return mcu_.ForCode(beeloop::MeasuredInstructionsPerOperation(PricedAs(), pixels));
  }
  /// The code measured on the ARM binary that this plugin's arithmetic is priced as.
  virtual beeloop::MeasuredCode PricedAs() const { return beeloop::MeasuredCode::kLucasKanade; }
  /// For the frames of the last run (the sensor's size); NaN before any.
  double OperationsPerFrame() const {
    if (!algorithm_ || previous_.width() == 0) return kNaN;
    const double pixels = static_cast<double>(previous_.width()) * previous_.height();
    if (fit_rates_) {
      // Each pass: the algorithm with its turn warp, and the fit's passes over
      // the field (about 80 operations a pixel for each: two model rows and
      // their rank-one updates of a 4 x 4 system, counted from rigid_motion.cpp).
      const double fit = (1 + rate_options_.robust_iterations) * 80.0 * pixels;
      return (known_rates_ ? 1 : rate_fit_passes_) *
             (algorithm_->OperationsPerFrame(previous_.width(), previous_.height()) +
              TurnPriorOperations(previous_.width(), previous_.height()) + fit);
    }
    return algorithm_->OperationsPerFrame(previous_.width(), previous_.height()) +
           (turn_prior_ ? TurnPriorOperations(previous_.width(), previous_.height()) : 0.0);
  }
  /// What the turn prior adds to a frame's operations, when the algorithm's
  /// own count leaves it out.
  virtual double TurnPriorOperations(int /*width*/, int /*height*/) const { return 0.0; }
  const beeloop::DenseFlowField* DoDenseField() const override {
    return have_dense_ ? &dense_ : nullptr;
  }

 protected:
  /// Every flow plugin's DoConfigure calls this (its parameters are joined
  /// with kMcuCostParams and kMcuHostParams).
  void ReadCostParams(const beeloop::ParameterSet& p) {
    record_turn_ = p.GetBool("record_frame_turn");  // kFlowRecordParams, joined with these
    mcu_ = beeloop::ReadMcuEnergyModel(p);
    mcu_mass_mg_ = p.GetDouble("cost_mcu_mass_mg");
    mcu_static_mW_ = p.GetDouble("cost_mcu_static_mW");
  }
  /// Every plugin calls this last in DoConfigure, when algorithm_ and the
  /// dense and rate-fit settings are read (kFlowRecordParams' `input`).
  void ReadInput(const beeloop::ParameterSet& p) {
    read_response_ = p.GetChoice<bool>("input", {{"image", false}, {"response", true}});
    if (!read_response_) return;
    if (!algorithm_->SupportsResponse()) {
      throw beeloop::ParameterError(
          "input", std::string("expected image: ") + algorithm_->Name() +
                       " reads 8-bit frames only (response: lucas_kanade, image_interpolation)");
    }
    if (keep_dense_ || fit_rates_) {
      throw beeloop::ParameterError(
          "input",
          "expected image with dense_field or rate_fit: response gives the mean flow only");
    }
  }
  /// Every plugin calls this from DoConfigure with its `turn_prior` parameter.
  void UseTurnPrior(bool use) { turn_prior_ = use; }
  /// Dense variants call this from DoConfigure with their `dense_field` parameter.
  void KeepDenseField(bool keep) {
    keep_dense_ = keep;
    have_dense_ = false;
  }
  /// Dense variants call this from DoConfigure (kRateFitParams); `window_px`
  /// is the side over which the field's errors are correlated.
  void ReadRateFitParams(const beeloop::ParameterSet& p, double window_px) {
    enum class Fit { kOff, kOpticalAxis, kThreeAxes, kTranslation };
    const Fit fit = p.GetChoice<Fit>("rate_fit", {{"off", Fit::kOff},
                                                  {"optical_axis", Fit::kOpticalAxis},
                                                  {"three_axes", Fit::kThreeAxes},
                                                  {"translation", Fit::kTranslation}});
    fit_rates_ = fit != Fit::kOff;
    known_rates_ = fit == Fit::kTranslation;
    rate_options_ = {};
    if (fit == Fit::kOpticalAxis) rate_options_.solve_rate = {false, false, true};
    if (known_rates_) rate_options_.solve_rate = {false, false, false};
    rate_options_.correlation_px = window_px;
    const std::vector<double>& n = p.GetDoubleList("rate_fit_plane_normal");
    const double norm = n.size() == 3 ? std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) : 0.0;
    if (!(norm > 1e-6)) {
      throw beeloop::ParameterError("rate_fit_plane_normal",
                                    "expected three numbers, not all zero (a direction)");
    }
    plane_normal_ = {n[0] / norm, n[1] / norm, n[2] / norm};
    ground_plane_ = p.GetChoice<bool>("rate_fit_plane", {{"normal", false}, {"ground", true}});
    rate_fit_passes_ = static_cast<int>(p.GetInt("rate_fit_passes"));
  }

 private:
  beeloop::Image previous_;
  bool read_response_ = false;            ///< input: response
  std::vector<float> previous_response_;  ///< the previous frame's, with read_response_
  double previous_exposure_s_ = kNaN;     ///< NaN compares false: nominal period
  double previous_time_s_ = 0;
  /// Unknown (NaN): no turn prior.
  beeloop::Attitude previous_attitude_ = beeloop::Attitude::Unknown();
  bool have_previous_ = false;
  double last_turn_rad_ = kNaN;
  bool record_turn_ = false;
  bool turn_prior_ = true;
  bool keep_dense_ = false;
  bool have_dense_ = false;
  bool fit_rates_ = false;
  bool known_rates_ = false;  ///< rate_fit: translation (the frame's rates held)
  int rate_fit_passes_ = 2;
  beeloop::flow::RigidMotionOptions rate_options_;
  std::array<double, 3> plane_normal_ = {0, 0, 1};
  bool ground_plane_ = false;  ///< rate_fit_plane: ground (the normal from each frame's attitude)
  beeloop::Vec3 last_rate_ = {kNaN, kNaN, kNaN};
  beeloop::Vec3 last_rate_sigma_ = {kNaN, kNaN, kNaN};
  beeloop::Vec3 last_translation_ = {kNaN, kNaN, kNaN};
  beeloop::flow::DenseField field_;
  beeloop::DenseFlowField dense_;
  beeloop::McuEnergyModel mcu_;
  double mcu_mass_mg_ = kNaN;
  double mcu_static_mW_ = kNaN;
};

template <typename T>
T Narrow(std::int64_t v) {
  return static_cast<T>(v);
}

// ---- lucas_kanade ----
constexpr beeloop::ParamSpec kLucasKanadeParamsOwn[] = {
    {"window_px", beeloop::ParamType::kInt, "px", "5", 3, 31, nullptr,
     "Side of the square summation window (odd)"},
    {"min_eigenvalue", beeloop::ParamType::kDouble, "(levels/px)^2", "1.0", 1e-9, kNaN, nullptr,
     "Smaller eigenvalue of the window-mean structure tensor below which a pixel is left out"},
    {"pyramid_levels", beeloop::ParamType::kInt, "", "3", 1, 6, nullptr,
     "Pyramid levels including full resolution (3: shifts up to 2 px within 0.008 px from 64 "
     "px up, 0.021 px at 32 px; docs/flow-algorithms.md)"},
    {"iterations", beeloop::ParamType::kInt, "", "2", 1, 10, nullptr,
     "Solve-and-warp iterations per level"},
    {"presmooth_sigma_px", beeloop::ParamType::kDouble, "px", "0", 0, 3, nullptr,
     "Gaussian prefilter of both frames before the pyramid (0: none); 0.7 cuts LK's misreading "
     "of small turns of aliased rendered frames 3-6x (docs/flow-algorithms.md)"},
    {"turn_prior", beeloop::ParamType::kBool, "", "true", kNaN, kNaN, nullptr,
     "Warp by the attitude source's turn between frames (a gyro) before solving: a "
     "linearisation point; the flow reported is the whole flow, the turn's included"},
    {"dense_field", beeloop::ParamType::kBool, "", "false", kNaN, kNaN, nullptr,
     "Keep the per-pixel field of each frame (IFlow::DenseField; `beeloop flow --dense`)"},
};
constexpr auto kLucasKanadeParams =
    beeloop::JoinParams(kLucasKanadeParamsOwn, kRateFitParams, beeloop::kMcuCostParams,
                        beeloop::kMcuHostParams, kFlowRecordParams);

class LucasKanadePlugin final : public FlowPlugin {
 private:
  void DoConfigure(const beeloop::ParameterSet& p) override {
    beeloop::flow::LucasKanadeOptions o;
    o.window_px = Narrow<int>(p.GetInt("window_px"));
    if (o.window_px % 2 == 0) {
      throw beeloop::ParameterError("window_px",
                                    "window_px must be odd, got " + std::to_string(o.window_px));
    }
    o.min_eigenvalue = p.GetDouble("min_eigenvalue");
    o.pyramid_levels = Narrow<int>(p.GetInt("pyramid_levels"));
    o.iterations = Narrow<int>(p.GetInt("iterations"));
    o.presmooth_sigma_px = p.GetDouble("presmooth_sigma_px");
    algorithm_ = std::make_unique<beeloop::flow::LucasKanade>(o);
    ReadCostParams(p);
    UseTurnPrior(p.GetBool("turn_prior"));
    KeepDenseField(p.GetBool("dense_field"));
    ReadRateFitParams(p, o.window_px);
    ReadInput(p);
  }
};
BEELOOP_REGISTER_CLASS(beeloop::IFlow, LucasKanadePlugin, "lucas_kanade",
                       "Dense Lucas-Kanade (ours, vectorised), averaged to one vector",
                       kLucasKanadeParams)

// ---- lucas_kanade_opencv ----
constexpr beeloop::ParamSpec kOpenCvParamsOwn[] = {
    {"window_px", beeloop::ParamType::kInt, "px", "21", 3, 63, nullptr, "cv winSize (odd)"},
    {"pyramid_levels", beeloop::ParamType::kInt, "", "3", 0, 8, nullptr, "cv maxLevel"},
    {"grid_step_px", beeloop::ParamType::kInt, "px", "1", 1, 64, nullptr,
     "Spacing of the tracked grid; 1 tracks every pixel"},
    {"grid_points", beeloop::ParamType::kInt, "", "0", 0, 1024, nullptr,
     "When > 0: track about N x N points at any size, spaced min(width, height) / N px "
     "(grid_step_px unused); a resolution sweep then costs alike at every size"},
    {"margin_px", beeloop::ParamType::kInt, "px", "0", 0, 64, nullptr, "Grid border left out"},
    {"max_iterations", beeloop::ParamType::kInt, "", "30", 1, 100, nullptr, "Iterations per level"},
    {"epsilon_px", beeloop::ParamType::kDouble, "px", "0.01", 1e-9, 10, nullptr,
     "Stop when the update is below this"},
    {"min_eigenvalue", beeloop::ParamType::kDouble, "", "1e-4", 0, kNaN, nullptr,
     "cv minEigThreshold"},
    {"turn_prior", beeloop::ParamType::kBool, "", "true", kNaN, kNaN, nullptr,
     "Start each point where the attitude source's turn between frames puts it (a gyro)"},
    {"dense_field", beeloop::ParamType::kBool, "", "false", kNaN, kNaN, nullptr,
     "Keep the tracked grid's flow of each frame (IFlow::DenseField; `beeloop flow --dense`)"},
};
constexpr auto kOpenCvParams =
    beeloop::JoinParams(kOpenCvParamsOwn, kRateFitParams, beeloop::kMcuCostParams,
                        beeloop::kMcuHostParams, kFlowRecordParams);

class LucasKanadeOpenCvPlugin final : public FlowPlugin {
 private:
  void DoConfigure(const beeloop::ParameterSet& p) override {
    beeloop::flow::LucasKanadeOpenCvOptions o;
    o.window_px = Narrow<int>(p.GetInt("window_px"));
    if (o.window_px % 2 == 0) {
      throw beeloop::ParameterError("window_px",
                                    "window_px must be odd, got " + std::to_string(o.window_px));
    }
    o.pyramid_levels = Narrow<int>(p.GetInt("pyramid_levels"));
    o.grid_step_px = Narrow<int>(p.GetInt("grid_step_px"));
    o.grid_points = Narrow<int>(p.GetInt("grid_points"));
    o.margin_px = Narrow<int>(p.GetInt("margin_px"));
    o.max_iterations = Narrow<int>(p.GetInt("max_iterations"));
    o.epsilon_px = p.GetDouble("epsilon_px");
    o.min_eigenvalue = p.GetDouble("min_eigenvalue");
    algorithm_ = std::make_unique<beeloop::flow::LucasKanadeOpenCv>(o);
    ReadCostParams(p);
    UseTurnPrior(p.GetBool("turn_prior"));
    KeepDenseField(p.GetBool("dense_field"));
    // The tracked points are a grid: their errors are independent.
    ReadRateFitParams(p, 1.0);
    ReadInput(p);
  }
};
BEELOOP_REGISTER_CLASS(beeloop::IFlow, LucasKanadeOpenCvPlugin, "lucas_kanade_opencv",
                       "OpenCV pyramidal LK on a dense grid, averaged (the paper's reference)",
                       kOpenCvParams)

// ---- image_interpolation ----
constexpr beeloop::ParamSpec kInterpolationParamsOwn[] = {
    {"shift_px", beeloop::ParamType::kInt, "px", "1", 1, 4, nullptr,
     "Reference shift of the shifted copies (1 = the classic algorithm)"},
    {"border_px", beeloop::ParamType::kInt, "px", "0", 0, 64, nullptr,
     "Extra border left out on each side"},
    {"min_eigenvalue", beeloop::ParamType::kDouble, "(levels/px)^2", "0.05", 1e-9, kNaN, nullptr,
     "Below this the frame counts as textureless (confidence 0)"},
    {"iterations", beeloop::ParamType::kInt, "", "1", 1, 10, nullptr,
     "Solves; each after the first warps the current frame by the estimate and adds the "
     "residual (1 = Srinivasan's one-shot algorithm; docs/flow-algorithms.md)"},
    {"turn_prior", beeloop::ParamType::kBool, "", "false", kNaN, kNaN, nullptr,
     "Warp by the attitude source's turn between frames (a gyro) before every solve, so that "
     "wide, fine images that turn by pixels read right; false = the paper's algorithm "
     "(docs/flow-algorithms.md)"},
};
constexpr auto kInterpolationParams = beeloop::JoinParams(
    kInterpolationParamsOwn, beeloop::kMcuCostParams, beeloop::kMcuHostParams, kFlowRecordParams);

class ImageInterpolationPlugin final : public FlowPlugin {
 private:
  beeloop::MeasuredCode PricedAs() const override {
    return beeloop::MeasuredCode::kImageInterpolation;
  }
  double TurnPriorOperations(int width, int height) const override {
    return static_cast<const beeloop::flow::ImageInterpolation&>(*algorithm_)
        .TurnPriorOperationsPerFrame(width, height);
  }
  void DoConfigure(const beeloop::ParameterSet& p) override {
    beeloop::flow::ImageInterpolationOptions o;
    o.shift_px = Narrow<int>(p.GetInt("shift_px"));
    o.border_px = Narrow<int>(p.GetInt("border_px"));
    o.min_eigenvalue = p.GetDouble("min_eigenvalue");
    o.iterations = Narrow<int>(p.GetInt("iterations"));
    algorithm_ = std::make_unique<beeloop::flow::ImageInterpolation>(o);
    ReadCostParams(p);
    UseTurnPrior(p.GetBool("turn_prior"));
    ReadInput(p);
  }
};
BEELOOP_REGISTER_CLASS(beeloop::IFlow, ImageInterpolationPlugin, "image_interpolation",
                       "Srinivasan's Image Interpolation Algorithm, subpixel", kInterpolationParams)

}  // namespace
