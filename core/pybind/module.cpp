// beeloop._core: the loop's C++ entry points for the `beeloop` Python package
// (core/pybind/beeloop/__init__.py wraps them; docs/python.md). Configs load
// through the same LoadRunConfig, and runs go through the same Simulation, as
// the CLI's, so the messages and the bytes written are the CLI's.

#include <pybind11/complex.h>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <csignal>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "beeloop/control/linearization.hpp"
#include "beeloop/control/lqr.hpp"
#include "beeloop/control/pole_placement.hpp"
#include "beeloop/core/config.hpp"
#include "beeloop/core/errors.hpp"
#include "beeloop/core/plugin_loader.hpp"
#include "beeloop/core/run_folder.hpp"
#include "beeloop/core/simulation.hpp"
#include "beeloop/core/version.hpp"

namespace py = pybind11;

namespace {

/// A loaded configuration with the loader whose plugins it names: the
/// loader, and the libraries it opened, live as long as any user of it.
struct Config {
  std::shared_ptr<beeloop::PluginLoader> loader;
  beeloop::RunConfig config;
};

/// Python exceptions with the CLI's text: bad input (exit 2 on the command
/// line) is ConfigError, a failed run (exit 1) RunError.
py::object g_config_error;
py::object g_run_error;

[[noreturn]] void Rethrow(std::exception_ptr failure) {
  try {
    std::rethrow_exception(failure);
  } catch (const beeloop::ConfigError& e) {
    PyErr_SetString(g_config_error.ptr(), e.what());
  } catch (const beeloop::ParameterError& e) {
    PyErr_SetString(g_config_error.ptr(), ("parameter '" + e.key() + "': " + e.what()).c_str());
  } catch (const beeloop::PluginError& e) {
    const bool bad_input = e.kind() == beeloop::PluginError::Kind::kNotFound ||
                           e.kind() == beeloop::PluginError::Kind::kConfigureFailed;
    PyErr_SetString((bad_input ? g_config_error : g_run_error).ptr(), e.what());
  } catch (const beeloop::Error& e) {
    PyErr_SetString(g_run_error.ptr(), e.what());
  }
  throw py::error_already_set();
}

/// Runs `body`, turning beeloop's errors into the module's exceptions; any
/// other failure is a failed run, as on the command line.
template <typename Body>
auto Translated(Body&& body) {
  try {
    return body();
  } catch (const py::error_already_set&) {
    throw;
  } catch (const beeloop::Error&) {
    Rethrow(std::current_exception());
  } catch (const std::exception& e) {
    PyErr_SetString(g_run_error.ptr(), e.what());
    throw py::error_already_set();
  }
}

py::array_t<double> Array(const beeloop::Vec3& v) {
  py::array_t<double> a(3);
  auto m = a.mutable_unchecked<1>();
  m(0) = v.x;
  m(1) = v.y;
  m(2) = v.z;
  return a;
}

py::dict StateDict(const beeloop::BodyState& s) {
  py::dict d;
  d["position_world_m"] = Array(s.position_world_m);
  py::array_t<double> q(4);
  auto m = q.mutable_unchecked<1>();
  m(0) = s.orientation.w;
  m(1) = s.orientation.x;
  m(2) = s.orientation.y;
  m(3) = s.orientation.z;
  d["orientation_wxyz"] = q;
  d["velocity_world_mps"] = Array(s.velocity_world_mps);
  d["angular_velocity_body_radps"] = Array(s.angular_velocity_body_radps);
  const beeloop::PlanarBodyState p = s.Planar();
  d["planar"] = py::dict(
      py::arg("x_world_m") = p.x_world_m, py::arg("z_world_m") = p.z_world_m,
      py::arg("psi_rad") = p.psi_rad, py::arg("xdot_world_mps") = p.xdot_world_mps,
      py::arg("zdot_world_mps") = p.zdot_world_mps, py::arg("psidot_radps") = p.psidot_radps);
  return d;
}

py::dict ResultDict(const beeloop::RunResult& r) {
  py::dict d;
  d["output_dir"] = r.output_dir;
  d["status"] = r.metrics.status;
  d["virtual_time_s"] = r.virtual_time_s;
  d["wall_time_s"] = r.wall_time_s;
  d["interrupt_signal"] = r.interrupt_signal;
  return d;
}

/// Python's own signal check, between ticks: a Ctrl-C (KeyboardInterrupt)
/// ends the run at a tick boundary as SIGINT ends a CLI run, with its folder
/// written (status "interrupted"), and is raised again once it is.
bool PythonInterrupted() { return PyErr_CheckSignals() != 0; }

class Simulation {
 public:
  explicit Simulation(const Config& config) : loader_(config.loader) {
    Translated([&] {
      simulation_ = std::make_unique<beeloop::Simulation>(config.config, *loader_);
      return 0;
    });
  }

