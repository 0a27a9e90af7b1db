// The cost models (docs/cost-models.md) through a real run: every shipped
// plugin reports a mass and a power, and each equals the figure worked out by
// hand from the documented defaults.

#include "beeloop/core/cost_model.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>

#include "beeloop/sensors/firefly_cost.hpp"
#include "beeloop/testing/run_command.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;

TEST(CostModel, EnergyPerOperationIsVoltsTimesCurrentPerClockTimesCycles) {
  beeloop::McuEnergyModel m;                                    // 3.0 V, 84 uA/MHz, 1.5 cycles
  EXPECT_DOUBLE_EQ(m.EnergyPerOp_nJ(), 3.0 * 84 * 1e-3 * 1.5);  // 0.378 nJ
  EXPECT_DOUBLE_EQ(m.Power_mW(1e6), 0.378);                     // a million a second
  EXPECT_DOUBLE_EQ(m.RequiredClock_MHz(1e6), 1.5);
  m.run_uA_per_MHz = 6;  // an Apollo3
  m.supply_V = 3.3;
  m.cycles_per_op = 1;
  EXPECT_NEAR(m.Power_mW(1e8), 1.98, 1e-12);
}

TEST(CostModel, SensorPowerFollowsTheSamplesItReads) {
  beeloop::sensors::FireflyCostModel s{7.9, 1, 5, 1, 1, 2.5};
  EXPECT_DOUBLE_EQ(s.Mass_mg(), 13.9);
  EXPECT_DOUBLE_EQ(s.Power_mW(64 * 64, 100), 1 + 4096 * 100 * 3.5e-6);
  EXPECT_DOUBLE_EQ(s.Power_mW(32 * 32, 100) - 1, (s.Power_mW(64 * 64, 100) - 1) / 4);
}

class CostOfARunTest : public ::testing::Test {
 protected:
  YAML::Node Run(const std::string& extra) {
    const fs::path out = dir_.path() / "run";
    const auto r = beeloop::testing::RunCommand(
        BEELOOP_CLI, fmt::format("run configs/hover.yaml -o '{}' -q --set run.plot=false "
                                 "--set run.duration_s=0.5 {}",
                                 out.string(), extra));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return YAML::LoadFile((out / "metadata.json").string())["components"];
  }
  const beeloop::testing::TempDir dir_{"cost"};
};

// The ARM binary's measured instructions per counted operation
// (docs/data/board_instructions.csv), and a cycle's energy at 3.0 V and
// 84 uA/MHz: an instruction at 1.5 cycles is 0.378 nJ.
constexpr double kLk64PerOp = 3125480.0 / 344064;  // LK, one level, 64 x 64
constexpr double kLk32PerOp = 639600.0 / 86016;    // LK, 32 x 32
constexpr double kIi64PerOp = 254240.0 / 50312;    // II, 64 x 64
constexpr double kHoverLawPerOp = (280 + 280 + 240 + 240 + 240 + 260) / 6.0 / 80;
constexpr double kInstruction_nJ = 3.0 * 84e-3 * 1.5;

TEST_F(CostOfARunTest, EverySlotReportsTheHandWorkedFigure) {
  const YAML::Node c = Run("");
  // sensor: 7.9 + 1 + 5 mg; 1 mW + 64 x 64 samples x 100 Hz x (1 + 2.5) nJ.
  EXPECT_DOUBLE_EQ(c["sensor"]["mass_mg"].as<double>(), 13.9);
  EXPECT_DOUBLE_EQ(c["sensor"]["power_mW"].as<double>(), 1 + 4096 * 100 * 3.5e-6);
  // flow (LK, 64 px): the MCU's 11 mg; 1 mW + 943,616 operations x 9.08
  // instructions each x 100 Hz x 0.378 nJ.
  EXPECT_DOUBLE_EQ(c["flow"]["mass_mg"].as<double>(), 11);
  EXPECT_NEAR(c["flow"]["power_mW"].as<double>(),
              1 + 943616 * kLk64PerOp * 100 * kInstruction_nJ * 1e-6, 1e-9);
  EXPECT_EQ(c["flow"]["details"]["operations_per_frame"].as<double>(), 943616);
  EXPECT_EQ(c["flow"]["details"]["cost_basis"].as<std::string>(), "instructions");
  EXPECT_NEAR(c["flow"]["details"]["required_clock_MHz"].as<double>(),
              943616 * kLk64PerOp * 1.5 * 100 * 1e-6, 1e-9);
  // controller: 80 operations a tick, the hover law's measured 257 instructions.
  EXPECT_DOUBLE_EQ(c["controller"]["mass_mg"].as<double>(), 0);
  EXPECT_NEAR(c["controller"]["power_mW"].as<double>(),
              80 * kHoverLawPerOp * 100 * kInstruction_nJ * 1e-6, 1e-12);
  EXPECT_DOUBLE_EQ(c["plant"]["mass_mg"].as<double>(), 80);
  EXPECT_DOUBLE_EQ(c["plant"]["power_mW"].as<double>(), 115);
  EXPECT_DOUBLE_EQ(c["environment"]["mass_mg"].as<double>(), 0);
  EXPECT_DOUBLE_EQ(c["environment"]["power_mW"].as<double>(), 0);
}

