#include "beeloop/sensors/gaussian_sampler.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace beeloop::sensors {
namespace {

TEST(GaussianSampler, SameSeedSameSequenceAndReseedRestarts) {
  GaussianSampler a(42), b(42), c(43);
  std::vector<double> first;
  for (int i = 0; i < 101; ++i) {
    const double v = a.Next();
    first.push_back(v);
    EXPECT_EQ(v, b.Next());
  }
  int differing = 0;
  for (int i = 0; i < 101; ++i) differing += c.Next() != first[i];
  EXPECT_GT(differing, 95);
  a.Reseed(42);
  for (int i = 0; i < 101; ++i) EXPECT_EQ(a.Next(), first[i]);
}

TEST(GaussianSampler, MomentsAreStandardNormal) {
  GaussianSampler s(1);
  constexpr int kCount = 200000;
  double sum = 0, sum2 = 0, sum4 = 0;
  int within_one = 0;
  for (int i = 0; i < kCount; ++i) {
    const double v = s.Next();
    sum += v;
    sum2 += v * v;
    sum4 += v * v * v * v;
    within_one += std::abs(v) < 1.0;
  }
  const double mean = sum / kCount;
  const double var = sum2 / kCount - mean * mean;
  // Standard errors: mean 1/sqrt(n) = 0.0022, variance sqrt(2/n) = 0.0032; 5 sigma bounds.
  EXPECT_NEAR(mean, 0.0, 0.011);
  EXPECT_NEAR(var, 1.0, 0.016);
  EXPECT_NEAR(sum4 / kCount, 3.0, 0.1);                                  // kurtosis of a normal
  EXPECT_NEAR(static_cast<double>(within_one) / kCount, 0.6827, 0.006);  // P(|z| < 1)
}

TEST(DeriveSeed, StreamsDiffer) {
  EXPECT_NE(DeriveSeed(0, 1), DeriveSeed(0, 2));
  EXPECT_NE(DeriveSeed(0, 1), DeriveSeed(1, 1));
  EXPECT_EQ(DeriveSeed(5, 3), DeriveSeed(5, 3));
}

}  // namespace
}  // namespace beeloop::sensors
