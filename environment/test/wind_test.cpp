#include "beeloop/environment/wind.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace beeloop::environment {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

GustSpec Gust(GustKind kind) {
  GustSpec g;
  g.kind = kind;
  g.start_s = 2.0;
  g.rise_s = 0.5;
  g.peak_mps = 3.0;
  return g;
}

// The rise written out independently of the implementation.
double Rise(double t, double t0, double l, double v) {
  return v / 2.0 * (1.0 - std::cos(std::numbers::pi * (t - t0) / l));
}

TEST(WindTest, ImpulseFollowsTheOneMinusCosineFormula) {
  const WindModel wind(Gust(GustKind::kImpulse));
  for (double t = 0.0; t < 5.0; t += 0.01) {
    double expected = 0.0;
    if (t >= 2.0 && t < 2.5) expected = Rise(t, 2.0, 0.5, 3.0);
    if (t >= 2.5 && t < 3.0)
      expected = 3.0 / 2.0 * (1.0 + std::cos(std::numbers::pi * (t - 2.5) / 0.5));
    EXPECT_NEAR(wind.WindVelocityWorld(t).x(), expected, 1e-12) << "t = " << t;
    EXPECT_EQ(wind.WindVelocityWorld(t).y(), 0.0);
    EXPECT_EQ(wind.WindVelocityWorld(t).z(), 0.0);
  }
}

TEST(WindTest, ImpulsePeaksAtRiseEndAndReturnsToZero) {
  const WindModel wind(Gust(GustKind::kImpulse));
  EXPECT_NEAR(wind.WindVelocityWorld(2.5).x(), 3.0, 1e-12);
  EXPECT_NEAR(wind.WindVelocityWorld(2.5 - 1e-9).x(), 3.0, 1e-6);
  EXPECT_EQ(wind.WindVelocityWorld(3.0).x(), 0.0);
  EXPECT_NEAR(wind.WindVelocityWorld(3.0 - 1e-9).x(), 0.0, 1e-6);
  EXPECT_EQ(wind.WindVelocityWorld(1.999).x(), 0.0);
  EXPECT_EQ(wind.WindVelocityWorld(100.0).x(), 0.0);
}

TEST(WindTest, ProfilesAreContinuous) {
  for (GustKind kind : {GustKind::kImpulse, GustKind::kStep}) {
    const WindModel wind(Gust(kind));
    for (double t = 1.0; t < 4.0; t += 1e-4) {
      const double jump =
          std::abs(wind.WindVelocityWorld(t + 1e-4).x() - wind.WindVelocityWorld(t).x());
      // Steepest slope of the rise is pi V / (2 L) = 9.42 m/s^2.
      ASSERT_LE(jump, 9.5e-4) << ToString(kind) << " at t = " << t;
    }
  }
}

TEST(WindTest, StepHoldsThePeak) {
  const WindModel wind(Gust(GustKind::kStep));
  EXPECT_NEAR(wind.WindVelocityWorld(2.25).x(), Rise(2.25, 2.0, 0.5, 3.0), 1e-12);
  EXPECT_NEAR(wind.WindVelocityWorld(2.25).x(), 1.5, 1e-12);
  for (double t : {2.5, 3.0, 10.0, 1000.0}) EXPECT_EQ(wind.WindVelocityWorld(t).x(), 3.0);
  EXPECT_EQ(wind.WindVelocityWorld(1.0).x(), 0.0);
}

TEST(WindTest, NoneAndConstant) {
  EXPECT_EQ(WindModel().WindVelocityWorld(1.0), Eigen::Vector3d::Zero());
  EXPECT_EQ(WindModel(Gust(GustKind::kNone)).WindVelocityWorld(2.5), Eigen::Vector3d::Zero());
  const WindModel constant(Gust(GustKind::kConstant));
  EXPECT_EQ(constant.WindVelocityWorld(0.0).x(), 3.0);
  EXPECT_EQ(constant.WindVelocityWorld(-5.0).x(), 3.0);
}

TEST(WindTest, DirectionIsNormalisedAndGustsAdd) {
  GustSpec up = Gust(GustKind::kConstant);
  up.direction_world = GustSpec::DirectionFromAzimuthElevation(0.0, 90.0);
  GustSpec diagonal = Gust(GustKind::kStep);
  diagonal.direction_world = {2.0, 0.0, 2.0};
  const WindModel wind({up, diagonal});
  const Eigen::Vector3d v = wind.WindVelocityWorld(10.0);
  EXPECT_NEAR(v.x(), 3.0 / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(v.y(), 0.0, 1e-12);
  EXPECT_NEAR(v.z(), 3.0 + 3.0 / std::sqrt(2.0), 1e-12);
}

TEST(WindTest, AzimuthAndElevationPointTheGustInThreeDimensions) {
  // Azimuth from +X towards +Y, elevation above the horizontal.
  const Eigen::Vector3d d = GustSpec::DirectionFromAzimuthElevation(45.0, 10.0);
  const double c = std::cos(10.0 * std::numbers::pi / 180.0);
  EXPECT_NEAR(d.x(), c / std::sqrt(2.0), 1e-15);
  EXPECT_NEAR(d.y(), c / std::sqrt(2.0), 1e-15);
  EXPECT_NEAR(d.z(), std::sin(10.0 * std::numbers::pi / 180.0), 1e-15);
  // The default and azimuth 0 keep the gust of Table I along +X, bit for bit.
  EXPECT_EQ(GustSpec::DirectionFromAzimuthElevation(0.0, 0.0), Eigen::Vector3d::UnitX());
  EXPECT_EQ(GustSpec::DirectionFromAzimuthElevation(90.0, 0.0).y(), 1.0);
  GustSpec side = Gust(GustKind::kConstant);
  side.direction_world = GustSpec::DirectionFromAzimuthElevation(90.0, 0.0);
  EXPECT_NEAR(WindModel(side).WindVelocityWorld(0.0).y(), 3.0, 1e-15);
}

TEST(WindTest, BadParametersAreRejected) {
  GustSpec g = Gust(GustKind::kImpulse);
  g.rise_s = 0.0;
  EXPECT_THAT([&] { WindModel w(g); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("rise_s > 0")));
  g = Gust(GustKind::kStep);
  g.direction_world = Eigen::Vector3d::Zero();
  EXPECT_THAT([&] { WindModel w(g); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("direction")));
  EXPECT_THAT([] { (void)ParseGustKind("gusty"); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("found 'gusty'")));
  EXPECT_EQ(ParseGustKind("impulse"), GustKind::kImpulse);
  EXPECT_EQ(ParseGustKind(ToString(GustKind::kStep)), GustKind::kStep);
}

}  // namespace
}  // namespace beeloop::environment
