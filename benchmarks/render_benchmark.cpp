// Render() of the default meadow scene at the hover pose, pixel integration and
// read-back included. Run: build/bin/render_benchmark
// The scene is found under $BEELOOP_DATA_DIR, else <exe>/../share/beeloop (the
// build tree and install tree layouts).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>

#include "beeloop/environment/renderer.hpp"

namespace {

using beeloop::environment::CameraPose;
using beeloop::environment::CameraSpec;
using beeloop::environment::Downsample;
using beeloop::environment::PixelIntegration;
using beeloop::environment::Renderer;
using beeloop::environment::RendererOptions;

std::filesystem::path DataRoot() {
  if (std::getenv("BEELOOP_DATA_ROOT") != nullptr) {
    std::cerr << "render_benchmark: BEELOOP_DATA_ROOT is no longer read; set BEELOOP_DATA_DIR "
                 "(the share/beeloop folder) instead\n";
    std::exit(2);
  }
  if (const char* env = std::getenv("BEELOOP_DATA_DIR"); env != nullptr && *env != '\0') return env;
  return std::filesystem::canonical("/proc/self/exe").parent_path().parent_path() / "share" /
         "beeloop";
}

Renderer& SharedRenderer(Downsample downsample) {
  auto make = [](Downsample d) {
    RendererOptions o;
    o.downsample = d;
    auto r = Renderer::Create(o);
    r->LoadScene(
        beeloop::environment::LoadSceneFile(beeloop::environment::DefaultScenePath(DataRoot())));
    return r;
  };
  static std::unique_ptr<Renderer> automatic = make(Downsample::kAuto);
  static std::unique_ptr<Renderer> gpu = make(Downsample::kGpu);
  static std::unique_ptr<Renderer> cpu = make(Downsample::kCpu);
  return downsample == Downsample::kGpu ? *gpu : downsample == Downsample::kCpu ? *cpu : *automatic;
}

/// `height_m`: camera Z. At the hover height (0.5 m) the hill hides the sky; at
/// 30 m, above the hill, the sky fills the upper half of the view.
void Run(benchmark::State& state, Downsample downsample, int supersample,
         PixelIntegration integration = CameraSpec{}.integration, double height_m = 0.5) {
  Renderer& r = SharedRenderer(downsample);
  CameraSpec spec;
  spec.resolution_px = static_cast<int>(state.range(0));
  spec.fov_deg = 90.0;
  if (supersample > 0) spec.supersample = supersample;
  spec.integration = integration;
  beeloop::Image out;
  int i = 0;
  for (auto _ : state) {
    // A small drift each frame so nothing can be cached between frames.
    r.RenderInto(spec, CameraPose::Planar({0.001 * (i++ % 100), 0.0, height_m}, 0.0), out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetLabel(
      r.GlRenderer() + (r.DownsamplesOnGpu() ? ", GPU average" : ", CPU average") +
      (integration == PixelIntegration::kMultisample ? ", multisample" : ", supersample") + " " +
      std::to_string(spec.supersample) + ", " + std::to_string(r.SceneTriangleCount()) +
      " triangles");
}

// Default settings: what a sensor gets.
void BM_Render(benchmark::State& state) { Run(state, Downsample::kAuto, 0); }
BENCHMARK(BM_Render)->Arg(32)->Arg(64)->Arg(128)->Arg(256)->Unit(benchmark::kMicrosecond);

// Each integration mode at the factor a sensor would use: exact supersampling
// 4 x 4 (16 shaded samples per pixel) and 4x multisampling at the output
// resolution (supersample 2: 2 x 2 coverage samples, one shaded).
void BM_RenderSupersample4(benchmark::State& state) {
  Run(state, Downsample::kAuto, 4, PixelIntegration::kSupersample);
}
void BM_RenderSupersample2(benchmark::State& state) {
  Run(state, Downsample::kAuto, 2, PixelIntegration::kSupersample);
}
void BM_RenderMultisample2(benchmark::State& state) {
  Run(state, Downsample::kAuto, 2, PixelIntegration::kMultisample);
}
void BM_RenderPointSampled(benchmark::State& state) { Run(state, Downsample::kAuto, 1); }
BENCHMARK(BM_RenderSupersample4)
    ->Arg(32)
    ->Arg(64)
    ->Arg(128)
    ->Arg(256)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RenderSupersample2)
    ->Arg(32)
    ->Arg(64)
    ->Arg(128)
    ->Arg(256)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RenderMultisample2)
    ->Arg(32)
    ->Arg(64)
    ->Arg(128)
    ->Arg(256)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RenderPointSampled)
    ->Arg(32)
    ->Arg(64)
    ->Arg(128)
    ->Arg(256)
    ->Unit(benchmark::kMicrosecond);

