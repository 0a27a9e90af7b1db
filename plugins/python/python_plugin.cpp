// The `python` controller and flow plugins: a class written in Python, in an
// interpreter embedded in this library (the host's under the `beeloop`
// package), behind the same interfaces as a C++ plugin. The class declares its
// parameters in PARAMETERS; beeloop checks them as it checks any plugin's
// (abi::ClassParamsHook below). The value types it sees are beeloop.plugin's.
// docs/python.md, "Plugins in Python".

#include <fmt/format.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "beeloop/core/controller.hpp"
#include "beeloop/core/flow.hpp"
#include "beeloop/core/plugin.hpp"
#include "python_interpreter.hpp"

namespace {

namespace bp = beeloop::python_plugin;
namespace py = pybind11;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

constexpr beeloop::ParamSpec kParams[] = {
    {"module", beeloop::ParamType::kString, "", nullptr, kNaN, kNaN, nullptr,
     "Python module of the class, imported as `import MODULE` (python_path, then the working "
     "folder and Python's own path)"},
    {"class", beeloop::ParamType::kString, "", nullptr, kNaN, kNaN, nullptr,
     "The class: it implements the slot's methods, and its PARAMETERS are this section's "
     "other keys, checked as every plugin's are (docs/python.md)"},
    {"python_path", beeloop::ParamType::kString, "", "\"\"", kNaN, kNaN, nullptr,
     "Folders put first on sys.path, colon-separated; relative ones from the working folder"},
};
constexpr const char* kOwnKeys[] = {"module", "class", "python_path"};

bp::ClassRef RefOf(const beeloop::ParameterSet& p) {
  return {p.GetString("module"), p.GetString("class"), p.GetString("python_path")};
}

// ---------------------------------------------------------------------------
// The class's PARAMETERS as ParamSpecs (the loader's ClassParamsHook).

/// One class's declared parameters, with the strings the specs point into.
struct Schema {
  std::deque<std::string> strings;
  std::vector<beeloop::ParamSpec> specs;
  std::vector<std::string> keys;

  const char* Keep(std::string s) { return strings.emplace_back(std::move(s)).c_str(); }
};

/// By "slot\nmodule\nclass\npython_path"; the arrays live as long as the
/// library. Guarded by the interpreter lock (an import may release it for a
/// while: a second thread then reads the class too, and the first entry stays).
std::map<std::string, std::unique_ptr<Schema>> g_schemas;

/// Reads cls.PARAMETERS through beeloop.plugin._param_specs (which checks
/// them). Needs the lock; throws beeloop::Error with "class: " first.
std::unique_ptr<Schema> ReadSchema(const py::object& cls, const bp::ClassRef& ref) {
  py::list specs;
  try {
    specs = py::module_::import("beeloop.plugin").attr("_param_specs")(cls);
  } catch (py::error_already_set& e) {
    const std::string message = e.matches(PyExc_TypeError) || e.matches(PyExc_ValueError)
                                    ? py::str(e.value()).cast<std::string>()
                                    : bp::FormatTraceback(e);
    throw beeloop::Error(fmt::format("class: {}", message));
  }
  auto schema = std::make_unique<Schema>();
  for (const auto& item : specs) {
    const auto t = item.cast<py::tuple>();
    beeloop::ParamSpec spec{};
    const std::string name = t[0].cast<std::string>();
    for (const char* own : kOwnKeys) {
      if (name == own || name.rfind(std::string(own) + ".", 0) == 0) {
        throw beeloop::Error(
            fmt::format("class: {}.PARAMETERS: '{}' is the python plugin's own "
                        "key; name the parameter otherwise",
                        ref.QualifiedName(), name));
      }
    }
    spec.name = schema->Keep(name);
    spec.type = static_cast<beeloop::ParamType>(t[1].cast<int>());
    spec.unit = schema->Keep(t[2].cast<std::string>());
    spec.default_value = t[3].is_none() ? nullptr : schema->Keep(t[3].cast<std::string>());
    spec.min = t[4].cast<double>();
    spec.max = t[5].cast<double>();
    spec.choices = t[6].is_none() ? nullptr : schema->Keep(t[6].cast<std::string>());
    spec.doc = schema->Keep(t[7].cast<std::string>());
    schema->specs.push_back(spec);
    schema->keys.push_back(name);
  }
  return schema;
}

/// The schema of the class `ref` names, read once per process. Needs the lock.
const Schema& SchemaOf(const std::string& slot, const bp::ClassRef& ref) {
  const std::string key = slot + "\n" + ref.module + "\n" + ref.class_name + "\n" + ref.python_path;
  auto it = g_schemas.find(key);
  if (it == g_schemas.end()) {
    std::unique_ptr<Schema> schema = ReadSchema(bp::ImportClass(ref), ref);
    it = g_schemas.emplace(key, std::move(schema)).first;
  }
  return *it->second;
}

}  // namespace

