// amb-rig: the seabed rig (simulated plant or hardware I/O behind one interface).
#include "core/dds/process_main.hpp"
#include "core/experiment/experiment.hpp"
#include "subsea_rig/rig_app.hpp"

int main(int argc, char** argv) {
  return amb::dds::process_main(argc, argv, "amb-rig: the subsea rig", [](const amb::dds::ProcessArgs& a) {
    const auto e = amb::experiment::load_experiment(a.config);
    amb::rig::RigApp app(e, a.partition);
    return app.run();
  });
}
