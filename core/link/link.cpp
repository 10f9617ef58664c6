#include "core/link/link.hpp"

#include <string>

namespace amb::link {

LinkDirection make_direction(const LinkConfig& config, Direction which) {
  return LinkDirection(config.direction(which), std::string("link.") + direction_name(which));
}

LockstepChannel make_lockstep_channel(const LinkConfig& config, Direction which) {
  return LockstepChannel(make_direction(config, which), config.seed, which, config.sample_time_s);
}

LoopDelay loop_delay(const LinkConfig& config) {
  const double ts = config.sample_time_s;
  const LinkDirection up = make_direction(config, Direction::kUplink);
  const LinkDirection down = make_direction(config, Direction::kDownlink);
  LoopDelay d;
  d.link_nominal_s = up.nominal_delay_s() + down.nominal_delay_s();
  d.link_max_s = up.profile().max_delay_s() + down.profile().max_delay_s();
  d.link_nominal_steps =
      lockstep_delay(up.nominal_delay_s(), ts).steps + lockstep_delay(down.nominal_delay_s(), ts).steps;
  d.link_max_steps = lockstep_delay(up.profile().max_delay_s(), ts).steps +
                     lockstep_delay(down.profile().max_delay_s(), ts).steps;
  d.loop_steps = d.link_nominal_steps + 1;
  d.loop_max_steps = d.link_max_steps + 1;
  return d;
}

}  // namespace amb::link