extern "C" __attribute__((visibility("default"), used)) std::int32_t beeloop_plugin_class_params(
    const char* slot, const char* /*name*/, const char* const* keys, const char* const* values,
    std::uint32_t count, const beeloop::ParamSpec** params, std::uint32_t* param_count, char* error,
    std::size_t error_size) {
  try {
    bp::ClassRef ref;
    for (std::uint32_t i = 0; i < count; ++i) {
      const std::string key = keys[i];
      if (key == "module") ref.module = values[i];
      if (key == "class") ref.class_name = values[i];
      if (key == "python_path") ref.python_path = values[i];
    }
    bp::EnsureInterpreter();
    const py::gil_scoped_acquire lock;
    const Schema& schema = SchemaOf(slot, ref);
    *params = schema.specs.data();
    *param_count = static_cast<std::uint32_t>(schema.specs.size());
    return 0;
  } catch (const std::exception& e) {
    std::snprintf(error, error_size, "%s", e.what());
  } catch (...) {
    std::snprintf(error, error_size, "unknown exception");
  }
  return 1;
}

namespace {

// ---------------------------------------------------------------------------
// Values into Python (beeloop.plugin's types) and back.

/// beeloop.plugin's classes, looked up once; never released (they live as
/// long as the interpreter).
struct Types {
  py::handle attitude, flow, planar_state, body_state, sensor_flow, control_input, sensor_frame,
      run_context, flow_gain;
};

const Types& PluginTypes() {
  static const Types types = [] {
    const py::module_ m = py::module_::import("beeloop.plugin");
    auto get = [&](const char* name) { return py::object(m.attr(name)).release(); };
    return Types{get("Attitude"),    get("Flow"),       get("PlanarState"),
                 get("BodyState"),   get("SensorFlow"), get("ControlInput"),
                 get("SensorFrame"), get("RunContext"), get("FlowGain")};
  }();
  return types;
}

py::array_t<double> Array(std::initializer_list<double> values) {
  py::array_t<double> a(static_cast<py::ssize_t>(values.size()));
  double* out = a.mutable_data();
  for (double v : values) *out++ = v;
  return a;
}
py::array_t<double> Array(const beeloop::Vec3& v) { return Array({v.x, v.y, v.z}); }
py::array_t<double> Array(const beeloop::Quaternion& q) { return Array({q.w, q.x, q.y, q.z}); }

py::object ToPython(const beeloop::Attitude& a) {
  return PluginTypes().attitude(Array(a.orientation), Array(a.angular_velocity_radps),
                                a.PlanarPsi(), a.PlanarPsidot());
}

py::object ToPython(const beeloop::FlowEstimate& f) {
  using py::arg;
  return PluginTypes().flow(
      arg("flow_x_px_per_s") = f.flow_x_px_per_s, arg("flow_y_px_per_s") = f.flow_y_px_per_s,
      arg("confidence") = f.confidence, arg("valid_pixels") = f.valid_pixels,
      arg("rotation_x_px_per_s_per_radps") = f.rotation_x_px_per_s_per_radps,
      arg("rotation_y_px_per_s_per_radps") = f.rotation_y_px_per_s_per_radps,
      arg("rate_radps") = Array(f.rate_radps), arg("rate_sigma_radps") = Array(f.rate_sigma_radps),
      arg("translation_over_depth_per_s") = Array(f.translation_over_depth_per_s),
      arg("translation_sigma_per_s") = Array(f.translation_sigma_per_s), arg("time_s") = f.time_s);
}

py::object ToPython(const beeloop::BodyState& s) {
  const Types& t = PluginTypes();
  // Planar() of an unknown state is NaN throughout, as the state is.
  const beeloop::PlanarBodyState p = s.Planar();
  return t.body_state(Array(s.position_world_m), Array(s.orientation), Array(s.velocity_world_mps),
                      Array(s.angular_velocity_body_radps),
                      t.planar_state(p.x_world_m, p.z_world_m, p.psi_rad, p.xdot_world_mps,
                                     p.zdot_world_mps, p.psidot_radps, p.y_world_m));
}

py::object ToPython(const beeloop::ControlInput& in) {
  const Types& t = PluginTypes();
  py::tuple sensors(in.sensors.size());
  for (std::size_t i = 0; i < in.sensors.size(); ++i) {
    const beeloop::SensorFlow& s = in.sensors[i];
    sensors[i] = t.sensor_flow(std::string(s.name), Array(s.mount.position_world_m),
                               Array(s.mount.orientation), ToPython(s.flow), s.fresh);
  }
  return t.control_input(in.time_s, in.period_s, ToPython(in.flow), ToPython(in.attitude),
                         Array(in.specific_force_body_mps2), ToPython(in.true_state), sensors);
}

py::object ToPython(const beeloop::SensorFrame& f) {
  const beeloop::Image& image = f.image;
  // One copy, row-major like the image (its rows are contiguous).
  py::array_t<std::uint8_t> pixels(
      {static_cast<py::ssize_t>(image.height()), static_cast<py::ssize_t>(image.width())});
  std::copy_n(image.data(), static_cast<std::size_t>(image.width()) * image.height(),
              pixels.mutable_data());
  return PluginTypes().sensor_frame(f.time_s, pixels, f.exposure_time_s, f.fresh,
                                    beeloop::ToString(f.loss), f.blind, f.focal_x_px, f.focal_y_px,
                                    ToPython(f.attitude));
}

// Reading a result: the callers run these inside Instance::Call, which puts
// the slot, the class and the phase in front of their messages.

/// `name` of an object or a mapping; a null object when it has none and is
/// not `required` (an error when it is).
py::object Field(const py::handle& value, const char* name, bool required) {
  if (py::isinstance<py::dict>(value)) {
    const auto d = py::reinterpret_borrow<py::dict>(value);
    if (d.contains(name)) return d[name];
  } else if (py::hasattr(value, name)) {
    return value.attr(name);
  }
  if (!required) return {};
  throw beeloop::Error(
      fmt::format("returned {} without '{}'", py::repr(value).cast<std::string>(), name));
}

double Number(const py::handle& value, const char* name, bool required = true,
              double fallback = kNaN) {
  const py::object v = Field(value, name, required);
  if (!v) return fallback;
  try {
    return v.cast<double>();
  } catch (const py::cast_error&) {
    throw beeloop::Error(
        fmt::format("'{}' is {}, not a number", name, py::repr(v).cast<std::string>()));
  }
}

beeloop::Vec3 Vector3(const py::handle& value, const char* name, bool required = true) {
  const py::object v = Field(value, name, required);
  if (!v || v.is_none()) return {kNaN, kNaN, kNaN};
  std::vector<double> xyz;
  try {
    xyz = v.cast<std::vector<double>>();
  } catch (const py::cast_error&) {
  }
  if (xyz.size() != 3) {
    throw beeloop::Error(
        fmt::format("'{}' is {}, not three numbers", name, py::repr(v).cast<std::string>()));
  }
  return {xyz[0], xyz[1], xyz[2]};
}

// ---------------------------------------------------------------------------
// The instance and its calls.

/// A call to the class, for messages: its method, and for a step the tick's
/// time. Put into words only when a message needs it (a step is per tick).
struct Phase {
  const char* method;
  double time_s = kNaN;