  /// Claims the folder, starts the components, runs the pans. A Ctrl-C that
  /// came during them ends the run at once, written as interrupted, and is
  /// raised here.
  void Begin() {
    Idle();
    beeloop::ClearInterrupt();
    Translated([&] {
      simulation_->Begin();
      return 0;
    });
    if (PythonInterrupted()) FinishInterruptedAndRaise();
  }

  bool Step() {
    Running();
    busy_ = true;
    bool more = false;
    {
      const py::gil_scoped_release unlocked;  // other Python threads run while the tick does
      more = simulation_->Step();
    }
    busy_ = false;
    return more;
  }

  /// Writes the folder. A run with ticks left ends as interrupted (its own
  /// end, not a process-wide signal's).
  py::dict Finish() {
    Running();
    return Translated([&] { return ResultDict(simulation_->Finish()); });
  }

  /// Run() with Python's signals looked at after every tick (a flag read
  /// when none came), so that one a Python plugin put back ends the run at
  /// the tick it came in.
  py::dict Run() {
    Begin();
    while (Step()) {
      if (PythonInterrupted()) FinishInterruptedAndRaise();
    }
    return Finish();
  }

  [[nodiscard]] bool running() const { return simulation_->running(); }
  [[nodiscard]] std::int64_t ticks_done() const { return Idle(), simulation_->ticks_done(); }
  [[nodiscard]] std::int64_t ticks_total() const { return simulation_->ticks_total(); }
  [[nodiscard]] double time_s() const {
    Idle();
    return static_cast<double>(simulation_->ticks_done()) *
           beeloop::LoopContext(simulation_->config()).loop_period_s;
  }
  [[nodiscard]] py::dict State() const {
    Idle();
    return Translated([&] { return StateDict(simulation_->state()); });
  }
  [[nodiscard]] py::array_t<std::uint8_t> LastFrame() const {
    Idle();
    const beeloop::Image& image = simulation_->last_frame().image;
    std::vector<py::ssize_t> shape = {image.height(), image.width()};
    if (image.channels() > 1) shape.push_back(image.channels());
    py::array_t<std::uint8_t> out(shape);
    if (image.size_bytes() > 0) std::memcpy(out.mutable_data(), image.data(), image.size_bytes());
    return out;
  }
  [[nodiscard]] py::dict Command() const {
    Idle();
    const beeloop::Command& c = simulation_->last_command();
    return py::dict(py::arg("thrust_N") = c.thrust_N,
                    py::arg("torque_body_Nm") = Array(c.torque_body_Nm));
  }
  [[nodiscard]] py::dict Flow() const {
    Idle();
    const beeloop::FlowEstimate& f = simulation_->last_flow();
    return py::dict(py::arg("time_s") = f.time_s, py::arg("flow_x_px_per_s") = f.flow_x_px_per_s,
                    py::arg("flow_y_px_per_s") = f.flow_y_px_per_s,
                    py::arg("confidence") = f.confidence, py::arg("valid_pixels") = f.valid_pixels);
  }
  [[nodiscard]] std::filesystem::path output_dir() const { return simulation_->OutputDirectory(); }

 private:
  /// A tick runs with the interpreter lock released: nothing else may touch
  /// the loop until it is back.
  void Idle() const {
    if (busy_) throw std::runtime_error("a step() of this Simulation is running in another thread");
  }
  void Running() const {
    Idle();
    if (!simulation_->running()) throw py::value_error("the run is over (finish() was called)");
  }
  /// The pending KeyboardInterrupt ends the run at this tick boundary, as
  /// SIGINT ends a CLI run (status "interrupted", its folder written), and is
  /// raised again; a failure while writing the folder rides along as its
  /// context.
  [[noreturn]] void FinishInterruptedAndRaise() {
    py::error_already_set pending;  // takes the KeyboardInterrupt out of the way
    beeloop::RequestInterrupt(SIGINT);
    try {
      (void)simulation_->Step();  // sees the request: no tick, status interrupted
      (void)Translated([&] { return ResultDict(simulation_->Finish()); });
    } catch (py::error_already_set& failure) {
      beeloop::ClearInterrupt();
      py::raise_from(failure, PyExc_KeyboardInterrupt, "interrupted, and writing the run failed");
      throw py::error_already_set();
    }
    beeloop::ClearInterrupt();
    pending.restore();
    throw py::error_already_set();
  }

