#pragma once
/// What a board plugin (board_flow, board_hover) keeps of its slot's answers
/// in a run, by one set of rules: a lost answer is counted by kind and the
/// slot holds its last value, more than max_consecutive_losses in a row end
/// the run, and the board's own cost of the answers it reports is averaged.

#include <fmt/format.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "beeloop/core/errors.hpp"
#include "beeloop/core/types.hpp"
#include "beeloop/firmware/protocol.hpp"
#include "beeloop/hardware/board_params.hpp"

namespace beeloop::hardware {

class BoardAnswers {
 public:
  /// `noun`: what the answers are, plural ("flows", "commands"): the metadata's
  /// NOUN_lost keys and the error's words.
  explicit BoardAnswers(const char* noun = "answers", std::int64_t max_consecutive_losses = 10)
      : noun_(noun), max_consecutive_losses_(max_consecutive_losses) {}

  /// A lost answer: counted by kind and kept as this tick's. Throws
  /// beeloop::Error ("WHO at t = T s: N NOUN in a row lost (KIND): ...") when
  /// it is more than max_consecutive_losses in a row.
  void Lost(FrameLoss loss, const std::string& who, double time_s) {
    last_loss_ = loss;
    last_compute_us_ = last_cycles_ = kNaN;
    ++lost_by_kind_[static_cast<std::size_t>(loss)];
    if (++consecutive_losses_ > max_consecutive_losses_) {
      throw Error(fmt::format(
          "{} at t = {} s: {} {} in a row lost ({}): more than max_consecutive_losses ({})", who,
          time_s, consecutive_losses_, noun_, ToString(loss), max_consecutive_losses_));
    }
  }
  /// An answer and its cost on the board (`cycles` firmware::FlowPayload::
  /// kUnknown when the board counts none; instructions when
  /// `counts_instructions`). `averaged`: whether it enters the means (a flow
  /// without a previous frame computed nothing).
  void Answered(std::uint32_t compute_us, std::uint32_t cycles, bool counts_instructions,
                bool averaged, const BoardEnergy& energy) {
    last_loss_ = FrameLoss::kNone;
    consecutive_losses_ = 0;
    const bool counted = cycles != firmware::FlowPayload::kUnknown;
    last_compute_us_ = compute_us;
    last_cycles_ = counted ? cycles : kNaN;
    if (!averaged) return;
    compute_us_sum_ += compute_us;
    ++answered_;
    if (counted) {
      cycles_sum_ += energy.Cycles(cycles, counts_instructions);
      ++counted_;
      counts_instructions_ = counts_instructions;
    }
  }

  /// The recorder's columns (loss: the FrameLoss code, 0 for none; the last
  /// answer's compute_us and cycles, NaN when lost or not counted).
  [[nodiscard]] static std::vector<std::string> RecordColumns() {
    return {"loss", "compute_us", "cycles"};
  }
  void RecordValues(std::vector<double>* out) const {
    out->insert(out->end(), {static_cast<double>(last_loss_), last_compute_us_, last_cycles_});
  }
  /// NOUN_lost_KIND for every kind, NOUN_lost in all, and mean_compute_us.
  void AppendMetadata(std::vector<MetadataEntry>* m) const {
    m->push_back({"mean_compute_us", "", {answered_ ? compute_us_sum_ / answered_ : kNaN}, 1, 1});
    std::uint64_t lost = 0;
    for (int k = 1; k < kFrameLossKinds; ++k) {
      const std::uint64_t n = lost_by_kind_[static_cast<std::size_t>(k)];
      lost += n;
      m->push_back({fmt::format("{}_lost_{}", noun_, ToString(static_cast<FrameLoss>(k))),
                    "",
                    {static_cast<double>(n)},
                    1,
                    1});
    }
    m->push_back({fmt::format("{}_lost", noun_), "", {static_cast<double>(lost)}, 1, 1});
  }

  /// Core cycles per answer over those the board counted (instructions
  /// priced by BoardEnergy); NaN when it counted none.
  [[nodiscard]] double MeanCycles() const {
    return counted_ > 0 ? cycles_sum_ / static_cast<double>(counted_) : kNaN;
  }
  /// Whether the board's counts were instructions (QEMU's -icount).
  [[nodiscard]] bool counts_instructions() const { return counts_instructions_; }

 private:
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const char* noun_;
  std::int64_t max_consecutive_losses_;
  std::array<std::uint64_t, kFrameLossKinds> lost_by_kind_{};
  std::int64_t consecutive_losses_ = 0;
  FrameLoss last_loss_ = FrameLoss::kNone;
  double last_compute_us_ = kNaN;
  double last_cycles_ = kNaN;
  double compute_us_sum_ = 0;
  std::uint64_t answered_ = 0;
  double cycles_sum_ = 0;
  std::uint64_t counted_ = 0;
  bool counts_instructions_ = false;
};

}  // namespace beeloop::hardware