  [[nodiscard]] std::string Text() const {
    return std::isnan(time_s) ? std::string(method) : fmt::format("{} at t = {} s", method, time_s);
  }
};

/// One instance of the named class, and how its calls fail: every error
/// names the slot, the class, the phase and Python's traceback.
class Instance {
 public:
  explicit Instance(const char* slot) : slot_(slot) {}

  /// Thrown by Call after a KeyboardInterrupt: a step holds its last output.
  struct Interrupted : beeloop::Error {
    using Error::Error;
  };

  /// Imports the class, makes an instance and calls configure(params).
  void Configure(const beeloop::ParameterSet& p) {
    ref_ = RefOf(p);
    const py::gil_scoped_acquire lock;
    const Schema& schema = SchemaOf(slot_, ref_);
    const py::object cls = bp::ImportClass(ref_);
    object_ = Call(Phase{"construction"}, [&] { return cls(); });
    for (const char* method : {"configure", "step"}) {
      if (!Has(method)) {
        throw beeloop::ParameterError("class",
                                      fmt::format("{} has no method {}(), which the {} slot calls",
                                                  ref_.QualifiedName(), method, slot_));
      }
    }
    const py::dict params = bp::ParametersToDict(p, schema.keys);
    try {
      object_.get().attr("configure")(params);
    } catch (py::error_already_set& e) {
      // "KEY: why" from a ValueError or TypeError is bad input: the framework
      // reports it at KEY's line, as a C++ plugin's ParameterError.
      if (e.matches(PyExc_ValueError) || e.matches(PyExc_TypeError)) {
        const std::string message = py::str(e.value()).cast<std::string>();
        for (const std::string& key : schema.keys) {
          if (message.rfind(key + ": ", 0) == 0) {
            throw beeloop::ParameterError(key, message.substr(key.size() + 2));
          }
        }
      }
      throw beeloop::Error(Describe(Phase{"configure"}, e));
    }
    module_file_.clear();
    if (const py::module_ module = py::module_::import(ref_.module.c_str());
        py::hasattr(module, "__file__")) {
      module_file_ = py::str(module.attr("__file__")).cast<std::string>();
    }
    records_ = false;
  }

