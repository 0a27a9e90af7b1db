#pragma once
/// Convenience factory: an algorithm by its YAML name, with default options.

#include <memory>
#include <string_view>

#include "beeloop/flow/flow_algorithm.hpp"

namespace beeloop::flow {

/// "lucas_kanade", "lucas_kanade_opencv" or "image_interpolation", default options.
/// @throws std::invalid_argument naming the known algorithms for any other name.
std::unique_ptr<FlowAlgorithm> MakeFlowAlgorithm(std::string_view name);

}  // namespace beeloop::flow
