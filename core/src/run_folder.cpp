#include "beeloop/core/run_folder.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <linux/limits.h>
#include <signal.h>
#include <stdio.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>

#include "beeloop/core/errors.hpp"

namespace beeloop {

namespace fs = std::filesystem;

namespace {

// The longest name a run writes inside its folder, with room for the unique
// suffix of an atomic write's temporary (".tmp.HOST.PID"): 64 + 64 bytes.
constexpr std::size_t kLongestInnerName = 128;
// Suffixes added to the folder's own name for its siblings.
constexpr const char* kStagingSuffix = ".partial";
constexpr const char* kKilledSuffix = ".killed";
constexpr const char* kFailedSuffix = ".failed";
// The longest a sibling's name is beyond the folder's: "." + NAME + ".partial".
constexpr std::size_t kLongestSuffix = 9;

fs::path Sibling(const fs::path& dir, const std::string& prefix, const char* suffix) {
  return dir.parent_path() / (prefix + dir.filename().string() + suffix);
}

/// The folder, absolute and without a trailing separator, so that its name
/// and parent are what a user means by "runs/hover/".
fs::path Normalised(const fs::path& dir) {
  fs::path p = fs::absolute(dir).lexically_normal();
  if (!p.has_filename() && p.has_parent_path()) p = p.parent_path();
  return p;
}

/// Whether a staging folder left behind is a failed run's rather than a
/// killed one's: its marker says "failed" (or was renamed kFailedMarker,
/// on a disk too full for the new one), or it has none but holds the
/// finished files (the run could not take its folder's name). With neither,
/// the run was killed, before it began recording or while it ran.
bool LeftByAFailedRun(const fs::path& staging) {
  std::error_code ec;
  if (fs::exists(staging / kFailedMarker, ec)) return true;
  std::ifstream in(staging / kIncompleteMarker);
  if (!in) {
    return fs::exists(staging / "metrics.json", ec) || fs::exists(staging / "timeseries.csv", ec);
  }
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return text.find("\"status\": \"failed\"") != std::string::npos;
}

std::atomic<int> g_interrupt_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);

extern "C" void OnInterruptSignal(int signal_number) { RequestInterrupt(signal_number); }

}  // namespace

std::optional<std::string> RunFolderProblem(const fs::path& requested) {
  if (requested.empty()) return "the run folder is an empty path";
  const fs::path dir = Normalised(requested);
  const std::string name = dir.filename().string();
  if (name.empty() || name == "." || name == "..") {
    return fmt::format("{} cannot be a run folder: expected a folder name, found '{}'",
                       requested.string(), name);
  }
  if (name.size() + kLongestSuffix > NAME_MAX) {
    return fmt::format("run folder name '{}...' is {} bytes: expected at most {}",
                       name.substr(0, 40), name.size(), NAME_MAX - kLongestSuffix);
  }
  if (dir.string().size() + std::strlen(kStagingSuffix) + 1 + kLongestInnerName >= PATH_MAX) {
    return fmt::format(
        "run folder path is {} bytes: expected at most {} (PATH_MAX {} less room "
        "for the files inside)",
        dir.string().size(), PATH_MAX - std::strlen(kStagingSuffix) - 2 - kLongestInnerName,
        PATH_MAX);
  }
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(dir, ec);
  if (fs::exists(st) && !fs::is_directory(fs::status(dir, ec))) {
    return fmt::format("run folder {} exists and is not a folder", dir.string());
  }
  // The nearest existing ancestor must be a writable folder: the run creates
  // the rest and renames its staging folder there.
  fs::path ancestor = dir.parent_path();
  while (!ancestor.empty() && !fs::exists(ancestor, ec)) ancestor = ancestor.parent_path();
  if (ancestor.empty()) ancestor = "/";
  if (!fs::is_directory(ancestor, ec)) {
    return fmt::format("cannot create run folder {}: {} is not a folder", dir.string(),
                       ancestor.string());
  }
  if (::access(ancestor.c_str(), W_OK | X_OK) != 0) {
    return fmt::format("cannot write run folder {}: {} is not writable ({})", dir.string(),
                       ancestor.string(), std::strerror(errno));
  }
  return std::nullopt;
}

