#pragma once
// Direction configs shared by the link tests.
#include "core/link/link_config.hpp"

namespace amb::link::test_configs {

inline DirectionConfig cable(double km, double vf) {
  DirectionConfig c;
  c.propagation = PropagationForm::kCable;
  c.cable_length_km = km;
  c.velocity_factor = vf;
  return c;
}

inline DirectionConfig fixed(double delay_s) {
  DirectionConfig c;
  c.propagation = PropagationForm::kDelay;
  c.delay_s = delay_s;
  return c;
}

}  // namespace amb::link::test_configs
