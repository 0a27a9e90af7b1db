// Time of one flow Step of any flow plugin on a run's recorded frames
// (frames.bfl, run.record_frames: true; docs/recording.md), through the
// plugin interface as the loop calls it.
//
//   build/release/bin/beeloop run configs/hover.yaml --set run.record_frames=true
//   build/release/bin/replay_benchmark runs/hover [--set flow.plugin=NAME ...]
//       [--benchmark_min_time=0.5]   (one line)
//
// With no --set the run's own flow plugin and parameters are timed; each
// --set changes the run's configuration as `beeloop replay` does. One
// iteration is one Step on the next fresh loop frame (the frames cycle; the
// plugin is restarted at each wrap so it never sees a jump as motion).
// Counters: px (pixels per frame), ns_per_px (thread CPU time per Step / px).
#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <time.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "beeloop/core/config.hpp"
#include "beeloop/core/errors.hpp"
#include "beeloop/core/flow.hpp"
#include "beeloop/core/frame_log.hpp"
#include "beeloop/core/plugin_loader.hpp"
#include "beeloop/core/simulation.hpp"

namespace {

double ThreadCpuNs() {
  timespec now{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now);
  return static_cast<double>(now.tv_sec) * 1e9 + static_cast<double>(now.tv_nsec);
}

struct Recorded {
  std::string run_dir;
  std::vector<std::string> overrides;
};

Recorded& Arguments() {
  static Recorded recorded;
  return recorded;
}

void BM_FlowOnRecordedFrames(benchmark::State& state) {
  const Recorded& args = Arguments();
  beeloop::PluginLoader loader;
  const beeloop::RunConfig config =
      beeloop::LoadRunConfig(args.run_dir + "/config.yaml", args.overrides, loader,
                             beeloop::OnPluginChange::kDropParameters);
  const beeloop::FrameLogReader log(args.run_dir + "/" + beeloop::FrameLogWriter::kFileName);
  std::vector<beeloop::SensorFrame> frames;
  for (std::size_t i = 0; i < log.size(); ++i) {
    beeloop::FrameRecord r = log.Read(i);
    if (r.phase == beeloop::FramePhase::kLoop && r.frame.fresh)
      frames.push_back(std::move(r.frame));
  }
  if (frames.size() < 2) {
    state.SkipWithError("the run recorded fewer than two fresh loop frames");
    return;
  }
  const std::string& name = config.slots.at(beeloop::IFlow::kSlot).plugin;
  beeloop::PluginPtr<beeloop::IFlow> flow = loader.Create<beeloop::IFlow>(name);
  beeloop::ConfigureSlot(*flow, config, beeloop::IFlow::kSlot);
  beeloop::RunContext context = beeloop::LoopContext(config);
  context.seed = beeloop::DeriveSeed(static_cast<std::uint64_t>(config.run.GetInt("seed")),
                                     beeloop::IFlow::kSlot);
  flow->Start(context);
  std::size_t next = 0;
  const double cpu_start_ns = ThreadCpuNs();
  for (auto _ : state) {
    if (next == frames.size()) {
      state.PauseTiming();
      flow->Stop();
      flow->Start(context);
      next = 0;
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(flow->Step(frames[next++]));
  }
  const double cpu_ns = ThreadCpuNs() - cpu_start_ns;
  flow->Stop();
  const double px = static_cast<double>(frames.front().image.width()) *
                    static_cast<double>(frames.front().image.height());
  state.SetLabel(fmt::format("{} on {} frames {}x{}", name, frames.size(),
                             frames.front().image.width(), frames.front().image.height()));
  state.counters["px"] = px;
  // Thread CPU time (the Step and the rare restarts): other processes on
  // the cores do not count, as in flow_benchmark.
  state.counters["ns_per_px"] = cpu_ns / (static_cast<double>(state.iterations()) * px);
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);  // takes the --benchmark_* flags out
  Recorded& args = Arguments();
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--set") == 0 && i + 1 < argc) {
      args.overrides.emplace_back(argv[++i]);
    } else if (args.run_dir.empty() && argv[i][0] != '-') {
      args.run_dir = argv[i];
    } else {
      std::fprintf(stderr, "replay_benchmark: unexpected argument '%s'\n", argv[i]);
      args.run_dir.clear();
      break;
    }
  }
  if (args.run_dir.empty()) {
    std::fprintf(stderr,
                 "usage: replay_benchmark RUN_DIR [--set SECTION.KEY=VALUE ...] "
                 "[--benchmark_...]\n  RUN_DIR: a run recorded with run.record_frames: true\n");
    return 2;
  }
  try {
    // Checked before timing: bad input is an error message, not a benchmark failure.
    beeloop::PluginLoader loader;
    const beeloop::RunConfig config =
        beeloop::LoadRunConfig(args.run_dir + "/config.yaml", args.overrides, loader,
                               beeloop::OnPluginChange::kDropParameters);
    const beeloop::FrameLogReader log(args.run_dir + "/" + beeloop::FrameLogWriter::kFileName);
    // As `beeloop replay`: the frames were taken at the recorded period.
    if (beeloop::LoopContext(config).loop_period_s != log.loop_period_s()) {
      std::fprintf(stderr, "replay_benchmark: the frames were recorded at a period of %g s, the "
                   "configuration's is %g s (run.loop_rate_hz cannot change)\n",
                   log.loop_period_s(), beeloop::LoopContext(config).loop_period_s);
      return 2;
    }
  } catch (const beeloop::Error& e) {
    std::fprintf(stderr, "replay_benchmark: %s\n", e.what());
    return 2;
  }
  benchmark::RegisterBenchmark("BM_FlowOnRecordedFrames", BM_FlowOnRecordedFrames)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
