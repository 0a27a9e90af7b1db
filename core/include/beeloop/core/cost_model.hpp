#pragma once
/// The power of arithmetic on the vehicle's microcontroller, for components
/// whose cost is computation (flow, controller): operations per frame, times
/// frames per second, times the energy of an operation on a named target.
/// Figures, units and sources: docs/cost-models.md. Every figure is a
/// parameter with a documented default, so a study can sweep the target.

#include <limits>

#include "beeloop/core/parameters.hpp"
#include "beeloop/core/plugin_abi.hpp"

namespace beeloop {

/// How counted operations become core cycles (`cost_basis`).
enum class CostBasis {
  /// The ARM binary's measured instructions per operation for the same code
  /// (measured_instructions.hpp) x cycles_per_instruction.
  kInstructions,
  /// cycles_per_op a counted operation (beeloop 0.x's model).
  kOperations,
};

/// The target's energy per operation.
struct McuEnergyModel {
  double supply_V = 3.0;
  /// Run-mode supply current per MHz of core clock, uA/MHz.
  double run_uA_per_MHz = 84;
  /// Core cycles per counted operation (loads, stores and loop overhead
  /// included: the counts are of arithmetic only). ForCode replaces it under
  /// CostBasis::kInstructions.
  double cycles_per_op = 1.5;
  CostBasis basis = CostBasis::kInstructions;
  /// Cortex-M4 core cycles per instruction (ARM DDI 0439B; docs/cost-models.md).
  double cycles_per_instruction = 1.5;

  /// This model for code that executes `instructions_per_op` instructions per
  /// counted operation on the part (MeasuredInstructionsPerOperation): under
  /// kInstructions its cycles per operation are instructions_per_op x
  /// cycles_per_instruction; under kOperations it is this model. A plugin
  /// with no measured figure for its code uses the model as it is
  /// (cycles_per_op) whatever the basis.
  [[nodiscard]] McuEnergyModel ForCode(double instructions_per_op) const {
    McuEnergyModel m = *this;
    if (basis == CostBasis::kInstructions) {
      m.cycles_per_op = instructions_per_op * cycles_per_instruction;
    }
    return m;
  }

  /// Energy of one counted operation, nJ: V x (uA/MHz) x cycles, since
  /// 1 uA/MHz is 1 pC per cycle.
  [[nodiscard]] double EnergyPerOp_nJ() const {
    return supply_V * run_uA_per_MHz * 1e-3 * cycles_per_op;
  }
  /// Power of `ops_per_s` operations a second, mW.
  [[nodiscard]] double Power_mW(double ops_per_s) const {
    return ops_per_s * EnergyPerOp_nJ() * 1e-6;
  }
  /// Core clock the work needs, MHz.
  [[nodiscard]] double RequiredClock_MHz(double ops_per_s) const {
    return ops_per_s * cycles_per_op * 1e-6;
  }
};

inline constexpr double kCostNaN = std::numeric_limits<double>::quiet_NaN();

/// The target's supply and run current: the energy of one core cycle. One
/// definition for every table that prices cycles (kMcuCostParams here, the
/// board plugins' own in hardware/board_params.hpp).
inline constexpr ParamSpec kMcuSupplyParam = {"cost_mcu_supply_V",
                                              ParamType::kDouble,
                                              "V",
                                              "3.0",
                                              0.5,
                                              5,
                                              nullptr,
                                              "Cost model: the microcontroller's supply voltage"};
inline constexpr ParamSpec kMcuCurrentParam = {
    "cost_mcu_uA_per_MHz",
    ParamType::kDouble,
    "uA/MHz",
    "84",
    0.1,
    10000,
    nullptr,
    "Cost model: its run-mode current per MHz of clock (STM32L452 84, STM32F407 238, Apollo3 6)"};
/// Cycles per instruction, for a count of instructions: the board's, or the
/// measured instructions the host plugins' operations stand for.
inline constexpr ParamSpec kMcuCyclesPerInstructionParam = {
    "cost_mcu_cycles_per_instruction",
    ParamType::kDouble,
    "",
    "1.5",
    0.5,
    10,
    nullptr,
    "Cost model: Cortex-M4 core cycles per instruction, 1.5 from the II loop's instructions "
    "and ARM DDI 0439B's cycle table (docs/cost-models.md)"};

/// The target's parameters, shared by the flow and controller plugins
/// (join them to a plugin's own with beeloop::JoinParams, plugin.hpp). Defaults: an STM32L452
/// (Cortex-M4F, 84 uA/MHz) at 3.0 V (docs/cost-models.md).
inline constexpr ParamSpec kMcuCostParams[] = {
    kMcuSupplyParam,
    kMcuCurrentParam,
    {"cost_basis", ParamType::kString, "", "instructions", kCostNaN, kCostNaN,
     "instructions|operations",
     "Cost model: `instructions`, the counted operations x the ARM binary's measured "
     "instructions per operation for the same code x cost_mcu_cycles_per_instruction; "
     "`operations`, the counted operations x cost_mcu_cycles_per_op (beeloop 0.x)"},
    kMcuCyclesPerInstructionParam,
    {"cost_mcu_cycles_per_op", ParamType::kDouble, "", "1.5", 0.1, 100, nullptr,
     "Cost model, cost_basis operations: core cycles per counted arithmetic operation (memory "
     "and loop overhead in)"},
};

/// The microcontroller itself, counted once, in the flow slot (the
/// controller runs on the same part): its package's mass and the power it
/// draws whatever the load (clock tree, regulator, peripherals, the link).
inline constexpr ParamSpec kMcuHostParams[] = {
    {"cost_mcu_mass_mg", ParamType::kDouble, "mg", "11", 0, 10000, nullptr,
     "Cost model: mass of the microcontroller's package (a wafer-level chip-scale part)"},
    {"cost_mcu_static_mW", ParamType::kDouble, "mW", "1", 0, 10000, nullptr,
     "Cost model: the microcontroller's power beside the arithmetic"},
};

[[nodiscard]] inline McuEnergyModel ReadMcuEnergyModel(const ParameterSet& p) {
  McuEnergyModel m;
  m.supply_V = p.GetDouble("cost_mcu_supply_V");
  m.run_uA_per_MHz = p.GetDouble("cost_mcu_uA_per_MHz");
  m.cycles_per_op = p.GetDouble("cost_mcu_cycles_per_op");
  m.basis = p.GetChoice<CostBasis>("cost_basis", {{"instructions", CostBasis::kInstructions},
                                                  {"operations", CostBasis::kOperations}});
  m.cycles_per_instruction = p.GetDouble("cost_mcu_cycles_per_instruction");
  return m;
}

}  // namespace beeloop
