#include "beeloop/flow/make_flow_algorithm.hpp"

#include <stdexcept>
#include <string>

#include "beeloop/flow/image_interpolation.hpp"
#include "beeloop/flow/lucas_kanade.hpp"
#include "beeloop/flow/lucas_kanade_opencv.hpp"

namespace beeloop::flow {

std::unique_ptr<FlowAlgorithm> MakeFlowAlgorithm(std::string_view name) {
  if (name == "lucas_kanade") return std::make_unique<LucasKanade>();
  if (name == "lucas_kanade_opencv") return std::make_unique<LucasKanadeOpenCv>();
  if (name == "image_interpolation") return std::make_unique<ImageInterpolation>();
  throw std::invalid_argument(
      "MakeFlowAlgorithm: expected one of lucas_kanade, lucas_kanade_opencv, "
      "image_interpolation, found '" +
      std::string(name) + "'");
}

}  // namespace beeloop::flow