  /// Whether the instance has `method` (the optional ones); needs the lock.
  [[nodiscard]] bool Has(const char* method) const { return py::hasattr(object_.get(), method); }

  /// obj.METHOD(args...), METHOD the phase's; needs the lock.
  template <typename... Args>
  py::object Method(const Phase& phase, Args&&... args) const {
    return Call(phase,
                [&] { return object_.get().attr(phase.method)(std::forward<Args>(args)...); });
  }

  /// Runs `body` (which needs the lock held) and returns what it returns,
  /// turning Python's errors and beeloop's into beeloop's, with the slot,
  /// the class, the phase and the traceback.
  template <typename Body>
  auto Call(const Phase& phase, Body&& body) const -> decltype(body()) {
    try {
      return body();
    } catch (py::error_already_set& e) {
      if (e.matches(PyExc_KeyboardInterrupt)) {
        // A Ctrl-C in the host (the beeloop package) that landed in this
        // call: put it back for the host, which looks after every tick and
        // ends the run there, written as interrupted, as SIGINT ends a CLI run.
        PyErr_SetInterrupt();
        throw Interrupted(fmt::format("{} plugin 'python' ({}): interrupted (Ctrl-C) in {}", slot_,
                                      ref_.QualifiedName(), phase.Text()));
      }
      throw beeloop::Error(Describe(phase, e));
    } catch (const py::cast_error& e) {
      throw beeloop::Error(fmt::format("{} plugin 'python' ({}), {}: a value of the wrong type: {}",
                                       slot_, ref_.QualifiedName(), phase.Text(), e.what()));
    } catch (const Interrupted&) {
      throw;
    } catch (const beeloop::Error& e) {
      throw beeloop::Error(fmt::format("{} plugin 'python' ({}), {}: {}", slot_,
                                       ref_.QualifiedName(), phase.Text(), e.what()));
    }
  }

  /// step(make_arg()) for the tick at `time_s`, its result handed to `read`.
  /// After a Ctrl-C nothing is read, and the caller's last output holds for
  /// the tick the run ends at. Takes the lock.
  template <typename MakeArg, typename Read>
  void Step(double time_s, MakeArg&& make_arg, Read&& read) const {
    const py::gil_scoped_acquire lock;
    const Phase phase{"step", time_s};
    try {
      const py::object result = Call(phase, [&] { return object_.get().attr("step")(make_arg()); });
      Call(phase, [&] { read(result); });
    } catch (const Interrupted&) {
    }
  }

