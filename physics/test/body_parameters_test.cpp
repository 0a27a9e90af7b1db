#include "beeloop/physics/body_parameters.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace beeloop::physics {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(BodyParametersTest, DefaultsAreThePapersValues) {
  const BodyParameters p;
  EXPECT_DOUBLE_EQ(p.mass_kg, 500e-6);           // "approximately 500 mg"
  EXPECT_DOUBLE_EQ(p.inertia_zz_kgm2, 1.31e-9);  // 1.31 g mm^2 = 1.31e-3 kg * 1e-6 m^2
  EXPECT_DOUBLE_EQ(p.air_density_kgpm3, 1.2);
  EXPECT_DOUBLE_EQ(p.drag_coefficient, 1.05);
  EXPECT_DOUBLE_EQ(p.area_m2, 1e-4);  // 1 cm^2
  EXPECT_NO_THROW(p.Validate());
}

TEST(BodyParametersTest, TerminalVelocityMatchesFormula) {
  const BodyParameters p;
  // sqrt(2 m g / (rho C A)) written out independently of the helper.
  const double expected = std::sqrt(2.0 * 500e-6 * 9.81 / (1.2 * 1.05 * 1e-4));
  EXPECT_NEAR(p.TerminalVelocityMps(), expected, 1e-12);
  EXPECT_NEAR(p.WeightN(), 4.905e-3, 1e-15);
}

TEST(BodyParametersTest, ValidateNamesTheBadField) {
  BodyParameters p;
  p.mass_kg = 0.0;
  EXPECT_THAT([&] { p.Validate(); }, ThrowsMessage<std::invalid_argument>(HasSubstr(
                                         "mass_kg: expected a finite value > 0, found 0")));
  p = BodyParameters{};
  p.inertia_zz_kgm2 = -1.0;
  EXPECT_THAT([&] { p.Validate(); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("inertia_zz_kgm2")));
  p = BodyParameters{};
  p.area_m2 = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT([&] { p.Validate(); }, ThrowsMessage<std::invalid_argument>(HasSubstr("area_m2")));
  p = BodyParameters{};
  p.gravity_mps2 = std::numeric_limits<double>::infinity();
  EXPECT_THAT([&] { p.Validate(); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("gravity_mps2")));
  p = BodyParameters{};
  p.air_density_kgpm3 = -1.2;
  EXPECT_THAT([&] { p.Validate(); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("air_density_kgpm3")));
  p = BodyParameters{};
  p.drag_coefficient = 0.0;
  EXPECT_THAT([&] { p.Validate(); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("drag_coefficient")));
}

}  // namespace
}  // namespace beeloop::physics