  std::shared_ptr<beeloop::PluginLoader> loader_;  // outlives the plugins it loaded
  std::unique_ptr<beeloop::Simulation> simulation_;
  bool busy_ = false;
};

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "beeloop's C++ loop (use the beeloop package, not this module)";
  m.attr("__version__") = beeloop::kVersionString;
  py::object base_error = py::module_::import("builtins").attr("Exception");
  g_config_error = py::reinterpret_borrow<py::object>(
      PyErr_NewExceptionWithDoc("beeloop.ConfigError",
                                "Bad input: a configuration, an override or a plugin parameter "
                                "(exit status 2 on the command line).",
                                base_error.ptr(), nullptr));
  g_run_error = py::reinterpret_borrow<py::object>(PyErr_NewExceptionWithDoc(
      "beeloop.RunError", "A run that failed (exit status 1 on the command line).",
      base_error.ptr(), nullptr));
  m.attr("ConfigError") = g_config_error;
  m.attr("RunError") = g_run_error;

  py::class_<Config>(m, "Config")
      .def_property_readonly("source", [](const Config& c) { return c.config.source; })
      .def_property_readonly("yaml",
                             [](const Config& c) { return beeloop::ResolvedConfigYaml(c.config); })
      .def("set_output_dir", [](Config& c, const std::string& dir) {
        // As `beeloop run -o DIR`: set directly, a folder name is not YAML.
        c.config.run.Set("output_dir", dir);
        c.config.run.SetOrigin("output_dir", "-o");
      });

  m.def(
      "load_config",
      [](const std::filesystem::path& path, const std::vector<std::string>& overrides) {
        return Translated([&] {
          Config c{std::make_shared<beeloop::PluginLoader>(), {}};
          c.config = beeloop::LoadRunConfig(path, overrides, *c.loader);
          return c;
        });
      },
      py::arg("path"), py::arg("overrides"));

  py::class_<Simulation>(m, "Simulation")
      .def(py::init<const Config&>())
      .def("begin", &Simulation::Begin)
      .def("step", &Simulation::Step)
      .def("finish", &Simulation::Finish)
      .def("run", &Simulation::Run)
      .def_property_readonly("running", &Simulation::running)
      .def_property_readonly("ticks_done", &Simulation::ticks_done)
      .def_property_readonly("ticks_total", &Simulation::ticks_total)
      .def_property_readonly("time_s", &Simulation::time_s)
      .def_property_readonly("state", &Simulation::State)
      .def_property_readonly("last_frame", &Simulation::LastFrame)
      .def_property_readonly("command", &Simulation::Command)
      .def_property_readonly("flow", &Simulation::Flow)
      .def_property_readonly("output_dir", &Simulation::output_dir);

  // The control-design library (beeloop::control), for controllers written in
  // Python: the same K as the C++ plugins design (beeloop/control.py). Bad
  // arguments raise ValueError, a design that fails RuntimeError.
  m.def(
      "linearize_hover",
      [](double mass_kg, double inertia_zz_kgm2) {
        beeloop::physics::BodyParameters body;
        body.mass_kg = mass_kg;
        body.inertia_zz_kgm2 = inertia_zz_kgm2;
        body.Validate();  // std::invalid_argument: ValueError
        const beeloop::control::LinearModel model = beeloop::control::LinearizeHoverAnalytic(body);
        return std::make_pair(model.A, model.B);
      },
      py::arg("mass_kg"), py::arg("inertia_zz_kgm2"));
  m.def(
      "place_poles",
      [](const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::VectorXcd& poles) {
        const beeloop::control::PolePlacement placement = beeloop::control::PlacePoles(A, B, poles);
        return std::make_pair(placement.K, placement.achieved);
      },
      py::arg("A"), py::arg("B"), py::arg("poles"));
  m.def(
      "solve_lqr",
      [](const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
         const Eigen::MatrixXd& R) {
        const beeloop::control::LqrSolution lqr = beeloop::control::SolveLqr(A, B, Q, R);
        return std::make_pair(lqr.K, lqr.closed_loop_poles);
      },
      py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"));
}
