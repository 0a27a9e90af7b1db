// Time per frame and mean-flow error of every flow algorithm, with OpenCV's
// dense methods as baselines, on one core (cv::setNumThreads(1)).
//
//   build/release/bin/flow_benchmark --benchmark_min_time=0.2
//
// Every benchmark measures the same exactly-rendered pair per size: the
// analytic texture (seed 2024) moved by (0.8, -0.5) px. Counters: px (pixels
// per frame), ns_per_px (thread CPU time per frame / px), err_px (|mean flow -
// true shift|, px). Read the CPU column on a shared machine.
#include <benchmark/benchmark.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/video/tracking.hpp>
#include <span>
#include <vector>

#include "beeloop/flow/image_interpolation.hpp"
#include "beeloop/flow/lucas_kanade.hpp"
#include "beeloop/flow/lucas_kanade_opencv.hpp"
#include "beeloop/flow/rigid_motion.hpp"
#include "beeloop/flow/synthetic.hpp"

namespace {

using beeloop::Image;
using beeloop::flow::FlowAlgorithm;
using beeloop::flow::FlowResult;

constexpr double kShiftXPx = 0.8;
constexpr double kShiftYPx = -0.5;

struct Pair {
  Image previous;
  Image current;
};

const Pair& PairOfSize(int size) {
  static std::map<int, Pair> pairs;
  auto it = pairs.find(size);
  if (it == pairs.end()) {
    const beeloop::flow::SyntheticTexture texture(2024);
    it = pairs
             .emplace(size, Pair{texture.Render(size, size),
                                 texture.Render(size, size, kShiftXPx, kShiftYPx)})
             .first;
  }
  return it->second;
}

cv::Mat AsMat(const Image& image) {
  return {image.height(), image.width(), CV_8UC1, const_cast<std::uint8_t*>(image.data())};
}

// CPU time of this thread, ns: the benchmarks are single-threaded, so this is
// the work done, unaffected by other processes sharing the cores.
double ThreadCpuNs() {
  timespec now{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now);
  return static_cast<double>(now.tv_sec) * 1e9 + static_cast<double>(now.tv_nsec);
}

void SetCounters(benchmark::State& state, int size, double cpu_ns, double dx_px, double dy_px) {
  const double px = static_cast<double>(size) * size;
  state.counters["px"] = px;
  state.counters["ns_per_px"] = cpu_ns / (static_cast<double>(state.iterations()) * px);
  state.counters["err_px"] = std::hypot(dx_px - kShiftXPx, dy_px - kShiftYPx);
}

void RunFlowAlgorithm(benchmark::State& state, FlowAlgorithm& algorithm) {
  cv::setNumThreads(1);
  const int size = static_cast<int>(state.range(0));
  const Pair& pair = PairOfSize(size);
  FlowResult result = algorithm.Compute(pair.previous.view(), pair.current.view());  // warm-up
  const double start_ns = ThreadCpuNs();
  for (auto _ : state) {
    result = algorithm.Compute(pair.previous.view(), pair.current.view());
    benchmark::DoNotOptimize(result);
  }
  SetCounters(state, size, ThreadCpuNs() - start_ns, result.dx_px, result.dy_px);
}

void BM_LucasKanade(benchmark::State& state) {
  beeloop::flow::LucasKanade algorithm;
  RunFlowAlgorithm(state, algorithm);
}

void BM_LucasKanadeSingleLevel(benchmark::State& state) {
  beeloop::flow::LucasKanadeOptions options;
  options.pyramid_levels = 1;
  options.iterations = 1;
  beeloop::flow::LucasKanade algorithm(options);
  RunFlowAlgorithm(state, algorithm);
}

// The default with the 0.7 px prefilter (docs/flow-algorithms.md, "Small
// motions on rendered frames").
void BM_LucasKanadePrefiltered(benchmark::State& state) {
  beeloop::flow::LucasKanadeOptions options;
  options.presmooth_sigma_px = 0.7;
  beeloop::flow::LucasKanade algorithm(options);
  RunFlowAlgorithm(state, algorithm);
}

void BM_ImageInterpolation(benchmark::State& state) {
  beeloop::flow::ImageInterpolation algorithm;
  RunFlowAlgorithm(state, algorithm);
}

// The paper's reference: OpenCV pyramidal LK tracking every pixel.
void BM_LucasKanadeOpenCvEveryPixel(benchmark::State& state) {
  beeloop::flow::LucasKanadeOpenCv algorithm;
  RunFlowAlgorithm(state, algorithm);
}

// Baseline: the same on a sparse 4 px grid.
void BM_LucasKanadeOpenCvGrid4(benchmark::State& state) {
  beeloop::flow::LucasKanadeOpenCvOptions options;
  options.grid_step_px = 4;
  beeloop::flow::LucasKanadeOpenCv algorithm(options);
  RunFlowAlgorithm(state, algorithm);
}

void RunDenseOpenCv(benchmark::State& state, cv::DenseOpticalFlow* dis, bool farneback) {
  cv::setNumThreads(1);
  const int size = static_cast<int>(state.range(0));
  const Pair& pair = PairOfSize(size);
  const cv::Mat previous = AsMat(pair.previous);
  const cv::Mat current = AsMat(pair.current);
  cv::Mat flow;
  auto run = [&] {
    if (farneback) {
      // OpenCV's documented example parameters.
      cv::calcOpticalFlowFarneback(previous, current, flow, 0.5, 3, 15, 3, 5, 1.2, 0);
    } else {
      dis->calc(previous, current, flow);
    }
  };
  run();
  const double start_ns = ThreadCpuNs();
  for (auto _ : state) {
    run();
    benchmark::DoNotOptimize(flow.data);
  }
  const double cpu_ns = ThreadCpuNs() - start_ns;
  const cv::Scalar mean = cv::mean(flow);  // averaged like the paper's LK
  SetCounters(state, size, cpu_ns, mean[0], mean[1]);
}

void BM_OpenCvDisUltrafast(benchmark::State& state) {
  const int size = static_cast<int>(state.range(0));
  auto dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_ULTRAFAST);
  // The presets assume large frames (finest scale 2 leaves a 16x16 field at
  // 64 px); compute at full resolution with an 8 px patch. OpenCV 4.6 derives
  // the coarsest scale as round(log2(size / (4 patch))), which is >= the
  // finest scale 0 for every size here (reported as "coarsest_scale").
  constexpr int kPatchPx = 8;
  dis->setFinestScale(0);
  dis->setPatchSize(kPatchPx);
  dis->setPatchStride(4);
  RunDenseOpenCv(state, dis.get(), false);
  state.counters["coarsest_scale"] =
      std::max(0, static_cast<int>(std::log2(size / (4.0 * kPatchPx)) + 0.5));
}

