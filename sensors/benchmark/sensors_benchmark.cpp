// Speed of the LUT build and of one sensor frame (docs/sensor.md, "Performance").
#include <benchmark/benchmark.h>

#include <filesystem>
#include <random>

#include "beeloop/sensors/default_lut.hpp"
#include "beeloop/sensors/firefly_model.hpp"
#include "beeloop/sensors/synthetic_response.hpp"

namespace {

using namespace beeloop::sensors;

std::shared_ptr<const IntensityLut> DefaultModelLut() {
  static const auto lut = std::make_shared<const IntensityLut>(
      BuildLutFromSamples(SampleSyntheticModel(SyntheticResponseModel{})));
  return lut;
}

void BM_BuildLutFromSamples(benchmark::State& state) {
  const auto samples = SampleSyntheticModel(SyntheticResponseModel{});
  for (auto _ : state) benchmark::DoNotOptimize(BuildLutFromSamples(samples));
  state.counters["samples"] = static_cast<double>(samples.size());
}
BENCHMARK(BM_BuildLutFromSamples)->Unit(benchmark::kMillisecond)->Iterations(3);

// What every run pays at start-up: loading the default LUT file (format 3:
// mapped, XXH3-checked, used in place; docs/sensor.md). The file is in the
// page cache after the first iteration, as for every run but a machine's first.
void BM_LoadDefaultLut(benchmark::State& state) {
  const std::filesystem::path file = FindLut();
  for (auto _ : state) benchmark::DoNotOptimize(IntensityLut::Load(file));
}
BENCHMARK(BM_LoadDefaultLut)->Unit(benchmark::kMillisecond);

// A textured scene: smooth colour gradients plus a checkerboard, like a rendered floor.
beeloop::Image Scene(int w, int h, bool random_colours) {
  beeloop::Image rgb(w, h, 3);
  std::mt19937 rng(1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int c = 0; c < 3; ++c) {
        rgb.at(x, y, c) = random_colours
                              ? static_cast<std::uint8_t>(rng())
                              : static_cast<std::uint8_t>(
                                    (x * 3 + y * (c + 1) + ((x / 8 + y / 8) % 2) * 90) % 256);
      }
    }
  }
  return rgb;
}

void BM_Process(benchmark::State& state, bool noise, bool random_colours) {
  const int r = static_cast<int>(state.range(0));
  FireflyConfig config;
  config.square_resolution_px = r;
  config.bin_rows = config.bin_cols = static_cast<int>(state.range(1));
  if (noise) {
    config.fpn_offset_sigma_codes = 1.0;
    config.temporal_noise_sigma_codes = 1.0;
  }
  FireflyModel model(DefaultModelLut(), config);
  const beeloop::Image rgb = Scene(r, r, random_colours);
  beeloop::Image out;
  for (auto _ : state) {
    model.Process(rgb, &out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * r * r);
}
BENCHMARK_CAPTURE(BM_Process, scene, false, false)
    ->Args({32, 1})
    ->Args({64, 1})
    ->Args({128, 1})
    ->Args({256, 1})
    ->Args({256, 4});
BENCHMARK_CAPTURE(BM_Process, random_colours, false, true)->Args({64, 1});
BENCHMARK_CAPTURE(BM_Process, scene_noise, true, false)->Args({64, 1});

}  // namespace

BENCHMARK_MAIN();
