/// beeloop-calibrate: build, make and plot intensity LUTs (docs/sensor.md).
/// Exit codes: 0 success, 2 bad input (usage, CSV or LUT file), 1 other failure.

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "beeloop/sensors/calibration_csv.hpp"
#include "beeloop/sensors/intensity_lut.hpp"
#include "beeloop/sensors/synthetic_response.hpp"
#include "lut_plot.hpp"

namespace {

using beeloop::sensors::CalibrationCsvError;

constexpr int kExitBadInput = 2;
constexpr int kExitFailure = 1;

// Bad input is anything the user can fix by changing what they pass in.
struct BadInput : std::runtime_error {
  using std::runtime_error::runtime_error;
};

int BuildLut(const std::string& csv, const std::string& out, const std::string& provenance) {
  std::vector<beeloop::sensors::CalibrationSample> samples;
  try {
    samples = beeloop::sensors::ReadCalibrationCsv(csv);
  } catch (const std::runtime_error& e) {
    throw BadInput(e.what());
  }
  const auto start = std::chrono::steady_clock::now();
  std::string text = provenance.empty() ? std::string() : provenance + "; ";
  text += "built by beeloop-calibrate build-lut from '" +
          std::filesystem::path(csv).filename().string() + "' (" + std::to_string(samples.size()) +
          " samples, nearest neighbour in RGB)";
  beeloop::sensors::IntensityLut lut = [&] {
    try {
      return beeloop::sensors::BuildLutFromSamples(samples, text);
    } catch (const std::invalid_argument& e) {
      throw BadInput(csv + ": " + e.what());
    }
  }();
  const double build_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  lut.Save(out);
  std::printf("beeloop-calibrate: %zu samples -> %s (nearest-neighbour build %.3f s)\n",
              samples.size(), out.c_str(), build_s);
  return 0;
}

int SyntheticSamples(const std::string& out, double step) {
  const beeloop::sensors::SyntheticResponseModel model;
  std::vector<beeloop::sensors::CalibrationSample> samples;
  try {
    samples = beeloop::sensors::SampleSyntheticModel(model, step);
  } catch (const std::invalid_argument& e) {
    throw BadInput(e.what());
  }
  beeloop::sensors::WriteCalibrationCsv(out, samples);
  std::printf("beeloop-calibrate: %zu synthetic samples -> %s\n  model: %s\n", samples.size(),
              out.c_str(), model.Describe().c_str());
  return 0;
}

int PlotLut(const std::string& lut_path, const std::string& out) {
  const beeloop::sensors::IntensityLut lut = [&] {
    try {
      return beeloop::sensors::IntensityLut::Load(lut_path);
    } catch (const std::runtime_error& e) {
      throw BadInput(e.what());
    }
  }();
  const cv::Mat img = beeloop::sensors::tools::PlotLutRamps(lut);
  if (!cv::imwrite(out, img)) throw std::runtime_error("cannot write image '" + out + "'");
  std::printf("beeloop-calibrate: plot of %s -> %s\n", lut_path.c_str(), out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"beeloop-calibrate: intensity LUTs for the virtual FireflySmall sensor"};
  app.name("beeloop-calibrate");
  app.require_subcommand(1);

  std::string csv, lut_out, provenance;
  auto* build = app.add_subcommand(
      "build-lut",
      "Build a LUT from calibration samples (CSV r,g,b,response) by nearest neighbour");
  build->add_option("samples", csv, "Calibration CSV with header r,g,b,response")->required();
  build->add_option("-o,--output", lut_out, "LUT file to write")->required();
  build->add_option("--provenance", provenance, "Free text stored in the LUT header");

  std::string samples_out;
  double step = beeloop::sensors::kDefaultCalibrationStepCodes;
  auto* synth = app.add_subcommand(
      "synthetic-samples", "Write the synthetic log-response model sampled on a colour grid");
  synth->add_option("-o,--output", samples_out, "CSV file to write")->required();
  synth->add_option("--step", step,
                    "Grid step in 8-bit codes, [1, 255]; levels round(i*step) plus 255 "
                    "(default 10.2: 26 levels, 17,576 colours)");

  std::string plot_in, plot_out;
  auto* plot = app.add_subcommand("plot-lut", "Plot a LUT's response to gray/red/green/blue ramps");
  plot->add_option("lut", plot_in, "LUT file")->required();
  plot->add_option("-o,--output", plot_out, "PNG file to write")->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitBadInput;
  }

  try {
    if (*build) return BuildLut(csv, lut_out, provenance);
    if (*synth) return SyntheticSamples(samples_out, step);
    if (*plot) return PlotLut(plot_in, plot_out);
  } catch (const BadInput& e) {
    std::cerr << "beeloop-calibrate: error: " << e.what() << '\n';
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "beeloop-calibrate: error: " << e.what() << '\n';
    return kExitFailure;
  }
  return kExitFailure;
}