// rigid_hover with its flow estimator and three sensors: the law (150), the
// filter's prediction (920) and an update per sensor (1100) a tick, priced at
// the planar hover law's measured instructions per operation (an estimate).
TEST_F(CostOfARunTest, TheSixDofControllerIsPricedAtTheHoverLawsRatio) {
  const fs::path out = dir_.path() / "rigid";
  const auto r = beeloop::testing::RunCommand(
      BEELOOP_CLI, fmt::format("run configs/hover_3d_flow_three.yaml -o '{}' -q --set "
                               "run.plot=false --set run.duration_s=0.3",
                               out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const YAML::Node c = YAML::LoadFile((out / "metadata.json").string())["components"];
  const double operations = 150 + 920 + 3 * 1100.0;
  EXPECT_NEAR(c["controller"]["power_mW"].as<double>(),
              operations * kHoverLawPerOp * 100 * kInstruction_nJ * 1e-6, 1e-12);
}

// cost_basis: operations is beeloop 0.x's model: 1.5 cycles a counted operation.
TEST_F(CostOfARunTest, TheOperationsBasisIsTheCountTimesCyclesPerOperation) {
  const YAML::Node c =
      Run("--set flow.cost_basis=operations --set controller.cost_basis=operations");
  const double op_nJ = 0.378;
  EXPECT_NEAR(c["flow"]["power_mW"].as<double>(), 1 + 943616 * 100 * op_nJ * 1e-6, 1e-9);
  EXPECT_EQ(c["flow"]["details"]["cost_basis"].as<std::string>(), "operations");
  EXPECT_NEAR(c["controller"]["power_mW"].as<double>(), 80 * 100 * op_nJ * 1e-6, 1e-12);
  const YAML::Node faster = Run("--set flow.cost_mcu_cycles_per_instruction=1.0");
  EXPECT_NEAR(faster["flow"]["power_mW"].as<double>(),
              1 + 943616 * kLk64PerOp * 100 * 3.0 * 84e-3 * 1.0 * 1e-6, 1e-9);
}

// The parameters are the model: II is cheaper than LK, binning cuts the
// sensor's read-out, and a target's current per MHz scales the compute.
TEST_F(CostOfARunTest, DesignChoicesMoveTheCost) {
  const double lk = Run("")["flow"]["power_mW"].as<double>();
  // Srinivasan's one-shot II (the paper's, the default), then three solves,
  // each further one a warp and a solve (35 operations a pixel).
  const YAML::Node ii = Run("--set flow.plugin=image_interpolation");
  const double one_shot = 13.0 * 62 * 62 + 5 * 62 + 30;
  const double ii_nJ = kIi64PerOp * kInstruction_nJ;
  EXPECT_NEAR(ii["flow"]["power_mW"].as<double>(), 1 + one_shot * 100 * ii_nJ * 1e-6, 1e-9);
  EXPECT_LT(ii["flow"]["power_mW"].as<double>() - 1, (lk - 1) / 30);
  const YAML::Node iterated = Run("--set flow.plugin=image_interpolation --set flow.iterations=3");
  EXPECT_NEAR(iterated["flow"]["power_mW"].as<double>(),
              1 + (one_shot + 2 * (35.0 * 62 * 62 + 5 * 62 + 30)) * 100 * ii_nJ * 1e-6, 1e-9);
  EXPECT_LT(iterated["flow"]["power_mW"].as<double>() - 1, (lk - 1) / 2);
  const YAML::Node binned = Run("--set sensor.bin_rows=2 --set sensor.bin_cols=2");
  EXPECT_DOUBLE_EQ(binned["sensor"]["power_mW"].as<double>(), 1 + 1024 * 100 * 3.5e-6);
  // A 32 x 32 frame: LK's operations there at the 32 px measurement's ratio.
  const double ops32 = binned["flow"]["details"]["operations_per_frame"].as<double>();
  EXPECT_NEAR(binned["flow"]["power_mW"].as<double>(),
              1 + ops32 * kLk32PerOp * 100 * kInstruction_nJ * 1e-6, 1e-9);
  // 64 x 32 (2048 pixels): half way from 32 x 32 to 64 x 64 in log pixels.
  const YAML::Node half = Run("--set sensor.bin_rows=2");
  const double ops2048 = half["flow"]["details"]["operations_per_frame"].as<double>();
  EXPECT_NEAR(half["flow"]["power_mW"].as<double>(),
              1 + ops2048 * 0.5 * (kLk32PerOp + kLk64PerOp) * 100 * kInstruction_nJ * 1e-6, 1e-9);
  const YAML::Node apollo = Run("--set flow.cost_mcu_uA_per_MHz=6");
  EXPECT_NEAR(apollo["flow"]["power_mW"].as<double>() - 1, (lk - 1) * 6 / 84, 1e-9);
}

}  // namespace
