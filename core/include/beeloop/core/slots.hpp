#pragma once
/// The slot table: the five slots, in the order data flows through a tick.
///
/// Each interface names its slot (`IFlow::kSlot`, ...); this is the one list
/// of them. Configuration sections, the loader's listing, the run's
/// metadata and the scheduler's components all follow it (SlotNames()).

#include <array>

#include "beeloop/core/controller.hpp"
#include "beeloop/core/environment.hpp"
#include "beeloop/core/flow.hpp"
#include "beeloop/core/plant.hpp"
#include "beeloop/core/sensor.hpp"

namespace beeloop {

inline constexpr std::array<const char*, 5> kSlots = {
    IEnvironment::kSlot, ISensor::kSlot, IFlow::kSlot, IController::kSlot, IPlant::kSlot};

}  // namespace beeloop