void BM_OpenCvFarneback(benchmark::State& state) { RunDenseOpenCv(state, nullptr, true); }

// The body-rate fit alone (FitRigidMotion: the rate about the optical axis
// and the translation, two Huber passes) on LK's dense field of the pair.
void BM_RigidMotionFit(benchmark::State& state) {
  const int size = static_cast<int>(state.range(0));
  const Pair& pair = PairOfSize(size);
  beeloop::flow::LucasKanade lk;
  beeloop::flow::DenseField field;
  (void)lk.ComputeDense(pair.previous.view(), pair.current.view(), &field);
  beeloop::flow::RigidFlowView view;
  view.width = field.width;
  view.height = field.height;
  view.u_px_per_s = field.u_px;
  view.v_px_per_s = field.v_px;
  view.valid = field.valid;
  view.focal_x_px = view.focal_y_px = 0.5 * size;
  beeloop::flow::RigidMotionOptions options;
  options.solve_rate = {false, false, true};
  options.correlation_px = 5;
  const double start_ns = ThreadCpuNs();
  for (auto _ : state) {
    auto fit = beeloop::flow::FitRigidMotion(std::span(&view, 1), options);
    benchmark::DoNotOptimize(fit);
  }
  SetCounters(state, size, ThreadCpuNs() - start_ns, kShiftXPx, kShiftYPx);
}

// What `rate_fit: optical_axis` costs a frame: LK with its dense field and
// the fit, twice (rate_fit_passes 2), against BM_LucasKanade's one LK.
void BM_LucasKanadeWithRateFit(benchmark::State& state) {
  cv::setNumThreads(1);
  const int size = static_cast<int>(state.range(0));
  const Pair& pair = PairOfSize(size);
  beeloop::flow::LucasKanade lk;
  beeloop::flow::DenseField field;
  std::vector<float> u, v;
  beeloop::flow::RigidFlowView geometry;
  geometry.focal_x_px = geometry.focal_y_px = 0.5 * size;
  beeloop::flow::RigidMotionOptions options;
  options.solve_rate = {false, false, true};
  options.correlation_px = 5;
  beeloop::flow::WarpedRateFit result;
  const double start_ns = ThreadCpuNs();
  for (auto _ : state) {
    result = beeloop::flow::FitRatesThroughWarp(lk, pair.previous.view(), pair.current.view(),
                                                100.0, 0.0, geometry, options, 2, &field, &u, &v);
    benchmark::DoNotOptimize(result);
  }
  SetCounters(state, size, ThreadCpuNs() - start_ns, result.flow.dx_px, result.flow.dy_px);
}

#define BEELOOP_FLOW_SIZES Arg(32)->Arg(64)->Arg(128)->Arg(256)->Unit(benchmark::kMicrosecond)
BENCHMARK(BM_LucasKanade)->BEELOOP_FLOW_SIZES;
BENCHMARK(BM_LucasKanadeSingleLevel)->BEELOOP_FLOW_SIZES;
BENCHMARK(BM_LucasKanadePrefiltered)->BEELOOP_FLOW_SIZES;
BENCHMARK(BM_ImageInterpolation)->BEELOOP_FLOW_SIZES;
BENCHMARK(BM_LucasKanadeOpenCvEveryPixel)->BEELOOP_FLOW_SIZES;
BENCHMARK(BM_LucasKanadeOpenCvGrid4)->BEELOOP_FLOW_SIZES;
BENCHMARK(BM_OpenCvDisUltrafast)->BEELOOP_FLOW_SIZES;
BENCHMARK(BM_OpenCvFarneback)->BEELOOP_FLOW_SIZES;
BENCHMARK(BM_RigidMotionFit)->BEELOOP_FLOW_SIZES;
BENCHMARK(BM_LucasKanadeWithRateFit)->BEELOOP_FLOW_SIZES;

}  // namespace

BENCHMARK_MAIN();
