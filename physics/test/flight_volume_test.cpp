#include "beeloop/physics/flight_volume.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <limits>
#include <stdexcept>

namespace beeloop::physics {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(FlightVolumeTest, ClassifiesStates) {
  const FlightVolume volume{-1.0, 1.0, 0.0, 2.0};
  EXPECT_EQ(CheckFlight(volume, PlanarState{0.0, 1.0}), FlightStatus::kInside);
  EXPECT_EQ(CheckFlight(volume, PlanarState{0.0, -0.01}), FlightStatus::kHitGround);
  EXPECT_EQ(CheckFlight(volume, PlanarState{1.5, 1.0}), FlightStatus::kLeftVolume);
  EXPECT_EQ(CheckFlight(volume, PlanarState{-1.5, 1.0}), FlightStatus::kLeftVolume);
  EXPECT_EQ(CheckFlight(volume, PlanarState{0.0, 2.5}), FlightStatus::kLeftVolume);
  // Ground has precedence over the sides.
  EXPECT_EQ(CheckFlight(volume, PlanarState{5.0, -1.0}), FlightStatus::kHitGround);
}

// Each side is its own bound: a box need not be centred on the origin.
TEST(FlightVolumeTest, AnOffCentreBoxUsesBothOfItsSides) {
  const FlightVolume volume{0.5, 3.0, 0.2, 1.0};
  EXPECT_EQ(CheckFlight(volume, PlanarState{0.4, 0.5}), FlightStatus::kLeftVolume);
  EXPECT_EQ(CheckFlight(volume, PlanarState{0.6, 0.5}), FlightStatus::kInside);
  EXPECT_EQ(CheckFlight(volume, PlanarState{2.9, 0.5}), FlightStatus::kInside);
  EXPECT_EQ(CheckFlight(volume, PlanarState{3.1, 0.5}), FlightStatus::kLeftVolume);
  EXPECT_EQ(CheckFlight(volume, PlanarState{1.0, 0.1}), FlightStatus::kHitGround);
  EXPECT_EQ(CheckFlight(volume, PlanarState{1.0, 1.1}), FlightStatus::kLeftVolume);
}

TEST(FlightVolumeTest, NonFiniteIsDivergedNotACrash) {
  const FlightVolume volume;
  PlanarState s{0.0, 1.0};
  s.zdot_world_mps = std::numeric_limits<double>::infinity();
  EXPECT_EQ(CheckFlight(volume, s), FlightStatus::kDiverged);
  s = PlanarState{std::numeric_limits<double>::quiet_NaN(), -5.0};
  EXPECT_EQ(CheckFlight(volume, s), FlightStatus::kDiverged);
}

TEST(FlightVolumeTest, NamesAreReadable) {
  EXPECT_EQ(ToString(FlightStatus::kInside), "inside");
  EXPECT_EQ(ToString(FlightStatus::kHitGround), "hit_ground");
  EXPECT_EQ(ToString(FlightStatus::kLeftVolume), "left_volume");
  EXPECT_EQ(ToString(FlightStatus::kDiverged), "diverged");
}

TEST(FlightVolumeTest, ValidateRejectsEmptyBox) {
  EXPECT_NO_THROW(FlightVolume{}.Validate());
  const FlightVolume inverted{1.0, -1.0, 0.0, 1.0};
  EXPECT_THAT([&] { inverted.Validate(); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("x_min_m < x_max_m, found [1, -1]")));
  const FlightVolume not_finite{-1.0, 1.0, 0.0, std::numeric_limits<double>::quiet_NaN()};
  EXPECT_THAT([&] { not_finite.Validate(); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("z_min_m < z_max_m")));
}

}  // namespace
}  // namespace beeloop::physics
