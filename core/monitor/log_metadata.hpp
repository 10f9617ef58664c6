#pragma once
// The sample log's metadata for an experiment (what amb-monitor and amb-sim write into log.h5).
#include "core/experiment/experiment.hpp"
#include "core/monitor/sample_log.hpp"

namespace amb::monitor {

LogMetadata log_metadata(const experiment::Experiment& e);

}  // namespace amb::monitor
