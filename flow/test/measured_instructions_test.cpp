// The measured-instruction table the cost model prices by
// (beeloop/core/measured_instructions.hpp) against its two sources: the CSV
// that benchmarks/board_instructions.py wrote from the ARM binary under QEMU,
// and the flow library's own operation counts for the same work.

#include "beeloop/core/measured_instructions.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "beeloop/core/cost_model.hpp"
#include "beeloop/flow/image_interpolation.hpp"
#include "beeloop/flow/lucas_kanade.hpp"

namespace {

using beeloop::InstructionMeasurement;
using beeloop::MeasuredCode;

struct CsvRow {
  std::string algorithm;
  double pixels, instructions, operations, controller_instructions;
};

std::vector<CsvRow> ReadCsv() {
  std::ifstream in(BEELOOP_BOARD_INSTRUCTIONS_CSV);
  EXPECT_TRUE(in) << BEELOOP_BOARD_INSTRUCTIONS_CSV;
  std::string line;
  // The CSV module's lines end in CR LF.
  const auto next_line = [&] {
    if (!std::getline(in, line)) return false;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  };
  next_line();
  std::map<std::string, int> column;
  {
    std::stringstream header(line);
    std::string name;
    for (int i = 0; std::getline(header, name, ','); ++i) column[name] = i;
  }
  std::vector<CsvRow> rows;
  while (next_line()) {
    std::vector<std::string> cells;
    std::stringstream cs(line);
    std::string cell;
    while (std::getline(cs, cell, ',')) cells.push_back(cell);
    rows.push_back({cells.at(column.at("algorithm")), std::stod(cells.at(column.at("pixels"))),
                    std::stod(cells.at(column.at("instructions"))),
                    std::stod(cells.at(column.at("operations"))),
                    std::stod(cells.at(column.at("controller_instructions")))});
  }
  return rows;
}

TEST(MeasuredInstructions, TheTableIsTheCsvTheArmBinaryWrote) {
  const std::vector<CsvRow> rows = ReadCsv();
  ASSERT_EQ(rows.size(), 6u);
  std::vector<double> steps;
  std::size_t matched = 0;
  for (const CsvRow& row : rows) {
    ASSERT_TRUE(row.algorithm == "lucas_kanade" || row.algorithm == "image_interpolation")
        << row.algorithm;
    const auto table = beeloop::MeasuredInstructionTable(row.algorithm == "lucas_kanade"
                                                             ? MeasuredCode::kLucasKanade
                                                             : MeasuredCode::kImageInterpolation);
    bool found = false;
    for (const InstructionMeasurement& m : table) {
      if (m.pixels != row.pixels) continue;
      found = true;
      ++matched;
      EXPECT_EQ(m.instructions, row.instructions) << row.algorithm << " " << row.pixels;
      EXPECT_EQ(m.operations, row.operations) << row.algorithm << " " << row.pixels;
    }
    EXPECT_TRUE(found) << row.algorithm << " at " << row.pixels << " pixels is not in the table";
    steps.push_back(row.controller_instructions);
  }
  // Every row of the table is one of the CSV's.
  EXPECT_EQ(matched, std::size(beeloop::kImageInterpolationMeasured) +
                         std::size(beeloop::kLucasKanadeMeasured));
  // The hover law's step: the mean of the measured cases.
  double sum = 0;
  for (double s : steps) sum += s;
  EXPECT_DOUBLE_EQ(beeloop::kHoverLawInstructionsPerStep, sum / static_cast<double>(steps.size()));
}

TEST(MeasuredInstructions, OperationsAreTheFlowLibrarysOwnCounts) {
  // The board's II is the classic one-shot algorithm; its LK one level, one solve.
  const beeloop::flow::ImageInterpolation ii{beeloop::flow::ImageInterpolationOptions{}};
  beeloop::flow::LucasKanadeOptions one_level;
  one_level.pyramid_levels = 1;
  one_level.iterations = 1;
  const beeloop::flow::LucasKanade lk(one_level);
  for (const InstructionMeasurement& m : beeloop::kImageInterpolationMeasured) {
    const int side = static_cast<int>(std::lround(std::sqrt(m.pixels)));
    EXPECT_EQ(ii.OperationsPerFrame(side, side), m.operations) << side;
  }
  for (const InstructionMeasurement& m : beeloop::kLucasKanadeMeasured) {
    const int side = static_cast<int>(std::lround(std::sqrt(m.pixels)));
    EXPECT_EQ(lk.OperationsPerFrame(side, side), m.operations) << side;
  }
}

TEST(MeasuredInstructions, InterpolatesInLogPixelsAndHoldsBeyond) {
  const auto per_op = [](double pixels) {
    return beeloop::MeasuredInstructionsPerOperation(MeasuredCode::kLucasKanade, pixels);
  };
  const auto& lk = beeloop::kLucasKanadeMeasured;
  EXPECT_DOUBLE_EQ(per_op(1024), lk[0].instructions / lk[0].operations);
  EXPECT_DOUBLE_EQ(per_op(16), lk[0].instructions / lk[0].operations);     // held below
  EXPECT_DOUBLE_EQ(per_op(65536), lk[2].instructions / lk[2].operations);  // held above
  // 2048 pixels is half way from 1024 to 4096 in log pixels.
  EXPECT_DOUBLE_EQ(per_op(2048), 0.5 * (lk[0].instructions / lk[0].operations +
                                        lk[1].instructions / lk[1].operations));
  EXPECT_DOUBLE_EQ(beeloop::MeasuredInstructionsPerPixel(MeasuredCode::kImageInterpolation, 4096),
                   254240.0 / 4096);
  EXPECT_DOUBLE_EQ(beeloop::MeasuredInstructionsPerOperation(MeasuredCode::kHoverLaw, 1),
                   beeloop::kHoverLawInstructionsPerStep / 80);
  EXPECT_DOUBLE_EQ(beeloop::kHoverLawInstructionsPerOperation,
                   beeloop::kHoverLawInstructionsPerStep / 80);
}

TEST(MeasuredInstructions, TheBasisDecidesWhatAnOperationCosts) {
  beeloop::McuEnergyModel m;  // 3.0 V, 84 uA/MHz, 1.5 cycles an operation or an instruction
  m.cycles_per_instruction = 1.2;
  EXPECT_DOUBLE_EQ(m.ForCode(5).cycles_per_op, 6.0);
  EXPECT_DOUBLE_EQ(m.ForCode(5).Power_mW(1e6), 1e6 * 3.0 * 84e-3 * 6.0 * 1e-6);
  m.basis = beeloop::CostBasis::kOperations;
  EXPECT_DOUBLE_EQ(m.ForCode(5).cycles_per_op, 1.5);
}

}  // namespace
