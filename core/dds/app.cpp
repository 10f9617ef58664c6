#include "core/dds/app.hpp"

#include <csignal>
#include <ctime>
#include <thread>

namespace amb::dds {

std::atomic<bool>& stop_requested() {
  static std::atomic<bool> flag{false};
  return flag;
}

namespace {
extern "C" void on_stop_signal(int) { stop_requested().store(true); }
}  // namespace

void install_stop_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

std::int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

std::int64_t realtime_minus_monotonic_ns() noexcept {
  timespec r{}, m{};
  clock_gettime(CLOCK_MONOTONIC, &m);
  clock_gettime(CLOCK_REALTIME, &r);
  return (static_cast<std::int64_t>(r.tv_sec) - m.tv_sec) * 1000000000LL + (r.tv_nsec - m.tv_nsec);
}

ProcessAnnouncer::ProcessAnnouncer(std::string process, std::uint32_t rig_id, Participant& a, Participant* b)
    : process_(std::move(process)), rig_id_(rig_id) {
  wa_ = std::make_unique<Writer<amb::msg::ProcessStatePubSubType>>(a, kProcessStateTopic, "state");
  if (b != nullptr)
    wb_ = std::make_unique<Writer<amb::msg::ProcessStatePubSubType>>(*b, kProcessStateTopic, "state");
}

void ProcessAnnouncer::announce(std::uint32_t state, std::uint64_t step, const std::string& message) {
  amb::msg::ProcessState s;
  s.process(process_);
  s.rig_id(rig_id_);
  s.state(state);
  s.step(step);
  s.message(message.substr(0, 1000));
  wa_->write(s);
  if (wb_) wb_->write(s);
}

ControlListener::ControlListener(Participant& p, std::uint32_t rig_id)
    : reader_(p, kExperimentControlTopic, "state"), rig_id_(rig_id) {}

bool ControlListener::poll() {
  amb::msg::ExperimentControl c;
  while (reader_.take(c)) {
    if (c.rig_id() != rig_id_) continue;
    if (c.command() == amb::msg::kControlStart) started_ = true;
    if (c.command() == amb::msg::kControlStop) stop_requested().store(true);
  }
  return started_;
}

std::string log_batch_profile(Participant& p) {
  eprosima::fastdds::dds::DataWriterQos wq;
  eprosima::fastdds::dds::DataReaderQos rq;
  const bool defined = p.publisher()->get_datawriter_qos_from_profile("log_batch", wq) ==
                           eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK &&
                       p.subscriber()->get_datareader_qos_from_profile("log_batch", rq) ==
                           eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  return defined ? "log_batch" : "log";
}

bool ControlListener::wait_start(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!poll()) {
    if (stop_requested().load() || std::chrono::steady_clock::now() >= deadline) return false;
    reader_.wait(std::chrono::milliseconds(50));
  }
  return true;
}

}  // namespace amb::dds