  [[nodiscard]] const py::object& object() const { return object_.get(); }
  [[nodiscard]] const bp::ClassRef& ref() const { return ref_; }

  /// Calls start(context) if the class has it.
  void Start(const beeloop::RunContext& c) const {
    const py::gil_scoped_acquire lock;
    if (!Has("start")) return;
    (void)Method(Phase{"start"},
                 PluginTypes().run_context(c.loop_period_s, c.plant_step_s, c.seed, c.real_time));
  }

  void Stop() const {
    if (!object_) return;
    const py::gil_scoped_acquire lock;
    if (Has("stop")) (void)Method(Phase{"stop"});
  }

  /// cost() as (mass_mg, power_mW); unknown without one.
  [[nodiscard]] beeloop::CostEstimate Cost() const {
    const py::gil_scoped_acquire lock;
    if (!Has("cost")) return {};
    const Phase phase{"cost"};
    const py::object c = Method(phase);
    const auto [mass_mg, power_mW] =
        Call(phase, [&] { return c.cast<std::pair<double, double>>(); });
    return {mass_mg, power_mW};
  }

  [[nodiscard]] std::vector<beeloop::MetadataEntry> Metadata() const;
  [[nodiscard]] std::vector<std::string> RecordColumns() const;
  void RecordValues(std::vector<double>* out) const;

 private:
  [[nodiscard]] std::string Describe(const Phase& phase, py::error_already_set& e) const {
    return fmt::format("{} plugin 'python' ({}) raised in {}:\n{}", slot_, ref_.QualifiedName(),
                       phase.Text(), bp::FormatTraceback(e));
  }

