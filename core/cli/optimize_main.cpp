// beeloop-optimize: `beeloop optimize FILE -o DIR ...` (docs/optimize.md). The
// search itself is Python (Optuna: share/beeloop/python/beeloop_optimize.py);
// this runs it with the interpreter the other scripts use and tells it which
// beeloop to run the trials with (the one beside this program), so that an
// installed and a build tree each run their own.

#include <string>
#include <vector>

#include "tool_support.hpp"

int main(int argc, char** argv) {
  namespace cli = beeloop::cli;
  std::vector<std::string> args = {"--beeloop", (cli::SelfDirectory() / "beeloop").string()};
  for (int i = 1; i < argc; ++i) args.emplace_back(argv[i]);
  std::string why;
  int status = 0;
  if (!cli::RunPythonScript("beeloop_optimize.py", args, &why, &status)) {
    // The script says what was wrong itself; its status is the command's.
    if (status > 0) return status;
    std::cerr << "beeloop optimize: " << why << "\n";
    return cli::kExitFailed;
  }
  return cli::kExitOk;
}
