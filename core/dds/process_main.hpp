#pragma once
// The thin main() shared by the four processes: parse the common command line, load the experiment,
// run the application object, and map errors to exit codes (2 for bad input, 1 for a failed run).
#include <functional>
#include <string>

namespace CLI {
class App;
}

namespace amb::dds {

struct ProcessArgs {
  std::string config;      // experiment TOML (normally the run folder's config.resolved.toml)
  std::string partition;   // overrides dds.partition
  std::string out;         // monitor: the run folder
  std::string replay;      // monitor: --replay LOG.h5
  int resumed = 0;         // monitor: --resumed N, the Nth start of a monitor of this run (amb-run's restart)
};

/// `extra` may add process-specific options. `run` returns the exit status.
int process_main(int argc, char** argv, const std::string& description, const std::function<int(const ProcessArgs&)>& run,
                 const std::function<void(CLI::App&, ProcessArgs&)>& extra = {});

}  // namespace amb::dds