// The sky in view: the frame is read back, the sky drawn and the frame read
// again (the renderer draws the sky only if a sample is uncovered).
void BM_RenderSupersample2SkyInView(benchmark::State& state) {
  Run(state, Downsample::kAuto, 2, PixelIntegration::kSupersample, 30.0);
}
BENCHMARK(BM_RenderSupersample2SkyInView)->Arg(64)->Unit(benchmark::kMicrosecond);

// Supersample factor at 64 px: the cost of pixel integration.
void BM_Render64Supersample(benchmark::State& state) {
  state.counters["supersample"] = static_cast<double>(state.range(1));
  Run(state, Downsample::kAuto, static_cast<int>(state.range(1)), PixelIntegration::kSupersample);
}
void BM_Render64Multisample(benchmark::State& state) {
  state.counters["supersample"] = static_cast<double>(state.range(1));
  Run(state, Downsample::kAuto, static_cast<int>(state.range(1)), PixelIntegration::kMultisample);
}
BENCHMARK(BM_Render64Supersample)
    ->Args({64, 1})
    ->Args({64, 2})
    ->Args({64, 4})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Render64Multisample)->Args({64, 2})->Args({64, 4})->Unit(benchmark::kMicrosecond);

// Where the averaging runs.
void BM_RenderGpuAverage(benchmark::State& state) {
  Run(state, Downsample::kGpu, 4, PixelIntegration::kSupersample);
}
void BM_RenderCpuAverage(benchmark::State& state) {
  Run(state, Downsample::kCpu, 4, PixelIntegration::kSupersample);
}
BENCHMARK(BM_RenderGpuAverage)->Arg(64)->Arg(128)->Unit(benchmark::kMicrosecond);

// Start-up: what a run's environment costs before its first frame, a second
// renderer in the process (EGL display initialised, LLVM loaded) creating its
// context, loading the default scene (mip levels, the models' parse in a
// child process) and drawing its first 64 px frame (the shaders' compile).
void BM_StartRendererAndScene(benchmark::State& state) {
  const auto scene =
      beeloop::environment::LoadSceneFile(beeloop::environment::DefaultScenePath(DataRoot()));
  for (auto _ : state) {
    auto r = Renderer::Create();
    r->LoadScene(scene);
    CameraSpec spec;
    benchmark::DoNotOptimize(r->Render(spec, CameraPose::Planar({0.0, 0.0, 0.5}, 0.0)).data());
  }
}
BENCHMARK(BM_StartRendererAndScene)->Unit(benchmark::kMillisecond)->Iterations(5);
BENCHMARK(BM_RenderCpuAverage)->Arg(64)->Arg(128)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  // One render thread unless the user chose: the figures are per core
  // (docs/environment.md, "Threads").
  ::setenv("LP_NUM_THREADS", "0", /*overwrite=*/0);
  benchmark::Initialize(&argc, argv);
  const std::string renderer = SharedRenderer(Downsample::kAuto).Description();
  std::cout << "renderer: " << renderer << "\n";
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
