#pragma once
/// A run folder written as a transaction, and the signals that end a run early.
///
/// A run never writes into its folder in place. RunFolder::Open checks the
/// path (a folder or nothing, a writable parent, names within the system's
/// limits) and takes a lock before any work, then the run writes into a
/// staging sibling, `NAME.partial`. Commit puts the staging folder in place of
/// `NAME` in one rename (an atomic exchange when `NAME` exists) and removes the
/// old run: a reader sees the old run whole or the new run whole, and a run
/// that fails or is killed never mixes its files with an older run's.
/// A run that fails before its first tick abandons its staging folder: `NAME`
/// stays as it was and nothing is written. A killed run's staging folder (its
/// streamed rows, `incomplete.json` with status "running") is kept, and so is
/// that of a run that failed while writing its files (status "failed"): the
/// next run into the same folder moves it to `NAME.killed` or `NAME.failed`
/// and says so, naming an older folder of that name it replaces.

#include <filesystem>
#include <optional>
#include <string>

namespace beeloop {

/// File a run folder holds while its run has not finished: `"status":
/// "running"` while it runs (and after it was killed), `"failed"` when it
/// failed and could not finish its files.
inline constexpr const char* kIncompleteMarker = "incomplete.json";
/// What kIncompleteMarker is renamed to when a failed run cannot write its
/// "failed" marker (a full disk): a rename needs no new data.
inline constexpr const char* kFailedMarker = "incomplete.failed.json";

/// Why `dir` cannot hold a run (it is a file, its parent is not writable,
/// the path is too long), or nullopt. Creates no folder. For `validate`.
[[nodiscard]] std::optional<std::string> RunFolderProblem(const std::filesystem::path& dir);

class RunFolder {
 public:
  /// Checks `dir`, creates its parent folders, takes the lock
  /// (`.NAME.lock` beside it) and makes a fresh staging folder. Throws
  /// ConfigError (bad input: exit 2) when the folder is unusable or another
  /// run holds the lock.
  explicit RunFolder(std::filesystem::path dir);
  ~RunFolder();
  RunFolder(const RunFolder&) = delete;
  RunFolder& operator=(const RunFolder&) = delete;

  /// Where the run writes until Commit.
  [[nodiscard]] const std::filesystem::path& staging() const { return staging_; }
  /// Where the run is after Commit.
  [[nodiscard]] const std::filesystem::path& path() const { return dir_; }
  /// A note for the user when a killed or failed run's rows were moved
  /// aside, else empty.
  [[nodiscard]] const std::string& note() const { return note_; }

  /// Replace the folder by the staging folder and remove the old run. Throws Error.
  void Commit();
  /// Remove the staging folder and leave the folder as it was: for a run
  /// that failed before it had anything to record. Never throws.
  void Abandon() noexcept;

 private:
  void ReleaseLock() noexcept;

  std::filesystem::path dir_;
  std::filesystem::path staging_;
  std::string note_;
  int lock_fd_ = -1;
  bool committed_ = false;
};

/// Ask every run in this process to end at its next tick boundary, as after
/// signal `signal_number`. Async-signal-safe.
void RequestInterrupt(int signal_number) noexcept;
/// The signal that asked the runs to end, or 0.
[[nodiscard]] int InterruptSignal() noexcept;
/// Forget a request, so that the next run in this process runs: for a host
/// that runs again after an interrupt (the Python package; the CLI exits).
void ClearInterrupt() noexcept;
/// Install handlers for SIGINT, SIGTERM and SIGHUP that call RequestInterrupt.
/// Each handler is one-shot: a second Ctrl-C ends the process at once.
void InstallInterruptHandlers();
/// "SIGINT", "SIGTERM", ... (or "signal N" for one without a name), for messages.
[[nodiscard]] std::string SignalName(int signal_number);
/// Exit status for a run ended by `signal_number`: 128 + the signal (130 for
/// SIGINT, 143 for SIGTERM, 129 for SIGHUP), the shell's convention.
[[nodiscard]] inline int InterruptExitCode(int signal_number) { return 128 + signal_number; }

}  // namespace beeloop