RunFolder::RunFolder(fs::path requested) : dir_(Normalised(requested)) {
  if (const auto why = RunFolderProblem(requested)) throw ConfigError(*why);
  std::error_code ec;
  fs::create_directories(dir_.parent_path(), ec);
  if (ec) {
    throw ConfigError(
        fmt::format("cannot create the parent of run folder {}: {}", dir_.string(), ec.message()));
  }
  const fs::path lock = Sibling(dir_, ".", ".lock");
  lock_fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0) {
    throw ConfigError(
        fmt::format("cannot create lock file {}: {}", lock.string(), std::strerror(errno)));
  }
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    char holder[32] = {0};
    (void)::pread(lock_fd_, holder, sizeof holder - 1, 0);
    ::close(lock_fd_);
    lock_fd_ = -1;
    throw ConfigError(
        fmt::format("run folder {} is being written by another run (process {}, "
                    "lock {}): wait for it or choose another folder with -o",
                    dir_.string(), holder[0] ? holder : "?", lock.string()));
  }
  const std::string pid = std::to_string(::getpid());
  if (::ftruncate(lock_fd_, 0) == 0) (void)::pwrite(lock_fd_, pid.data(), pid.size(), 0);

  staging_ = Sibling(dir_, "", kStagingSuffix);
  if (fs::exists(fs::symlink_status(staging_, ec))) {
    // Left by a run that was killed or failed while writing: its rows are
    // worth keeping, once, under a name that says which.
    const bool failed = LeftByAFailedRun(staging_);
    const char* what = failed ? "failed" : "killed";
    const fs::path aside = Sibling(dir_, "", failed ? kFailedSuffix : kKilledSuffix);
    const bool replacing = fs::exists(fs::symlink_status(aside, ec));
    fs::remove_all(aside, ec);
    fs::rename(staging_, aside, ec);
    if (ec) {
      ReleaseLock();  // a constructor that throws runs no destructor
      throw Error(fmt::format("cannot move the {} run's folder {} aside to {}: {}", what,
                              staging_.string(), aside.string(), ec.message()));
    }
    note_ = fmt::format(
        "the rows of a {} run into this folder were moved to {}{}", what, aside.string(),
        replacing ? fmt::format(" (in place of the older {} run's there)", what) : std::string());
  }
  if (!fs::create_directory(staging_, ec) || ec) {
    ReleaseLock();
    throw ConfigError(fmt::format("cannot create staging folder {}: {}", staging_.string(),
                                  ec ? ec.message() : "it exists"));
  }
}

RunFolder::~RunFolder() {
  // An uncommitted staging folder stays: it is what a failed Commit or an
  // exception out of the run leaves for the user to inspect.
  ReleaseLock();
}

void RunFolder::ReleaseLock() noexcept {
  if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the flock
  lock_fd_ = -1;
}

void RunFolder::Commit() {
  if (committed_) return;
  std::error_code ec;
  const bool replace = fs::exists(fs::symlink_status(dir_, ec));
  if (replace) {
    // One atomic step: the new run takes the name, the old run the staging name.
    if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, dir_.c_str(), RENAME_EXCHANGE) != 0) {
      const int err = errno;
      if (err != EINVAL && err != ENOSYS) {
        throw Error(fmt::format("cannot put run folder {} in place of {}: {}", staging_.string(),
                                dir_.string(), std::strerror(err)));
      }
      // A file system without exchange (some network ones): move the old run
      // aside first. A crash between the two renames leaves both runs whole.
      const fs::path old = Sibling(dir_, ".", ".old");
      fs::remove_all(old, ec);
      fs::rename(dir_, old, ec);
      if (!ec) fs::rename(staging_, dir_, ec);
      if (ec) {
        throw Error(fmt::format("cannot put run folder {} in place of {}: {}", staging_.string(),
                                dir_.string(), ec.message()));
      }
      fs::remove_all(old, ec);
    } else {
      fs::remove_all(staging_, ec);  // now the old run
    }
  } else {
    fs::rename(staging_, dir_, ec);
    if (ec) {
      throw Error(fmt::format("cannot rename {} to {}: {}", staging_.string(), dir_.string(),
                              ec.message()));
    }
  }
  // The renames themselves reach the disk with the parent folder.
  const int parent = ::open(dir_.parent_path().c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (parent >= 0) {
    (void)::fsync(parent);
    ::close(parent);
  }
  committed_ = true;
}

void RunFolder::Abandon() noexcept {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

void RequestInterrupt(int signal_number) noexcept {
  int expected = 0;
  g_interrupt_signal.compare_exchange_strong(expected, signal_number);
}

int InterruptSignal() noexcept { return g_interrupt_signal.load(); }

void ClearInterrupt() noexcept { g_interrupt_signal.store(0); }

std::string SignalName(int signal_number) {
  const char* abbrev = sigabbrev_np(signal_number);
  return abbrev == nullptr ? fmt::format("signal {}", signal_number) : fmt::format("SIG{}", abbrev);
}

void InstallInterruptHandlers() {
  struct sigaction action {};
  action.sa_handler = &OnInterruptSignal;
  sigemptyset(&action.sa_mask);
  // No SA_RESTART: a blocking read or sleep returns EINTR, so the loop sees
  // the request within a tick. One-shot: a second signal takes the default
  // action and ends the process at once.
  action.sa_flags = SA_RESETHAND;
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) ::sigaction(sig, &action, nullptr);
}

}  // namespace beeloop
