#pragma once
/// The slot table: the six slots, in the order data flows through a tick.
///
/// Each interface names its slot (`IFlow::kSlot`, ...); this is the one list
/// of them. Configuration sections, the loader's listing, the run's
/// metadata and the scheduler's components all follow it (SlotNames()).

#include <array>

#include "beeloop/core/controller.hpp"
#include "beeloop/core/environment.hpp"
#include "beeloop/core/flow.hpp"
#include "beeloop/core/imu.hpp"
#include "beeloop/core/plant.hpp"
#include "beeloop/core/sensor.hpp"

namespace beeloop {

inline constexpr std::array<const char*, 6> kSlots = {IEnvironment::kSlot, ISensor::kSlot,
                                                      IImu::kSlot,         IFlow::kSlot,
                                                      IController::kSlot,  IPlant::kSlot};

/// A slot a configuration may leave out, and the plugin it then gets: the
/// vehicle's attitude source defaults to the true attitude (the paper's
/// set-up), so every configuration written before the slot existed runs as it did.
inline constexpr const char* kDefaultImuPlugin = "ideal";

}  // namespace beeloop
