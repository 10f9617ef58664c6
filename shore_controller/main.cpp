// amb-shore: the shore-side controller.
#include "core/dds/process_main.hpp"
#include "shore_controller/shore_app.hpp"

int main(int argc, char** argv) {
  return amb::dds::process_main(argc, argv, "amb-shore: the shore controller", [](const amb::dds::ProcessArgs& a) {
    const auto e = amb::experiment::load_experiment(a.config);
    amb::experiment::refuse_state_feedback(e, "amb-shore");
    amb::shore::ShoreApp app(e, a.partition);
    return app.run();
  });
}
