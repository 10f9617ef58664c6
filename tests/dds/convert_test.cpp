// The one conversion layer (core/dds/convert.hpp): every conversion there and back, field by field, with
// the IDL's flag constants by name, and none of them allocating.
#include "core/dds/convert.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/support/alloc_counter.hpp"

namespace amb::dds {
namespace {

plant::Measurement measurement() {
  plant::Measurement m;
  m.step = 1234;
  m.time_s = 0.1;
  m.sensor_V.size = 4;
  for (std::size_t i = 0; i < 4; ++i) m.sensor_V[i] = 0.25 * static_cast<double>(i + 1);
  m.speed_rad_s = 418.9;
  m.rotor_angle_rad = 1.5;
  m.saturated = true;
  m.contact = false;
  return m;
}

TEST(Convert, MeasurementToSensorSampleToRecord) {
  const plant::Measurement m = measurement();
  amb::msg::SensorSample s;
  RigHeld held;
  held.from_step = 1225;
  held.command_V.size = 4;
  held.command_V[1] = -0.5;
  held.rig_mode = amb::msg::kRigModeFallback;
  to_msg(m, 7, 555, true, held, s);
  EXPECT_EQ(s.last_applied_from_step(), 1225u);
  EXPECT_EQ(s.applied_command_V()[1], -0.5);
  EXPECT_EQ(s.rig_mode(), amb::msg::kRigModeFallback);
  EXPECT_EQ(s.rig_id(), 7u);
  EXPECT_EQ(s.step(), 1234u);
  EXPECT_EQ(s.stamp_ns(), 555);
  EXPECT_EQ(s.channel_count(), 4u);
  EXPECT_EQ(s.status_flags(), amb::msg::kSensorSaturated | amb::msg::kSensorFinal);
  EXPECT_EQ(s.sensor_V()[4], 0.0);  // unused channels are zero on the wire
  monitor::SensorRecord r;
  to_record(s, r);
  EXPECT_EQ(r.step, 1234u);
  EXPECT_EQ(r.channel_count, 4u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(r.sensor_V[i], m.sensor_V[i]);
  EXPECT_EQ(r.speed_rad_s, m.speed_rad_s);
  EXPECT_EQ(r.rotor_angle_rad, m.rotor_angle_rad);
  EXPECT_EQ(r.status_flags, s.status_flags());
  EXPECT_EQ(r.last_applied_from_step, 1225u);
  EXPECT_EQ(r.rig_mode, amb::msg::kRigModeFallback);
  // The controller gets what the coils held.
  control::ControllerInput in;
  to_controller_input(s, 4, 0.0, in);
  ASSERT_EQ(in.applied_command_V.size, 4u);
  EXPECT_EQ(in.applied_command_V[1], -0.5);
  EXPECT_EQ(in.rig_mode, amb::msg::kRigModeFallback);
  plant::Measurement touching = m;
  touching.saturated = false;
  touching.contact = true;
  to_msg(touching, 7, 0, false, RigHeld{}, s);
  to_controller_input(s, 4, 0.0, in);
  EXPECT_EQ(in.applied_command_V.size, 0u) << "nothing applied yet: nothing claimed";
  EXPECT_EQ(s.last_applied_from_step(), kNoCommand);  // none yet
  EXPECT_EQ(s.status_flags(), amb::msg::kSensorTouchdown);
}

TEST(Convert, SensorSampleToControllerInputSubtractsTheReference) {
  amb::msg::SensorSample s;
  to_msg(measurement(), 1, 0, false, RigHeld{}, s);
  control::ControllerInput in;
  to_controller_input(s, 4, 0.125, in);
  EXPECT_EQ(in.step, 1234);
  ASSERT_EQ(in.sensor_V.size, 4u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(in.sensor_V[i], 0.25 * static_cast<double>(i + 1) - 0.125);
  EXPECT_EQ(in.speed_rad_s, 418.9);
  // A controller with more inputs than the sample has channels sees "no value" (NaN) on the rest.
  s.channel_count(2);
  to_controller_input(s, 4, 0.0, in);
  EXPECT_EQ(in.sensor_V[1], 0.5);
  EXPECT_TRUE(std::isnan(in.sensor_V[2]));
  EXPECT_TRUE(std::isnan(in.sensor_V[3]));
}

TEST(Convert, ControllerOutputToCommandToRigCommandAndBack) {
  control::ControllerOutput out;
  out.command_V.size = 4;
  for (std::size_t i = 0; i < 4; ++i) out.command_V[i] = -1.0 + static_cast<double>(i);
  out.saturated = true;
  amb::msg::ActuatorCommand c;
  to_msg(out, 3, 99, 107, 777, c);
  EXPECT_EQ(c.rig_id(), 3u);
  EXPECT_EQ(c.from_step(), 99u);
  EXPECT_EQ(c.apply_step(), 107u);  // from_step plus the design loop delay
  EXPECT_EQ(c.stamp_ns(), 777);
  EXPECT_EQ(c.status_flags(), amb::msg::kCommandSaturated);
  link::RigCommand rc;
  to_rig_command(c, rc);
  EXPECT_EQ(rc.from_step, 99);
  EXPECT_EQ(rc.flags, amb::msg::kCommandSaturated);
  ASSERT_EQ(rc.command_V.size, 4u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(rc.command_V[i], out.command_V[i]);
  // The link's resolved command there and back, "no command yet" included.
  rc.apply_step = 120;
  rc.link_delay_ns = 4242;
  rc.flags = amb::msg::kCommandLinkDropped;
  amb::msg::ActuatorCommand wire;
  to_msg(rc, 3, 10000, wire);
  link::RigCommand back;
  to_rig_command(wire, back);
  EXPECT_EQ(back.apply_step, 120);
  EXPECT_EQ(back.from_step, 99);
  EXPECT_EQ(back.flags, amb::msg::kCommandLinkDropped);
  EXPECT_EQ(back.link_delay_ns, 4242);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(back.command_V[i], rc.command_V[i]);
  rc.from_step = -1;
  to_msg(rc, 3, 0, wire);
  EXPECT_EQ(wire.from_step(), kNoCommand);
  to_rig_command(wire, back);
  EXPECT_EQ(back.from_step, -1);
  monitor::CommandRecord r;
  to_record(wire, r);
  EXPECT_EQ(r.from_step, kNoCommand);
  EXPECT_EQ(r.apply_step, 120u);
  EXPECT_EQ(r.link_delay_ns, 4242);
}

TEST(Convert, TruthToRigTruthToRecord) {
  const plant::Measurement m = measurement();
  plant::Truth t;
  t.time_s = 0.5;
  t.displacement_sensor_m.size = t.displacement_bearing_m.size = t.current_A.size = t.force_N.size = 4;
  for (std::size_t i = 0; i < 4; ++i) {
    t.displacement_sensor_m[i] = 1e-6 * static_cast<double>(i);
    t.displacement_bearing_m[i] = 2e-6 * static_cast<double>(i);
    t.current_A[i] = 0.1 * static_cast<double>(i);
    t.force_N[i] = 10.0 * static_cast<double>(i);
  }
  t.contact = true;
  t.touchdown_events = 3;
  link::RigCommand applied;
  applied.from_step = 1226;
  applied.command_V.size = 4;
  applied.command_V[2] = 0.75;
  amb::msg::RigTruth w;
  applied.apply_step = 1234;
  ChannelVector coils = applied.command_V;
  coils[2] = 0.5;  // a blend: not the shore's command
  to_msg(t, m, applied, coils, amb::msg::kRigModeHandover, 2, 1234, w);
  EXPECT_EQ(w.applied_apply_step(), 1234u);
  EXPECT_EQ(w.applied_command_V()[2], 0.5);
  monitor::TruthRecord r;
  to_record(w, r);
  EXPECT_EQ(r.rig_id, 2u);
  EXPECT_EQ(r.step, 1234u);
  EXPECT_EQ(r.time_s, 0.5);
  EXPECT_EQ(r.channel_count, 4u);
  EXPECT_EQ(r.coil_count, 4u);
  EXPECT_EQ(r.force_count, 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(r.sensor_V[i], m.sensor_V[i]);
    EXPECT_EQ(r.displacement_sensor_m[i], t.displacement_sensor_m[i]);
    EXPECT_EQ(r.displacement_bearing_m[i], t.displacement_bearing_m[i]);
    EXPECT_EQ(r.current_A[i], t.current_A[i]);
    EXPECT_EQ(r.force_N[i], t.force_N[i]);
  }
  EXPECT_EQ(r.applied_command_V[2], 0.5);
  EXPECT_EQ(r.rig_mode, amb::msg::kRigModeHandover);
  EXPECT_EQ(r.applied_from_step, 1226u);
  EXPECT_EQ(r.applied_apply_step, 1234u);
  EXPECT_EQ(r.newest_from_step, kNoCommand);  // lockstep and amb-sim: the realtime rig fills it
  EXPECT_EQ(r.wake_late_ns, 0);
  w.newest_from_step(1230);
  w.wake_late_ns(4200);
  to_record(w, r);
  EXPECT_EQ(r.newest_from_step, 1230u);
  EXPECT_EQ(r.wake_late_ns, 4200);
  EXPECT_EQ(r.contact, 1u);
  EXPECT_EQ(r.touchdown_events, 3u);
  applied.from_step = -1;
  to_msg(t, m, applied, applied.command_V, 0, 2, 0, w);
  EXPECT_EQ(w.applied_from_step(), kNoCommand);
}

TEST(Convert, HopFateToLinkEventToRecord) {
  amb::msg::LinkSampleEvent ev;
  to_msg(5, 1, 77, link::HopFate{false, true, 3, 250000}, ev);
  monitor::LinkSampleRecord r;
  to_record(ev, r);
  EXPECT_EQ(r.rig_id, 5u);
  EXPECT_EQ(r.direction, 1u);
  EXPECT_EQ(r.step, 77u);
  EXPECT_EQ(r.delay_ns, 250000);
  EXPECT_EQ(r.dropped, 1u);
  EXPECT_EQ(r.duplicated, 1u);
}

/// A LoopTiming whose quantiles are 1..8 us times `scale`.
amb::msg::LoopTiming loop_timing(double scale) {
  amb::msg::LoopTiming lt;
  lt.iterations(1000);
  lt.behind_schedule(2);
  lt.wake_p50_s(1e-6 * scale);
  lt.wake_p99_s(2e-6 * scale);
  lt.wake_p999_s(3e-6 * scale);
  lt.wake_max_s(4e-6 * scale);
  lt.cost_p50_s(5e-6 * scale);
  lt.cost_p99_s(6e-6 * scale);
  lt.cost_p999_s(7e-6 * scale);
  lt.cost_max_s(8e-6 * scale);
  return lt;
}

TEST(Convert, StatusMessagesToRecords) {
  amb::msg::RigStatus rs;
  rs.rig_id(1);
  rs.step(10);
  rs.state(amb::msg::kStateRunning);
  rs.late_commands(2);
  rs.missing_commands(3);
  rs.held_commands(4);
  rs.touchdown_events(5);
  rs.max_step_compute_s(6e-6);
  rs.on_time_steps(7);
  rs.rejected_commands(8);
  rs.timing(loop_timing(1.0));
  monitor::RigStatusRecord rr;
  to_record(rs, rr);
  EXPECT_EQ(rr.step, 10u);
  EXPECT_EQ(rr.state, amb::msg::kStateRunning);
  EXPECT_EQ(rr.late_commands, 2u);
  EXPECT_EQ(rr.missing_commands, 3u);
  EXPECT_EQ(rr.held_commands, 4u);
  EXPECT_EQ(rr.touchdown_events, 5u);
  EXPECT_EQ(rr.max_step_compute_s, 6e-6);
  EXPECT_EQ(rr.on_time_steps, 7u);
  EXPECT_EQ(rr.rejected_commands, 8u);
  const auto expect_timing = [](const monitor::LoopTimingRecord& t, double scale) {
    EXPECT_EQ(t.iterations, 1000u);
    EXPECT_EQ(t.behind_schedule, 2u);
    EXPECT_EQ(t.wake_p50_s, 1e-6 * scale);
    EXPECT_EQ(t.wake_p99_s, 2e-6 * scale);
    EXPECT_EQ(t.wake_p999_s, 3e-6 * scale);
    EXPECT_EQ(t.wake_max_s, 4e-6 * scale);
    EXPECT_EQ(t.cost_p50_s, 5e-6 * scale);
    EXPECT_EQ(t.cost_p99_s, 6e-6 * scale);
    EXPECT_EQ(t.cost_p999_s, 7e-6 * scale);
    EXPECT_EQ(t.cost_max_s, 8e-6 * scale);
  };
  expect_timing(rr.timing, 1.0);
  amb::msg::ControllerStatus cs;
  cs.updates(100);
  cs.loop_delay_steps(8);
  cs.median_update_s(1e-6);
  cs.measured_loop_delay_steps(9);
  cs.delay_departures(11);
  cs.timing(loop_timing(1.0));
  monitor::ControllerStatusRecord cr;
  to_record(cs, cr);
  EXPECT_EQ(cr.updates, 100u);
  EXPECT_EQ(cr.loop_delay_steps, 8u);
  EXPECT_EQ(cr.median_update_s, 1e-6);
  EXPECT_EQ(cr.measured_loop_delay_steps, 9);
  EXPECT_EQ(cr.delay_departures, 11u);
  expect_timing(cr.timing, 1.0);
  amb::msg::LinkStats ls;
  ls.direction(1);
  ls.forwarded(9);
  ls.delay_p99_s(1e-3);
  ls.configured_delay_s(2e-3);
  ls.timing(loop_timing(2.0));
  monitor::LinkStatsRecord lr;
  to_record(ls, lr);
  EXPECT_EQ(lr.direction, 1u);
  EXPECT_EQ(lr.forwarded, 9u);
  EXPECT_EQ(lr.delay_p99_s, 1e-3);
  EXPECT_EQ(lr.configured_delay_s, 2e-3);
  expect_timing(lr.timing, 2.0);
}

TEST(Convert, TheControlPathConversionsAllocateNothing) {
  const plant::Measurement m = measurement();
  amb::msg::SensorSample s;
  amb::msg::ActuatorCommand c;
  amb::msg::RigTruth w;
  control::ControllerInput in;
  control::ControllerOutput out;
  out.command_V.size = 4;
  link::RigCommand rc;
  plant::Truth t;
  test::AllocationCounter counter;
  for (int i = 0; i < 100; ++i) {
    to_msg(m, 1, i, false, RigHeld{}, s);
    to_controller_input(s, 4, 0.0, in);
    to_msg(out, 1, s.step(), s.step() + 8, 0, c);
    to_rig_command(c, rc);
    to_msg(rc, 1, 0, c);
    to_msg(t, m, rc, rc.command_V, 0, 1, i, w);
  }
  EXPECT_EQ(counter.count(), 0u);
}

}  // namespace
}  // namespace amb::dds
