#include "core/dds/process_main.hpp"

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>

#include "core/dds/app.hpp"
#include "core/util/error.hpp"

namespace amb::dds {

int process_main(int argc, char** argv, const std::string& description, const std::function<int(const ProcessArgs&)>& run,
                 const std::function<void(CLI::App&, ProcessArgs&)>& extra) {
  CLI::App app{description};
  ProcessArgs args;
  app.add_option("--config", args.config, "experiment TOML file (the run folder's config.resolved.toml)");
  app.add_option("--partition", args.partition, "DDS partition that isolates this run (set by amb-run)");
  if (extra) extra(app, args);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : kExitBadInput;
  }
  if (args.config.empty() && args.replay.empty()) {
    spdlog::error("--config: required");
    return kExitBadInput;
  }
  spdlog::set_pattern("[%H:%M:%S.%e] [%n] [%l] %v");
  install_stop_signals();
  try {
    return run(args);
  } catch (const ConfigError& e) {
    spdlog::error("{}", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return kExitRunFailed;
  }
}

}  // namespace amb::dds
