// beeloop-sweep: run a grid of closed loops (paper Section IV, Table I) and
// summarise it (Fig. 11). `beeloop sweep ...` dispatches here.
//
// Each point runs as its own `beeloop run` process: a point that crashes or
// hangs its plugins cannot take the sweep down, points run in parallel on
// separate cores, and every point folder is an ordinary run folder.

#include <fcntl.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <thread>
#include <type_traits>
#include <variant>

#include "beeloop/core/atomic_file.hpp"
#include "beeloop/core/config.hpp"
#include "beeloop/core/errors.hpp"
#include "beeloop/core/plugin_loader.hpp"
#include "beeloop/core/run_folder.hpp"
#include "beeloop/core/sensor.hpp"
#include "beeloop/core/simulation.hpp"
#include "slurm.hpp"
#include "sweep.hpp"
#include "tool_support.hpp"

namespace fs = std::filesystem;
using namespace beeloop::sweep;

namespace {

/// The camera each point's sensor reports, asked of the configured plugin (any sensor, not
/// only the bundled ones), once per distinct sensor configuration: Table I's 240 points have
/// 12 (a configure loads the sensor's LUT).
class SensorCameras {
 public:
  explicit SensorCameras(beeloop::PluginLoader& loader) : loader_(loader) {}
  beeloop::CameraSpec Of(const beeloop::RunConfig& config) {
    const beeloop::SlotConfig& slot = config.slots.at(beeloop::ISensor::kSlot);
    std::string key = slot.plugin;
    for (const auto& [name, value] : slot.params.values()) {
      key += "\n" + name + "=" +
             std::visit(
                 [](const auto& v) -> std::string {
                   using T = std::decay_t<decltype(v)>;
                   if constexpr (std::is_same_v<T, std::string>) {
                     return v;
                   } else if constexpr (std::is_same_v<T, std::vector<double>>) {
                     return fmt::format("[{}]", fmt::join(v, ","));
                   } else {
                     return fmt::format("{}", v);
                   }
                 },
                 value);
    }
    const auto found = cameras_.find(key);
    if (found != cameras_.end()) return found->second;
    auto sensor = loader_.Create<beeloop::ISensor>(slot.plugin);
    beeloop::ConfigureSlot(*sensor, config, beeloop::ISensor::kSlot);
    return cameras_.emplace(key, sensor->Camera()).first->second;
  }

 private:
  beeloop::PluginLoader& loader_;
  std::map<std::string, beeloop::CameraSpec> cameras_;
};

using beeloop::cli::kExitBadInput;
using beeloop::cli::kExitFailed;
using beeloop::cli::kExitOk;
using beeloop::cli::SelfDirectory;

std::string ReadText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::string Describe(const SweepSpec& spec, const Point& p) {
  std::string s;
  for (std::size_t i = 0; i < spec.axes.size(); ++i) {
    s += fmt::format("{}{}={}", i ? " " : "", spec.axes[i].key, p.labels[i]);
  }
  return s;
}

std::string Clock(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const long t = std::lround(s);
  return t >= 3600 ? fmt::format("{}h{:02d}m", t / 3600, (t / 60) % 60)
                   : fmt::format("{}m{:02d}s", t / 60, t % 60);
}

/// Spawns `argv` with stdout and stderr going to `log`; returns the pid.
pid_t Spawn(const std::vector<std::string>& args, const fs::path& log) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  posix_spawn_file_actions_addclose(&actions, STDIN_FILENO);
  std::vector<std::string> copy = args;
  std::vector<char*> argv;
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  // Each point in its own process group: Ctrl-C reaches the sweep alone, which
  // passes it on once (a second SIGINT would kill a point mid-write).
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attr, 0);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, copy[0].c_str(), &actions, &attr, argv.data(), environ);
  posix_spawnattr_destroy(&attr);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    throw beeloop::Error(fmt::format("cannot start {}: {}", copy[0], std::strerror(rc)));
  }
  return pid;
}

