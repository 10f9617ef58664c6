#include "core/hardware/rig_backend.hpp"

#include "core/backend/plant_factory.hpp"
#include "core/hardware/comedi_backend.hpp"
#include "core/hardware/udp_backend.hpp"

namespace amb::hardware {

std::unique_ptr<plant::PlantBackend> make_rig_backend(const experiment::Experiment& e) {
  if (e.hardware.kind == "udp_io") {
    auto b = std::make_unique<UdpBackend>(e.rig_info, e.hardware.udp);
    b->configure();
    return b;
  }
  if (e.hardware.kind == "comedi") {
    auto b = std::make_unique<ComediBackend>(e.rig_info, e.hardware.comedi, make_comedilib_device());
    b->configure();
    return b;
  }
  return plant::make_plant(e);
}

}  // namespace amb::hardware
