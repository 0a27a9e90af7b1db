// The loop's cheap stages, per tick of the hover job (100 Hz loop, 10 kHz
// plant), through the bundled plugins as the scheduler calls them:
//
//   build/release/bin/loop_benchmark --benchmark_min_time=0.5
//
// - BM_PlantTick/<integrator>/<wind>: 100 plant steps of planar_body. The
//   wind is either one value for the whole tick (ConstantWind) or the 1 - cos
//   gust evaluated wherever the integrator asks (as the scheduler's
//   environment wind is: RK4 asks four times a step). The aim is <= 3 us per tick
//   (docs/performance.md).
// - BM_ControllerTick: one hover_controller Step (estimate + u = -K x).
// One iteration is one tick. Read the CPU column on a shared machine, and
// compare binaries in the same minutes.
#include <benchmark/benchmark.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "beeloop/core/controller.hpp"
#include "beeloop/core/plant.hpp"
#include "beeloop/core/plugin_loader.hpp"
#include "beeloop/testing/plugin_harness.hpp"

namespace {

/// The paper's 1 - cos discrete gust along X: 3 m/s peak over 1 s from t = 2 s.
class GustWind final : public beeloop::WindField {
 public:
  [[nodiscard]] beeloop::Wind At(double time_s, const beeloop::BodyState&) const override {
    const double u = std::clamp((time_s - 2.0) / 1.0, 0.0, 1.0);
    return {{1.5 * (1 - std::cos(2 * 3.14159265358979323846 * u)), 0.0, 0.0}};
  }
};

void BM_PlantTick(benchmark::State& state, const char* integrator, bool gust) {
  auto plant = beeloop::testing::LoadPlugin<beeloop::IPlant>(
      beeloop::BundledPluginDirectory(), "planar_body", {std::string("integrator=") + integrator});
  const beeloop::RunContext context = beeloop::testing::HoverContext();
  plant.component->Configure(plant.params);
  plant.component->Start(context);
  const beeloop::ConstantWind calm(beeloop::Wind{{0.5, 0.0, 0.0}});
  const GustWind gusty;
  const beeloop::WindField& wind = gust ? static_cast<const beeloop::WindField&>(gusty) : calm;
  // Hover thrust: the body stays inside its flight volume for every iteration.
  const beeloop::Command hover = beeloop::Command::Planar(500e-6 * 9.81, 0.0);
  constexpr int kSteps = 100;
  double t = 0;
  for (auto _ : state) {
    for (int j = 0; j < kSteps; ++j) {
      benchmark::DoNotOptimize(plant.component->Step(t, context.plant_step_s, hover, wind));
      t += context.plant_step_s;
    }
    if (t > 100) {  // keep the state bounded over long runs
      state.PauseTiming();
      plant.component->Stop();
      plant.component->Start(context);
      t = 0;
      state.ResumeTiming();
    }
  }
  plant.component->Stop();
}

void BM_ControllerTick(benchmark::State& state) {
  auto controller = beeloop::testing::LoadPlugin<beeloop::IController>(
      beeloop::BundledPluginDirectory(), "hover_controller", {"flow_gain=config"});
  controller.component->Configure(controller.params);
  controller.component->Start(beeloop::testing::HoverContext());
  beeloop::ControlInput input;
  input.period_s = 0.01;
  input.flow.flow_x_px_per_s = 3.0;
  input.flow.flow_y_px_per_s = -1.0;
  input.flow.confidence = 1.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(controller.component->Step(input));
    input.time_s += input.period_s;
  }
  controller.component->Stop();
}

}  // namespace

BENCHMARK_CAPTURE(BM_PlantTick, euler / constant, "euler", false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, euler / gust, "euler", true)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, rk4 / constant, "rk4", false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, rk4 / gust, "rk4", true)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ControllerTick)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