/// Runs `args` (args[0] looked up on PATH) and returns its exit code (-1 if
/// it did not start or was killed), its stdout and stderr in `output`.
int RunCapture(const std::vector<std::string>& args, std::string* output) {
  int pipe_fds[2];
  if (::pipe(pipe_fds) != 0) throw beeloop::Error(fmt::format("pipe: {}", std::strerror(errno)));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDERR_FILENO);
  posix_spawn_file_actions_addclose(&actions, pipe_fds[0]);
  posix_spawn_file_actions_addclose(&actions, pipe_fds[1]);
  std::vector<std::string> copy = args;
  std::vector<char*> argv;
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, copy[0].c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(pipe_fds[1]);
  output->clear();
  if (rc != 0) {
    ::close(pipe_fds[0]);
    *output = fmt::format("cannot start {}: {}", copy[0], std::strerror(rc));
    return -1;
  }
  char buffer[4096];
  for (;;) {
    const ssize_t n = ::read(pipe_fds[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    output->append(buffer, static_cast<std::size_t>(n));
  }
  ::close(pipe_fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// Whether `name` is an executable on PATH.
bool OnPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (!dir.empty() && ::access((fs::path(dir) / name).c_str(), X_OK) == 0) return true;
  }
  return false;
}

/// The job ids a previous `--slurm` recorded in DIR/slurm/submitted.txt
/// (`array JOBID` and `summarize JOBID` lines).
std::map<std::string, std::string> SubmittedJobs(const fs::path& dir) {
  std::map<std::string, std::string> jobs;
  std::istringstream in(ReadText(dir / "slurm" / "submitted.txt"));
  std::string key, id;
  while (in >> key >> id) jobs[key] = id;
  return jobs;
}

/// squeue's view of those jobs: "JOBID STATE REASON" lines, one per task;
/// "" when none is queued any more (squeue answers "Invalid job id" for jobs
/// that have left the queue); nullopt, with squeue's answer in `why`, when
/// squeue could not say (the controller unreachable, say).
std::optional<std::string> QueuedJobs(const std::map<std::string, std::string>& jobs,
                                      std::string* why) {
  std::vector<std::string> ids;
  for (const auto& [key, id] : jobs) ids.push_back(id);
  if (ids.empty() || !OnPath("squeue")) return std::string();
  std::string out;
  if (RunCapture({"squeue", "-h", "-j", fmt::format("{}", fmt::join(ids, ",")), "-o", "%i %T %r"},
                 &out) != 0) {
    if (out.find("Invalid job id") != std::string::npos) return std::string();
    *why = out.substr(0, out.find('\n'));
    return std::nullopt;
  }
  return out;
}

/// Draws Fig. 11 from summary.csv with the bundled matplotlib script: the
/// true velocity's metrics in fig11.png, the flow-based estimate's in
/// fig11_estimate.png.
bool Plot(const SweepSpec& spec, const fs::path& dir, std::string* why) {
  for (const char* signal : {"true", "estimate"}) {
    const bool truth = std::string_view(signal) == "true";
    std::vector<std::string> args = {(dir / "summary.csv").string(),
                                     (dir / (truth ? "fig11.png" : "fig11_estimate.png")).string(),
                                     "--signal", signal};
    if (!spec.panel_axes.empty()) {
      args.insert(args.end(), {"--panels", fmt::format("{}", fmt::join(spec.panel_axes, ","))});
    }
    args.insert(args.end(), {"--bars", fmt::format("{}", fmt::join(spec.bar_axes, ","))});
    if (!beeloop::cli::RunPythonScript("beeloop_sweep_plot.py", args, why)) return false;
  }
  return true;
}

struct Options {
  std::string sweep_file, output_dir, shard = "0/1";
  int jobs = 0;
  bool dry_run = false, summarize = false, plot = true, status = false, slurm = false;
  SlurmOptions slurm_options;
};

/// Where each point stands, from its folder.
enum class PointState { kDone, kStale, kStarted, kDamaged, kNotRun };

/// `beeloop sweep FILE -o DIR --status`.
int Status(const SweepSpec& spec, const std::vector<Point>& points,
           const std::vector<PointState>& states,
           const std::vector<std::optional<PointResult>>& results, const fs::path& dir) {
  std::size_t done = 0, completed = 0, stale = 0, started = 0, damaged = 0, not_run = 0;
  std::vector<std::string> started_ids;
  for (const Point& p : points) {
    switch (states[p.index]) {
      case PointState::kDone: {
        ++done;
        if (results[p.index]->status == "completed") ++completed;
        break;
      }
      case PointState::kStale:
        ++stale;
        break;
      case PointState::kStarted:
        ++started;
        started_ids.push_back(p.id);
        break;
      case PointState::kDamaged:
        ++damaged;
        break;
      case PointState::kNotRun:
        ++not_run;
        break;
    }
  }
  std::cout << fmt::format(
      "{}: {} points in {}\n  done {} ({} completed, {} other statuses), stale {} (configuration "
      "changed), started without a result {} (failed, cancelled or running), damaged or "
      "interrupted {} (run again on resume), not run {}\n",
      spec.file.string(), points.size(), dir.string(), done, completed, done - completed, stale,
      started, damaged, not_run);
  if (!started_ids.empty()) {
    std::cout << fmt::format("  started without a result: {} (logs in {})\n",
                             fmt::join(started_ids, " "), (dir / "logs").string());
  }
  const auto jobs = SubmittedJobs(dir);
  if (jobs.empty()) return kExitOk;
  std::cout << fmt::format("  SLURM: array job {}, summarize job {} (slurm/submitted.txt)\n",
                           jobs.count("array") ? jobs.at("array") : "?",
                           jobs.count("summarize") ? jobs.at("summarize") : "?");
  if (!OnPath("squeue")) {
    std::cout << "  (squeue is not on PATH: no queue state)\n";
    return kExitOk;
  }
  std::string why;
  const std::optional<std::string> queued = QueuedJobs(jobs, &why);
  if (!queued) {
    std::cout << "  squeue could not say: " << why << "\n";
  } else if (queued->empty()) {
    std::cout << "  squeue: none of them is queued any more\n";
  } else {
    std::istringstream lines(*queued);
    std::string line;
    while (std::getline(lines, line)) std::cout << "  squeue: " << line << "\n";
  }
  if (OnPath("sacct")) {
    std::string out;
    const std::string ids = jobs.count("array") ? jobs.at("array") : "";
    if (!ids.empty() &&
        RunCapture({"sacct", "-n", "-X", "-j", ids, "-o", "JobID,State,ExitCode"}, &out) == 0) {
      std::istringstream lines(out);
      std::string line;
      while (std::getline(lines, line)) std::cout << "  sacct: " << line << "\n";
    } else {
      std::cout << "  sacct: " << out.substr(0, out.find('\n')) << "\n";
    }
  }
  return kExitOk;
}

/// `--slurm`: the scripts for the shards that still have work, submitted
/// (the array, then the summary after it) unless --print-only.
int SubmitToSlurm(const Options& o, const std::vector<Point>& points,
                  const std::vector<PointState>& states, const fs::path& dir) {
  const SlurmOptions& so = o.slurm_options;
  SlurmSweep sweep;
  sweep.beeloop = SelfDirectory() / "beeloop";
  sweep.sweep_file = fs::absolute(o.sweep_file);
  sweep.dir = dir;
  sweep.name = "beeloop-" + fs::path(o.sweep_file).stem().string();
  // One task per point by default, up to SLURM's default MaxArraySize (1001
  // indices: 0..1000); beyond that the shards hold several points each.
  constexpr std::size_t kDefaultMaxArrayTasks = 1000;
  sweep.shards = so.array_tasks > 0 ? std::min(so.array_tasks, points.size())
                                    : std::min(points.size(), kDefaultMaxArrayTasks);
  // sbatch reads #SBATCH lines itself: no quoting there, and % starts a pattern.
  for (const auto& [what, text] :
       {std::pair<const char*, std::string>{"the sweep folder", dir.string()},
        std::pair<const char*, std::string>{"the sweep file's name", sweep.name}}) {
    if (text.find_first_of(" \t\n%\"'") != std::string::npos) {
      throw beeloop::ConfigError(fmt::format(
          "--slurm: {} '{}' holds a space, a quote or '%', which #SBATCH lines cannot carry; "
          "choose another",
          what, text));
    }
  }
  std::set<std::size_t> tasks;
  std::size_t to_run = 0;
  for (const Point& p : points) {
    if (states[p.index] == PointState::kDone) continue;
    tasks.insert(p.index % sweep.shards);
    ++to_run;
  }
  std::cout << fmt::format("  {} of {} points to run: {} of {} array tasks\n", to_run,
                           points.size(), tasks.size(), sweep.shards);
  if (tasks.empty()) {
    std::cout << "  every point is up to date: nothing to submit (summary.csv rewritten)\n";
    return kExitOk;
  }
  if (!so.print_only) {
    std::string why;
    const auto previous = SubmittedJobs(dir);
    const std::optional<std::string> queued = QueuedJobs(previous, &why);
    if (!queued) {
      throw beeloop::ConfigError(fmt::format(
          "{}: cannot tell whether the sweep's previous SLURM jobs are still queued (squeue: "
          "{}); two writers per point would collide, so nothing is submitted",
          (dir / "slurm" / "submitted.txt").string(), why));
    }
    if (!queued->empty()) {
      throw beeloop::ConfigError(fmt::format(
          "{}: the sweep's previous SLURM jobs are still queued (two writers per point would "
          "collide); wait for them or scancel them:\n{}",
          (dir / "slurm" / "submitted.txt").string(), *queued));
    }
  }
  fs::create_directories(dir / "slurm" / "logs");
  const std::vector<std::size_t> task_list(tasks.begin(), tasks.end());
  const fs::path array_script = dir / "slurm" / "array.sbatch";
  const fs::path summarize_script = dir / "slurm" / "summarize.sbatch";
  beeloop::WriteFileAtomically(array_script, ArrayScript(sweep, so, task_list));
  beeloop::WriteFileAtomically(summarize_script, SummarizeScript(sweep, so));
  const std::string submit =
      fmt::format("jid=$(sbatch --parsable {}) && sbatch --parsable --dependency=afterany:$jid {}",
                  ShellQuote(array_script.string()), ShellQuote(summarize_script.string()));
  std::cout << fmt::format("  wrote {} and {}\n", array_script.string(), summarize_script.string());
  if (so.print_only) {
    std::cout << "  submit them with:\n    " << submit << "\n";
    return kExitOk;
  }
  if (!OnPath("sbatch")) {
    throw beeloop::ConfigError(
        "--slurm: sbatch is not on PATH (is this a SLURM login node?); --print-only writes the "
        "scripts without submitting them");
  }
  std::string out;
  if (RunCapture({"sbatch", "--parsable", array_script.string()}, &out) != 0 || !ParseJobId(out)) {
    throw beeloop::Error(fmt::format("sbatch {} failed: {}", array_script.string(), out));
  }
  const std::string array_id = *ParseJobId(out);
  // Recorded at once: should the next sbatch fail, a resubmission still
  // sees this array and refuses to start a second writer on its points.
  beeloop::WriteFileAtomically(dir / "slurm" / "submitted.txt",
                               fmt::format("array {}\n", array_id));
  if (RunCapture(
          {"sbatch", "--parsable", "--dependency=afterany:" + array_id, summarize_script.string()},
          &out) != 0 ||
      !ParseJobId(out)) {
    throw beeloop::Error(fmt::format(
        "sbatch {} failed: {} (the array, job {}, was submitted; summarise by hand with "
        "`beeloop sweep {} -o {} --summarize` once it has ended)",
        summarize_script.string(), out, array_id, o.sweep_file, dir.string()));
  }
  const std::string summarize_id = *ParseJobId(out);
  beeloop::WriteFileAtomically(dir / "slurm" / "submitted.txt",
                               fmt::format("array {}\nsummarize {}\n", array_id, summarize_id));
  std::cout << fmt::format(
      "  submitted array job {} ({} tasks) and summarize job {} (after it)\n"
      "  follow it with: beeloop sweep {} -o {} --status\n",
      array_id, tasks.size(), summarize_id, o.sweep_file, dir.string());
  return kExitOk;
}

int Sweep(const Options& o) {
  if (o.slurm) ValidateSlurmOptions(o.slurm_options);  // before anything is read or written
  const SweepSpec spec = LoadSweepFile(o.sweep_file);
  const std::vector<Point> points = ExpandGrid(spec);
  const Shard shard = ParseShard(o.shard);
  const fs::path dir = fs::absolute(o.output_dir.empty() ? fs::path("runs") / "sweeps" /
                                                               fs::path(o.sweep_file).stem()
                                                         : fs::path(o.output_dir));

  // Every point is checked before any runs: a typo in the last value of an
  // axis is found now, not hours into the sweep. Each point's resolved
  // configuration is also what tells a finished point folder from a stale one.
  // Per-point plots are off: Fig. 11 is the sweep's plot (a point's `set` or
  // axis may turn them on again: later --set wins).
  beeloop::PluginLoader loader;
  SensorCameras cameras(loader);
  std::vector<std::vector<std::string>> overrides(points.size());
  std::vector<std::string> expected(points.size());
  std::vector<double> work(points.size(), 1.0);
  for (const Point& p : points) {
    overrides[p.index] = {"run.plot=false"};
    overrides[p.index].insert(overrides[p.index].end(), p.overrides.begin(), p.overrides.end());
    try {
      beeloop::RunConfig config = beeloop::LoadRunConfig(spec.base, overrides[p.index], loader);
      config.run.Set("output_dir", PointDirectory(dir, p).string());
      expected[p.index] = beeloop::ResolvedConfigYaml(config);
      work[p.index] = EstimatedWork(config, cameras.Of(config));
    } catch (const beeloop::ConfigError& e) {
      throw beeloop::ConfigError(
          fmt::format("{}: point {} ({}): {}", o.sweep_file, p.id, Describe(spec, p), e.what()));
    }
  }
  std::cout << fmt::format(
      "beeloop sweep: {} points ({}), base {}, folder {}\n", points.size(),
      [&] {
        std::vector<std::string> dims;
        for (const auto& a : spec.axes) {
          dims.push_back(fmt::format("{} {}", a.values.size(), a.key));
        }
        return fmt::format("{}", fmt::join(dims, " x "));
      }(),
      spec.base.string(), dir.string());
  if (o.dry_run) {
    for (const Point& p : points) {
      if (!shard.Owns(p)) continue;
      std::cout << fmt::format("{}  {}\n", p.id, fmt::join(p.overrides, " "));
    }
    return kExitOk;
  }

  std::vector<std::optional<PointResult>> results(points.size());
  // The status summary.csv gives a point without a result.
  std::vector<std::string> no_result(points.size(), "not_run");
  std::vector<PointState> states(points.size(), PointState::kNotRun);
  std::vector<std::size_t> todo;
  for (const Point& p : points) {
    const fs::path pd = PointDirectory(dir, p);
    PointReading reading = ReadPoint(pd);
    const auto& r = reading.result;
    if (r && ReadText(pd / "config.yaml") == expected[p.index]) {
      results[p.index] = r;
      states[p.index] = PointState::kDone;
      continue;
    }
    if (r) {
      states[p.index] = PointState::kStale;
    } else if (reading.state == PointReading::State::kDamaged ||
               reading.state == PointReading::State::kInterrupted) {
      // Not done, whatever it holds: one bad file must not stop the sweep.
      states[p.index] = PointState::kDamaged;
      no_result[p.index] =
          reading.state == PointReading::State::kDamaged ? "damaged" : "interrupted";
      const char* action = o.summarize || o.status || o.slurm ? "counted as not done"
                           : shard.Owns(p)                    ? "running it again"
                                                              : "its shard runs it again";
      std::cerr << fmt::format("beeloop sweep: point {}: {}; {}\n", p.id, reading.problem, action);
    } else if (fs::exists(dir / "logs" / (p.id + ".log"))) {
      states[p.index] = PointState::kStarted;
    }
    if (shard.Owns(p)) todo.push_back(p.index);
  }
  if (o.status) return Status(spec, points, states, results, dir);

  fs::create_directories(dir / "points");
  fs::create_directories(dir / "logs");
  beeloop::WriteFileAtomically(dir / "sweep.yaml", ReadText(o.sweep_file));
  auto write_summary = [&] {
    beeloop::WriteFileAtomically(dir / "summary.csv", SummaryCsv(spec, points, results, no_result));
    beeloop::WriteFileAtomically(dir / "pareto.csv", ParetoCsv(spec, points, results));
  };
  if (o.slurm) {
    write_summary();
    return SubmitToSlurm(o, points, states, dir);
  }
  const std::size_t owned = static_cast<std::size_t>(
      std::count_if(points.begin(), points.end(), [&](const Point& p) { return shard.Owns(p); }));
  std::cout << fmt::format("  shard {}: {} points, {} up to date, {} to run\n", o.shard, owned,
                           owned - todo.size(), todo.size());

  // Longest first: with a pool of workers the short points fill in at the end
  // instead of one long point running alone on a machine otherwise idle.
  {
    std::vector<double> todo_work;
    for (const std::size_t i : todo) todo_work.push_back(work[i]);
    std::vector<std::size_t> ordered;
    for (const std::size_t k : LongestFirst(todo_work)) ordered.push_back(todo[k]);
    todo = std::move(ordered);
  }
  double work_left = 0, work_done = 0;
  for (const std::size_t i : todo) work_left += work[i];
  const std::size_t jobs = o.jobs > 0
                               ? static_cast<std::size_t>(o.jobs)
                               : std::max<std::size_t>(1, std::thread::hardware_concurrency());
  const std::string beeloop_exe = (SelfDirectory() / "beeloop").string();
  std::map<pid_t, std::pair<std::size_t, std::chrono::steady_clock::time_point>> running;
  std::size_t next = 0, done = 0, failures = 0;
  const auto start = std::chrono::steady_clock::now();
  // Ctrl-C (or SIGTERM from a batch system) stops the sweep cleanly: no new
  // point starts, the running ones end at their next tick with their folders
  // written ("interrupted", run again on resume), the summary is written, and
  // the sweep exits 128 + the signal. A second signal kills at once.
  beeloop::InstallInterruptHandlers();
  int forwarded = 0;
  while (!o.summarize && (next < todo.size() || !running.empty())) {
    if (const int sig = beeloop::InterruptSignal(); sig != 0 && forwarded == 0) {
      forwarded = sig;
      // A signal from a terminal reached the points too; one sent to this
      // process alone (kill PID, scancel) is passed on.
      for (const auto& [child, info] : running) ::kill(child, sig);
      std::cerr << fmt::format(
          "beeloop sweep: {} received: waiting for {} running point(s) to "
          "stop, {} not started\n",
          beeloop::SignalName(sig), running.size(), todo.size() - next);
    }
    while (forwarded == 0 && next < todo.size() && running.size() < jobs) {
      const Point& p = points[todo[next++]];
      std::error_code ec;
      fs::remove_all(PointDirectory(dir, p), ec);  // a stale or partial folder
      std::vector<std::string> args = {beeloop_exe, "run", spec.base.string()};
      for (const auto& ov : overrides[p.index]) args.insert(args.end(), {"--set", ov});
      args.insert(args.end(), {"-o", PointDirectory(dir, p).string(), "-q"});
      running[Spawn(args, dir / "logs" / (p.id + ".log"))] = {p.index,
                                                              std::chrono::steady_clock::now()};
    }
    if (running.empty()) break;  // interrupted with nothing left running
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      throw beeloop::Error(fmt::format("waitpid: {}", std::strerror(errno)));
    }
    auto it = running.find(pid);
    if (it == running.end()) continue;
    const auto [index, began] = it->second;
    running.erase(it);
    const Point& p = points[index];
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
    // Exit 1 with a complete folder is a finished run whose status is not
    // "completed" (the bee hit the ground): a result like any other.
    const bool exited = WIFEXITED(status);
    const int code = exited ? WEXITSTATUS(status) : -1;
    std::string outcome;
    results[index].reset();
    if (exited && (code == 0 || code == 1)) {
      // A run that fails before its first tick writes nothing and leaves the
      // folder as it was. The stale folder was removed before the run; this
      // also keeps out one that another writer (a shard) left meanwhile.
      const fs::path pd = PointDirectory(dir, p);
      if (ReadText(pd / "config.yaml") == expected[index]) results[index] = ReadPointResult(pd);
    }
    ++done;
    // A point that ended by the signal this sweep passed on to it: before its
    // run installs its handlers (start-up) the signal's default action ends
    // it, which is an interruption too, not a failure.
    const bool killed_by_forwarded =
        !exited && WIFSIGNALED(status) && forwarded != 0 && WTERMSIG(status) == forwarded;
    if (!results[index] && ((exited && code > 128) || killed_by_forwarded)) {
      no_result[index] = "interrupted";  // the point's own run was interrupted
      outcome = exited ? fmt::format("interrupted (exit {})", code)
                       : fmt::format("interrupted ({} before it could stop cleanly)",
                                     beeloop::SignalName(WTERMSIG(status)));
    } else if (results[index]) {
      const PointResult& r = *results[index];
      outcome = fmt::format("{}, max |v| {} m/s, convergence {} s", r.status,
                            r.max_abs_velocity_mps, r.convergence_time_s);
    } else {
      no_result[index] = "failed";
      ++failures;
      outcome = exited ? fmt::format("FAILED (exit {}), see {}", code,
                                     (dir / "logs" / (p.id + ".log")).string())
                       : fmt::format("FAILED (signal {}), see {}", WTERMSIG(status),
                                     (dir / "logs" / (p.id + ".log")).string());
    }
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    // By estimated work, not by points: the longest points run first.
    work_done += work[index];
    work_left -= work[index];
    const double eta = work_done > 0 ? elapsed / work_done * std::max(0.0, work_left) : 0.0;
    std::cerr << fmt::format("[{}/{}] {} {:.1f} s ({}): {}  ETA {}\n", done, todo.size(), p.id,
                             wall_s, Describe(spec, p), outcome, Clock(eta));
    write_summary();  // after every point: an interrupted sweep keeps what it has
  }
  write_summary();
  std::cout << fmt::format("  summary: {} (the cost trade-off: {})\n",
                           (dir / "summary.csv").string(), (dir / "pareto.csv").string());
  if (forwarded != 0) {
    std::cerr << fmt::format("beeloop sweep: interrupted; run the same command again to resume\n");
    return beeloop::InterruptExitCode(forwarded);
  }
  if (o.plot) {
    std::string why;
    if (Plot(spec, dir, &why)) {
      std::cout << fmt::format("  plot: {} (the estimate's: fig11_estimate.png)\n",
                               (dir / "fig11.png").string());
    } else {
      std::cerr << "  (plot skipped: " << why << ")\n";
    }
    if (beeloop::cli::RunPythonScript(
            "beeloop_pareto_plot.py",
            {(dir / "summary.csv").string(), (dir / "pareto.csv").string(),
             (dir / "pareto.png").string()},
            &why)) {
      std::cout << fmt::format("  plot: {}\n", (dir / "pareto.png").string());
    } else {
      std::cerr << "  (pareto plot skipped: " << why << ")\n";
    }
  }
  if (failures > 0) {
    std::cerr << fmt::format("beeloop sweep: {} of {} points failed\n", failures, todo.size());
    return kExitFailed;
  }
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "beeloop sweep: run a grid of closed loops (Table I) in parallel processes and summarise "
      "it (summary.csv, Fig. 11 box plots). Resumable: finished, up-to-date points are kept."};
  beeloop::cli::NameTool(app, "beeloop sweep");
  Options o;
  app.add_option("sweep", o.sweep_file, "Sweep file (docs/sweep.md)")->required();
  app.add_option("-o,--output", o.output_dir, "Sweep folder (default runs/sweeps/<file stem>)");
  app.add_option("-j,--jobs", o.jobs, "Points run at once (default: one per core)")
      ->check(CLI::PositiveNumber);
  app.add_option("--shard", o.shard,
                 "I/N: run only points with index % N == I (cluster job arrays)");
  app.add_flag("--dry-run", o.dry_run, "Check every point and list them; run nothing");
  app.add_flag("--summarize", o.summarize,
               "Run nothing: rewrite summary.csv and the plot from the point folders");
  app.add_flag("!--no-plot", o.plot, "Do not draw fig11.png and fig11_estimate.png");
  app.add_flag("--status", o.status,
               "Run nothing: points done / stale / started / not run, and the SLURM jobs' state");
  auto* slurm = app.add_flag("--slurm", o.slurm,
                             "Submit the sweep to SLURM as a job array of shards plus a summarize "
                             "job after it (docs/cluster.md)");
  SlurmOptions& so = o.slurm_options;
  app.add_option("--array-tasks", so.array_tasks,
                 "--slurm: shards (array tasks) to cut the sweep into (default: one per point)")
      ->check(CLI::PositiveNumber)
      ->needs(slurm);
  app.add_option("--partition", so.partition, "--slurm: the partition to submit to")->needs(slurm);
  app.add_option("--time", so.time, "--slurm: each task's time limit, HH:MM:SS")->needs(slurm);
  app.add_option("--cpus-per-task", so.cpus_per_task,
                 "--slurm: cores per task; each task runs that many points at once (default 1)")
      ->check(CLI::PositiveNumber)
      ->needs(slurm);
  app.add_option("--max-running", so.max_running,
                 "--slurm: array tasks running at once (sbatch --array=...%M)")
      ->check(CLI::PositiveNumber)
      ->needs(slurm);
  app.add_option("--sbatch-arg", so.sbatch_args,
                 "--slurm: one more #SBATCH option, e.g. --account=lab (repeatable)")
      ->needs(slurm);
  app.add_flag("--print-only", so.print_only,
               "--slurm: write the scripts and the command that submits them; submit nothing")
      ->needs(slurm);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kExitOk : kExitBadInput;
  }
  return beeloop::cli::RunWithExitCodes([&] { return Sweep(o); });
}
