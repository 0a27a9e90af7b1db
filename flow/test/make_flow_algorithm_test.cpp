#include "beeloop/flow/make_flow_algorithm.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

namespace beeloop::flow {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(MakeFlowAlgorithmTest, BuildsEachAlgorithmUnderItsName) {
  for (const std::string name : {"lucas_kanade", "lucas_kanade_opencv", "image_interpolation"}) {
    const auto algorithm = MakeFlowAlgorithm(name);
    ASSERT_NE(algorithm, nullptr);
    EXPECT_EQ(algorithm->Name(), name);
  }
}

TEST(MakeFlowAlgorithmTest, UnknownNameListsTheKnownOnes) {
  EXPECT_THAT([] { (void)MakeFlowAlgorithm("horn_schunck"); },
              ThrowsMessage<std::invalid_argument>(AllOf(HasSubstr("'horn_schunck'"),
                                                         HasSubstr("lucas_kanade_opencv"),
                                                         HasSubstr("image_interpolation"))));
}

}  // namespace
}  // namespace beeloop::flow