  const char* slot_;
  bp::ClassRef ref_;
  bp::Held object_;
  std::string module_file_;
  /// record_columns() gave columns this run: record_values() is asked each tick.
  mutable bool records_ = false;
};

std::vector<beeloop::MetadataEntry> Instance::Metadata() const {
  std::vector<beeloop::MetadataEntry> out = {{"python_class", ref_.QualifiedName(), {}, 0, 0}};
  const py::gil_scoped_acquire lock;
  if (!module_file_.empty()) {
    out.push_back({"python_module_file", module_file_, {}, 0, 0});
    try {
      // What ran: the source's digest, for a run folder read later.
      const py::object source = py::module_::import("pathlib").attr("Path")(module_file_);
      const py::object digest =
          py::module_::import("hashlib").attr("sha256")(source.attr("read_bytes")());
      out.push_back(
          {"python_module_sha256", digest.attr("hexdigest")().cast<std::string>(), {}, 0, 0});
    } catch (py::error_already_set&) {
    }
  }
  out.push_back(
      {"python_version",
       py::str(py::module_::import("platform").attr("python_version")()).cast<std::string>(),
       {},
       0,
       0});
  if (!Has("metadata")) return out;
  const Phase phase{"metadata"};
  const py::object m = Method(phase);
  Call(phase, [&] {
    const py::module_ np = py::module_::import("numpy");
    for (const auto& [key, value] : m.cast<py::dict>()) {
      beeloop::MetadataEntry e;
      e.key = key.cast<std::string>();
      if (py::isinstance<py::str>(value)) {
        e.text = value.cast<std::string>();
      } else {
        const auto a = np.attr("asarray")(value, py::arg("dtype") = "float64")
                           .cast<py::array_t<double, py::array::c_style | py::array::forcecast>>();
        if (a.ndim() > 2 || a.size() == 0) {
          throw beeloop::Error(
              fmt::format("'{}' is not text, a number, or a non-empty 1-D or 2-D array", e.key));
        }
        e.rows = a.ndim() == 2 ? static_cast<int>(a.shape(0)) : 1;
        e.cols = a.ndim() == 0 ? 1 : static_cast<int>(a.shape(a.ndim() - 1));
        e.values.assign(a.data(), a.data() + a.size());
      }
      out.push_back(std::move(e));
    }
  });
  return out;
}

std::vector<std::string> Instance::RecordColumns() const {
  const py::gil_scoped_acquire lock;
  records_ = false;
  if (!Has("record_columns")) return {};
  const Phase phase{"record_columns"};
  const py::object c = Method(phase);
  auto columns = Call(phase, [&] { return c.cast<std::vector<std::string>>(); });
  records_ = !columns.empty();
  return columns;
}

void Instance::RecordValues(std::vector<double>* out) const {
  if (!records_) return;
  const py::gil_scoped_acquire lock;
  const Phase phase{"record_values"};
  const py::object v = Method(phase);
  const auto values = Call(phase, [&] { return v.cast<std::vector<double>>(); });
  out->insert(out->end(), values.begin(), values.end());
}

// ---------------------------------------------------------------------------
// The controller slot.

class PythonController final : public beeloop::IController {
 private:
  void DoConfigure(const beeloop::ParameterSet& p) override {
    bp::EnsureInterpreter();
    instance_.Configure(p);
    const py::gil_scoped_acquire lock;
    if (!instance_.Has("estimate")) {
      throw beeloop::ParameterError(
          "class", fmt::format("{} has no method estimate(), which the controller slot calls",
                               instance_.ref().QualifiedName()));
    }
    wants_calibration_ = false;
    if (instance_.Has("wants_flow_gain_calibration")) {
      const Phase phase{"wants_flow_gain_calibration"};
      const py::object wants = instance_.Method(phase);
      wants_calibration_ = instance_.Call(phase, [&] { return wants.cast<bool>(); });
    }
    limits_ = {};
    if (instance_.Has("limits")) {
      const Phase phase{"limits"};
      const py::object l = instance_.Method(phase);
      if (!l.is_none()) {
        instance_.Call(phase, [&] {
          limits_.thrust_min_N = Number(l, "thrust_min_N");
          limits_.thrust_max_N = Number(l, "thrust_max_N");
          limits_.torque_max_Nm = Vector3(l, "torque_max_Nm");
        });
      }
    }
  }
  void DoStart() override {
    instance_.Start(context());
    last_ = {};
  }
  void DoStop() override { instance_.Stop(); }
  beeloop::Command DoStep(const beeloop::ControlInput& in) override {
    instance_.Step(
        in.time_s, [&] { return ToPython(in); },
        [&](const py::handle& c) {
          last_.thrust_N = Number(c, "thrust_N");
          last_.torque_body_Nm = Vector3(c, "torque_body_Nm");
        });
    return last_;
  }
  beeloop::StateEstimate DoEstimate() const override {
    const py::gil_scoped_acquire lock;
    const Phase phase{"estimate"};
    try {
      const py::object e = instance_.Method(phase);
      instance_.Call(phase, [&] {
        if (py::isinstance<py::sequence>(e) && !py::isinstance<py::str>(e)) {
          const auto v = e.cast<std::vector<double>>();
          if (v.size() != 6) {
            throw beeloop::Error(fmt::format("returned {} numbers; expected 6", v.size()));
          }
          estimate_ = {v[0], v[1], v[2], v[3], v[4], v[5]};
        } else {
          estimate_ = {Number(e, "x_body_m"), Number(e, "xdot_body_mps"),
                       Number(e, "y_body_m"), Number(e, "ydot_body_mps"),
                       Number(e, "psi_rad"),  Number(e, "psidot_radps")};
        }
      });
    } catch (const Instance::Interrupted&) {
    }
    return estimate_;
  }
  bool DoWantsFlowGainCalibration() const override { return wants_calibration_; }
  void DoSetFlowGain(const beeloop::FlowGain& g) override {
    const py::gil_scoped_acquire lock;
    if (!instance_.Has("set_flow_gain")) return;
    (void)instance_.Method(
        Phase{"set_flow_gain"},
        PluginTypes().flow_gain(g.lateral_px_per_s_per_mps, g.vertical_px_per_s_per_mps,
                                g.rotation_u_px_per_s_per_radps, g.rotation_v_px_per_s_per_radps));
  }
  std::optional<beeloop::FlowGain> DoGain() const override {
    const py::gil_scoped_acquire lock;
    if (!instance_.Has("gain")) return std::nullopt;
    const Phase phase{"gain"};
    const py::object g = instance_.Method(phase);
    if (g.is_none()) return std::nullopt;
    return instance_.Call(phase, [&] {
      return beeloop::FlowGain{Number(g, "lateral_px_per_s_per_mps"),
                               Number(g, "vertical_px_per_s_per_mps"),
                               Number(g, "rotation_u_px_per_s_per_radps", false, 0.0),
                               Number(g, "rotation_v_px_per_s_per_radps", false, 0.0)};
    });
  }
  beeloop::CommandLimits DoLimits() const override { return limits_; }
  std::string DoCheckPlant(beeloop::PlantMotion motion) const override {
    const py::gil_scoped_acquire lock;
    if (!instance_.Has("check_plant")) return {};
    const py::object why =
        instance_.Method(Phase{"check_plant"}, std::string(beeloop::ToString(motion)));
    return why.is_none() ? std::string() : py::str(why).cast<std::string>();
  }
  beeloop::CostEstimate DoCost() const override { return instance_.Cost(); }
  std::vector<beeloop::MetadataEntry> DoMetadata() const override { return instance_.Metadata(); }
  std::vector<std::string> DoRecordColumns() const override { return instance_.RecordColumns(); }
  void DoRecordValues(std::vector<double>* out) const override { instance_.RecordValues(out); }

