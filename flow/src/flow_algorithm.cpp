#include "beeloop/flow/flow_algorithm.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace beeloop::flow {
namespace {

template <typename View>
std::string SizeText(View image) {
  return std::to_string(image.width) + "x" + std::to_string(image.height);
}

std::ptrdiff_t Stride(ImageView image) { return image.stride_bytes; }
std::ptrdiff_t Stride(ResponseView image) { return image.stride; }

// The checks of both input kinds; `stride_name` is the view's field.
template <typename View>
void CheckViews(const std::string& who, View previous, View current, int minimum,
                const char* stride_name) {
  if (previous.empty() || current.empty()) {
    throw std::invalid_argument(who + "expected two non-empty images, found previous " +
                                SizeText(previous) + (previous.data ? "" : " (null data)") +
                                " and current " + SizeText(current) +
                                (current.data ? "" : " (null data)"));
  }
  if (previous.width != current.width || previous.height != current.height) {
    throw std::invalid_argument(who + "expected images of the same size, found previous " +
                                SizeText(previous) + " and current " + SizeText(current));
  }
  if (Stride(previous) < previous.width || Stride(current) < current.width) {
    throw std::invalid_argument(
        who + "expected " + stride_name + " >= width " + std::to_string(previous.width) +
        ", found " + std::to_string(Stride(previous)) + " and " + std::to_string(Stride(current)));
  }
  if (previous.width < minimum || previous.height < minimum) {
    throw std::invalid_argument(who + "expected images of at least " + std::to_string(minimum) +
                                "x" + std::to_string(minimum) + " px, found " + SizeText(previous));
  }
}

// The public contract promises finite output whatever happens inside.
FlowResult Sanitised(FlowResult result) {
  if (!std::isfinite(result.dx_px) || !std::isfinite(result.dy_px) ||
      !std::isfinite(result.confidence) || result.valid_pixels <= 0) {
    return FlowResult{};
  }
  result.confidence = std::clamp(result.confidence, 0.0, 1.0);
  if (result.confidence == 0.0) return FlowResult{};
  if (!std::isfinite(result.rotation_dx_px_per_rad) ||
      !std::isfinite(result.rotation_dy_px_per_rad)) {
    result.rotation_dx_px_per_rad = std::numeric_limits<double>::quiet_NaN();
    result.rotation_dy_px_per_rad = std::numeric_limits<double>::quiet_NaN();
  }
  return result;
}

}  // namespace

void DenseField::Reset(int new_width, int new_height) {
  width = new_width;
  height = new_height;
  const auto count = static_cast<std::size_t>(new_width) * static_cast<std::size_t>(new_height);
  u_px.assign(count, 0.0F);
  v_px.assign(count, 0.0F);
  valid.assign(count, 0);
}

void FlowAlgorithm::SetFocalRatio(double focal_x_over_focal_y) {
  if (!std::isfinite(focal_x_over_focal_y) || focal_x_over_focal_y <= 0.0) {
    throw std::invalid_argument(std::string(Name()) +
                                ": expected a finite focal ratio > 0 (focal_x / focal_y), found " +
                                std::to_string(focal_x_over_focal_y));
  }
  focal_ratio_ = focal_x_over_focal_y;
}

void FlowAlgorithm::SetTurnPrior(double turn_rad) {
  if (!std::isfinite(turn_rad)) {
    throw std::invalid_argument(std::string(Name()) + ": expected a finite turn prior, found " +
                                std::to_string(turn_rad));
  }
  turn_prior_rad_ = turn_rad;
}

void FlowAlgorithm::CheckInputs(ImageView previous, ImageView current) const {
  CheckViews(std::string(Name()) + ": ", previous, current, MinimumSizePx(), "stride_bytes");
}

void FlowAlgorithm::CheckInputs(ResponseView previous, ResponseView current) const {
  CheckViews(std::string(Name()) + ": ", previous, current, MinimumSizePx(), "stride");
}

FlowResult FlowAlgorithm::Compute(ImageView previous, ImageView current) {
  CheckInputs(previous, current);
  return Sanitised(DoCompute(previous, current));
}

FlowResult FlowAlgorithm::ComputeResponse(ResponseView previous, ResponseView current) {
  if (!SupportsResponse()) {
    throw std::logic_error(std::string(Name()) +
                           ": ComputeResponse is not supported (it reads 8-bit frames only)");
  }
  CheckInputs(previous, current);
  return Sanitised(DoComputeResponse(previous, current));
}

FlowResult FlowAlgorithm::ComputeDense(ImageView previous, ImageView current, DenseField* field) {
  if (field == nullptr) {
    throw std::invalid_argument(std::string(Name()) +
                                ": ComputeDense expected a DenseField, found nullptr");
  }
  if (!SupportsDense()) {
    throw std::logic_error(std::string(Name()) + ": ComputeDense is not supported");
  }
  CheckInputs(previous, current);
  // assign() keeps the capacity, so this allocates only when the size grows.
  field->Reset(previous.width, previous.height);
  const FlowResult result = Sanitised(DoComputeDense(previous, current, field));
  if (result.valid_pixels == 0) field->Reset(previous.width, previous.height);
  return result;
}

FlowResult FlowAlgorithm::DoComputeDense(ImageView /*previous*/, ImageView /*current*/,
                                         DenseField* /*field*/) {
  throw std::logic_error(std::string(Name()) + ": ComputeDense is not supported");
}

FlowResult FlowAlgorithm::DoComputeResponse(ResponseView /*previous*/, ResponseView /*current*/) {
  throw std::logic_error(std::string(Name()) + ": ComputeResponse is not supported");
}

double FlowAlgorithm::OperationsPerFrame(int, int) const {
  return std::numeric_limits<double>::quiet_NaN();
}

}  // namespace beeloop::flow
