#pragma once
// What the rotor backend tests share: a decentralised discrete PD loop u = -Kp y - Kd (y_k - y_{k-1}) / Ts
// on the sensor voltages, enough to levitate the rotor so that a comparison over a second is meaningful
// (checked: the closed loop is Schur), with an excitation added on NDEX.
#include "core/plant/plant.hpp"

namespace amb::test {

struct PdLoop {
  double kp = 0.8, kd_s = 6e-4, ts = 1.0 / 12000.0;
  double prev[4] = {0, 0, 0, 0};
  bool first = true;
  ChannelVector update(const plant::Measurement& m, double excitation_V) {
    ChannelVector u;
    u.size = 4;
    for (int c = 0; c < 4; ++c) {
      const double y = m.sensor_V[c];
      const double dy = first ? 0.0 : (y - prev[c]) / ts;
      u[c] = -kp * y - kd_s * dy + (c == 0 ? excitation_V : 0.0);
      prev[c] = y;
    }
    first = false;
    return u;
  }
};

}  // namespace amb::test
