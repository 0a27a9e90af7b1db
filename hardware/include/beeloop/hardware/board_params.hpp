#pragma once
/// The keys the board plugins (board_flow, board_hover) share: where the
/// board is, and what its microcontroller's cycles cost. One definition, so
/// that both read a board and price its work alike.

#include "beeloop/core/cost_model.hpp"
#include "beeloop/core/parameters.hpp"
#include "beeloop/core/plugin_abi.hpp"
#include "beeloop/firmware/protocol.hpp"
#include "beeloop/hardware/shared_board.hpp"

namespace beeloop::hardware {

#define BEELOOP_BOARD_PARAMS_STRINGIFY_(x) #x
#define BEELOOP_BOARD_PARAMS_STRINGIFY(x) BEELOOP_BOARD_PARAMS_STRINGIFY_(x)

inline constexpr double kBoardParamNaN = std::numeric_limits<double>::quiet_NaN();

/// transport, device, baud, connect_timeout_s.
inline constexpr ParamSpec kBoardLinkParams[] = {
    {"transport", ParamType::kString, "", "auto", kBoardParamNaN, kBoardParamNaN,
     "auto|emulated|serial",
     "Where the board is: auto, the board the sensor reads (centeye_firefly, on its emulated "
     "bench or its serial device) when there is one, else the emulated board; emulated, the "
     "firmware core compiled for this host on a pty; serial, a bridge board on `device`. "
     "Slots naming one board share one link"},
    {"device", ParamType::kString, "", "/dev/ttyACM0", kBoardParamNaN, kBoardParamNaN, nullptr,
     "Serial device of the bridge board (transport serial)"},
    {"baud", ParamType::kInt, "baud", BEELOOP_BOARD_PARAMS_STRINGIFY(BEELOOP_LINK_BAUD), 9600,
     4000000, nullptr, "Serial line rate (transport serial; a pty ignores it)"},
    {"connect_timeout_s", ParamType::kDouble, "s", "1", 0.01, 60, nullptr,
     "Longest wait for the board's answer to identify and to the plugin's set-up message"},
};

/// The board's cost (docs/cost-models.md, "Measured instructions"): the
/// microcontroller's supply and run current, the host plugins' keys, and
/// cycles per instruction for a count of instructions.
inline constexpr ParamSpec kBoardCostParams[] = {
    kMcuSupplyParam,
    kMcuCurrentParam,
    kMcuCyclesPerInstructionParam,
};

/// kBoardLinkParams as an endpoint; its emulated link's faults are the plugin's to set.
[[nodiscard]] inline BoardEndpoint ReadBoardEndpoint(const ParameterSet& p) {
  enum class Transport { kAuto, kEmulated, kSerial };
  const Transport t = p.GetChoice<Transport>("transport", {{"auto", Transport::kAuto},
                                                           {"emulated", Transport::kEmulated},
                                                           {"serial", Transport::kSerial}});
  BoardEndpoint e;
  e.sensors_board = t == Transport::kAuto;
  e.emulated = t != Transport::kSerial;
  e.device = p.GetString("device");
  e.baud = static_cast<int>(p.GetInt("baud"));
  e.connect_timeout_s = p.GetDouble("connect_timeout_s");
  return e;
}

/// What the board's cycles cost (kBoardCostParams).
struct BoardEnergy {
  /// The host plugins' energy model, one cycle per operation: a cycle's energy.
  McuEnergyModel per_cycle{.cycles_per_op = 1};
  double cycles_per_instruction = 1.5;
  /// A count from the board: cycles as they are, instructions x cycles_per_instruction.
  [[nodiscard]] double Cycles(double count, bool counts_instructions) const {
    return counts_instructions ? count * cycles_per_instruction : count;
  }
  /// Power of `cycles_per_s`, mW.
  [[nodiscard]] double Power_mW(double cycles_per_s) const {
    return per_cycle.Power_mW(cycles_per_s);
  }
};

[[nodiscard]] inline BoardEnergy ReadBoardEnergy(const ParameterSet& p) {
  BoardEnergy e;
  e.per_cycle.supply_V = p.GetDouble("cost_mcu_supply_V");
  e.per_cycle.run_uA_per_MHz = p.GetDouble("cost_mcu_uA_per_MHz");
  e.cycles_per_instruction = p.GetDouble("cost_mcu_cycles_per_instruction");
  return e;
}

}  // namespace beeloop::hardware
