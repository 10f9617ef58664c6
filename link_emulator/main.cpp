// amb-link: the cable emulator, the only participant in both DDS domains.
#include "core/dds/process_main.hpp"
#include "link_emulator/link_app.hpp"

int main(int argc, char** argv) {
  return amb::dds::process_main(argc, argv, "amb-link: the cable emulator",
                                [](const amb::dds::ProcessArgs& a) {
                                  const auto e = amb::experiment::load_experiment(a.config);
                                  amb::linkemu::LinkApp app(e, a.partition);
                                  return app.run();
                                });
}