  Instance instance_{beeloop::IController::kSlot};
  bool wants_calibration_ = false;
  beeloop::CommandLimits limits_;
  beeloop::Command last_;
  mutable beeloop::StateEstimate estimate_;
};
BEELOOP_REGISTER_CLASS(beeloop::IController, PythonController, "python",
                       "A controller written in Python (module, class; docs/python.md)", kParams)

// ---------------------------------------------------------------------------
// The flow slot.

class PythonFlow final : public beeloop::IFlow {
 private:
  void DoConfigure(const beeloop::ParameterSet& p) override {
    bp::EnsureInterpreter();
    instance_.Configure(p);
  }
  void DoStart() override {
    instance_.Start(context());
    last_ = {};
  }
  void DoStop() override { instance_.Stop(); }
  beeloop::FlowEstimate DoStep(const beeloop::SensorFrame& frame) override {
    instance_.Step(
        frame.time_s, [&] { return ToPython(frame); },
        [&](const py::handle& f) {
          beeloop::FlowEstimate e;
          e.time_s = frame.time_s;
          e.flow_x_px_per_s = Number(f, "flow_x_px_per_s");
          e.flow_y_px_per_s = Number(f, "flow_y_px_per_s");
          e.confidence = Number(f, "confidence");
          e.valid_pixels = static_cast<int>(Number(f, "valid_pixels", false, 0.0));
          e.rotation_x_px_per_s_per_radps = Number(f, "rotation_x_px_per_s_per_radps", false);
          e.rotation_y_px_per_s_per_radps = Number(f, "rotation_y_px_per_s_per_radps", false);
          e.rate_radps = Vector3(f, "rate_radps", false);
          e.rate_sigma_radps = Vector3(f, "rate_sigma_radps", false);
          e.translation_over_depth_per_s = Vector3(f, "translation_over_depth_per_s", false);
          e.translation_sigma_per_s = Vector3(f, "translation_sigma_per_s", false);
          last_ = e;
        });
    return last_;
  }
  beeloop::CostEstimate DoCost() const override { return instance_.Cost(); }
  std::vector<beeloop::MetadataEntry> DoMetadata() const override { return instance_.Metadata(); }
  std::vector<std::string> DoRecordColumns() const override { return instance_.RecordColumns(); }
  void DoRecordValues(std::vector<double>* out) const override { instance_.RecordValues(out); }

  Instance instance_{beeloop::IFlow::kSlot};
  beeloop::FlowEstimate last_;
};
BEELOOP_REGISTER_CLASS(beeloop::IFlow, PythonFlow, "python",
                       "A flow estimator written in Python (module, class; docs/python.md)",
                       kParams)

}  // namespace
