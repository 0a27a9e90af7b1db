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

/// What a bench capture wrote about itself in the CSV's `#` lines: the
/// capture time and sensor mode go into the LUT header's own fields, the
/// rest into its provenance text.
beeloop::sensors::LutCapture CaptureOf(const beeloop::sensors::CalibrationMetadata& metadata,
                                       const std::string& csv, std::string* provenance) {
  beeloop::sensors::LutCapture capture;
  for (const auto& [key, value] : metadata.entries) {
    if (key == "captured_utc") {
      try {
        capture.captured_unix_s = beeloop::sensors::ParseUtc(value);
      } catch (const std::invalid_argument& e) {
        throw BadInput(csv + ": metadata 'captured_utc': " + e.what());
      }
    } else if (key == "sensor_mode") {
      if (value.size() > beeloop::sensors::IntensityLut::kMaxSensorModeBytes) {
        throw BadInput(csv + ": metadata 'sensor_mode': expected at most 255 bytes, found " +
                       std::to_string(value.size()));
      }
      capture.sensor_mode = value;
    } else {
      *provenance += "; " + key + ": " + value;
    }
  }
  return capture;
}

int BuildLut(const std::string& csv, const std::string& out, const std::string& provenance) {
  std::vector<beeloop::sensors::CalibrationSample> samples;
  beeloop::sensors::CalibrationMetadata metadata;
  try {
    samples = beeloop::sensors::ReadCalibrationCsv(csv, &metadata);
  } catch (const std::runtime_error& e) {
    throw BadInput(e.what());
  }
  const auto start = std::chrono::steady_clock::now();
  std::string text = provenance.empty() ? std::string() : provenance + "; ";
  text += "built by beeloop-calibrate build-lut from '" +
          std::filesystem::path(csv).filename().string() + "' (" + std::to_string(samples.size()) +
          " samples, nearest neighbour in RGB)";
  beeloop::sensors::LutCapture capture = CaptureOf(metadata, csv, &text);
  if (text.size() > beeloop::sensors::IntensityLut::kMaxProvenanceBytes) {
    throw BadInput(csv + ": the provenance text with the metadata lines is " +
                   std::to_string(text.size()) + " bytes, expected at most 65535");
  }
  beeloop::sensors::IntensityLut lut = [&] {
    try {
      return beeloop::sensors::BuildLutFromSamples(samples, text, std::move(capture));
    } catch (const std::invalid_argument& e) {
      throw BadInput(csv + ": " + e.what());
    }
  }();
  const double build_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  lut.Save(out);
  std::printf("beeloop-calibrate: %zu samples -> %s (nearest-neighbour build %.3f s)\n",
              samples.size(), out.c_str(), build_s);
  if (lut.capture().captured_unix_s != 0) {
    std::printf("  captured %s, sensor mode '%s'\n",
                beeloop::sensors::FormatUtc(lut.capture().captured_unix_s).c_str(),
                lut.capture().sensor_mode.c_str());
  }
  return 0;
}

int SyntheticSamples(const std::string& out, double step,
                     const beeloop::sensors::SyntheticResponseModel& model) {
  std::vector<beeloop::sensors::CalibrationSample> samples;
  try {
    samples = beeloop::sensors::SampleSyntheticModel(model, step);
  } catch (const std::invalid_argument& e) {
    throw BadInput(e.what());
  }
  beeloop::sensors::WriteCalibrationCsv(out, samples);  // no '#' lines: not a capture
  std::printf("beeloop-calibrate: %zu synthetic samples -> %s\n  model: %s\n", samples.size(),
              out.c_str(), model.Describe().c_str());
  return 0;
}

int SyntheticLut(const std::string& out, const beeloop::sensors::SyntheticResponseModel& model) {
  const beeloop::sensors::IntensityLut lut = [&] {
    try {
      return beeloop::sensors::DenseSyntheticLut(model);
    } catch (const std::invalid_argument& e) {
      throw BadInput(e.what());
    }
  }();
  lut.Save(out);
  std::printf("beeloop-calibrate: the synthetic model at all 2^24 colours -> %s\n  model: %s\n",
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
  app.name("beeloop calibrate");  // as typed: `beeloop calibrate` runs this binary
  app.failure_message([](const CLI::App* a, const CLI::Error& e) {
    return "error: " + CLI::FailureMessage::simple(a, e);
  });
  app.require_subcommand(1);
  app.footer(
      "On a bench (a centeye_firefly sensor config), `beeloop calibrate` also has:\n"
      "  capture CONFIG -o SAMPLES.csv   show colours, record the chip's response (resumable)\n"
      "  latency CONFIG                  display-to-sensor latency, the sensor as photodiode\n"
      "  fpn CONFIG -o DIR               the fixed-pattern mask of the configured mode\n"
      "(`beeloop hardware capture|latency|fpn --help`; docs/hardware.md)");

  std::string csv, lut_out, provenance;
  auto* build = app.add_subcommand(
      "build-lut",
      "Build a LUT from calibration samples (CSV r,g,b,response) by nearest neighbour");
  build->add_option("samples", csv, "Calibration CSV with header r,g,b,response")->required();
  build->add_option("-o,--output", lut_out, "LUT file to write")->required();
  build->add_option("--provenance", provenance, "Free text stored in the LUT header");

  std::string samples_out;
  double step = beeloop::sensors::kDefaultCalibrationStepCodes;
  beeloop::sensors::SyntheticResponseModel model;
  // The model's constants, the same options on both synthetic commands.
  const auto add_model_options = [&model](CLI::App* command) {
    command->add_option("--offset", model.offset_codes,
                        "Response to white, ADC codes (default 220)");
    command->add_option("--slope", model.slope_codes_per_neper,
                        "ADC codes per e-fold of irradiance, > 0 (default 40)");
    command->add_option("--dark-level", model.dark_level,
                        "Irradiance floor relative to white, > 0 (default 0.01)");
  };
  auto* synth = app.add_subcommand(
      "synthetic-samples", "Write the synthetic log-response model sampled on a colour grid");
  synth->add_option("-o,--output", samples_out, "CSV file to write")->required();
  synth->add_option("--step", step,
                    "Grid step in 8-bit codes, [1, 255]; levels round(i*step) plus 255 "
                    "(default 10.2: 26 levels, 17,576 colours)");
  add_model_options(synth);

  std::string dense_out;
  auto* dense = app.add_subcommand(
      "synthetic-lut",
      "Write the synthetic model evaluated at every colour as a LUT (a smooth true response, "
      "e.g. for an emulated chip to be calibrated on the emulated bench)");
  dense->add_option("-o,--output", dense_out, "LUT file to write")->required();
  add_model_options(dense);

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

  // What was printed must have reached stdout (`> /dev/full` is a failure).
  const auto checked = [](int rc) {
    if (std::fflush(stdout) != 0 || std::ferror(stdout) != 0) {
      std::cerr << "beeloop-calibrate: error: cannot write to standard output\n";
      return rc == 0 ? kExitFailure : rc;
    }
    return rc;
  };
  try {
    if (*build) return checked(BuildLut(csv, lut_out, provenance));
    if (*synth) return checked(SyntheticSamples(samples_out, step, model));
    if (*dense) return checked(SyntheticLut(dense_out, model));
    if (*plot) return checked(PlotLut(plot_in, plot_out));
  } catch (const BadInput& e) {
    std::cerr << "beeloop-calibrate: error: " << e.what() << '\n';
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "beeloop-calibrate: error: " << e.what() << '\n';
    return kExitFailure;
  }
  return kExitFailure;
}
