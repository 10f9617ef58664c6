#pragma once
// [hardware] of an experiment file: what sits behind amb-rig's plant::PlantBackend. Internal to
// load_experiment, which reads it before the loop delay is derived (the UDP exchange counts in it).
//
//   [hardware]
//   kind = "simulated"            # "simulated" (default: the rig file's plant, core/backend/)
//                                 # | "udp_io" (a board over UDP, core/hardware/udp_backend.hpp)
//                                 # | "comedi" (a DAQ card, core/hardware/comedi_backend.hpp)
//   # udp_io
//   board = "127.0.0.1:47100"     # the board's IPv4 address and port
//   local = "0.0.0.0:0"           # amb-rig's end (0: any port)
//   receive_timeout_s = 0.5 Ts    # the longest amb-rig waits for a sensor frame after its command frame
//   connect_timeout_s = 5.0       # configure(): the board's first answer
//   fault_after_bad_frames = 20   # consecutive bad sensor frames that make the backend report a fault
//   land_after_bad_fraction = 0.1 # this fraction of the samples of the last land_window_s without a good
//   land_window_s = 0.1           #   frame: the link is degraded, the rig lands (on its fallback)
//   [hardware.io_sim]             # amb-io-sim, the board emulator (ignored by amb-rig)
//   start = true                  # amb-run starts amb-io-sim beside the four processes
//   listen = board                # where amb-io-sim listens
//   watchdog_s = 0.05             # no command frame this long: the board's outputs go to zero (latched)
//   lost_fraction, late_fraction, duplicated_fraction, corrupted_fraction = 0   # fault injection
//   late_s = 2 Ts, seed = 1, silent_after_s = 0 (0: never; else the board stops answering then)
//   faults_from_s = 0             # the injected faults start here (a link that degrades mid-run)
//   cpus = [], priority = 0       # where amb-io-sim runs; priority 1..98: SCHED_FIFO
//   # comedi
//   device = "/dev/comedi0"
//   analog_input_subdevice, analog_output_subdevice   # subdevice numbers (comedi_test / comedi_board_info)
//   input_range_V = 10.0, output_range_V = 10.0       # bipolar ranges looked up on the card
//   analog_reference = "ground" | "common" | "differential" | "other"
//   calibration = "auto" | "none"   # auto: comedilib's polynomial (soft) calibration where the card has one
//   digital_subdevice, amplifier_enable_channel       # the amplifier-enable digital output
//   rotation = "none" | "encoder" | "once_per_rev"
//   counter_subdevice, counter_channel, counts_per_rev # encoder
//   pulse_subdevice, pulse_channel                     # once-per-revolution pulse (a digital input)
//   [hardware.sensors]  <rig sensor channel> = <AI channel>, one for every sensor channel of the rig
//   [hardware.commands] <rig command channel> = <AO channel>, one for every command channel
#include <toml++/toml.h>

#include <cstdint>
#include <string>
#include <vector>

namespace amb::experiment {

struct Experiment;

/// The longest window of hardware.land_window_s, in samples (the backend sizes its record once).
inline constexpr double kMaxLandWindowSamples = 65536;

struct UdpIoSettings {
  std::string board_host = "127.0.0.1";
  int board_port = 47100;
  std::string local_host = "0.0.0.0";
  int local_port = 0;
  double receive_timeout_s = 0.0;  // resolved: 0.5 Ts by default
  double connect_timeout_s = 5.0;
  int fault_after_bad_frames = 20;
  // A link that still answers but loses many frames: at least this fraction of the samples of the last
  // land_window_s without a good frame sets health().degraded, and the rig lands on its fallback.
  double land_after_bad_fraction = 0.1;
  double land_window_s = 0.1;
};

/// amb-io-sim's own settings: its watchdog and the faults it injects into the sensor frames it sends.
struct IoSimSettings {
  bool start = true;
  std::string listen_host;  // resolved: the board's
  int listen_port = 0;
  double watchdog_s = 0.05;
  double lost_fraction = 0.0;
  double late_fraction = 0.0;
  double late_s = 0.0;  // resolved: 2 Ts by default
  double duplicated_fraction = 0.0;
  double corrupted_fraction = 0.0;
  std::uint64_t seed = 1;
  double silent_after_s = 0.0;  // 0: never
  double faults_from_s = 0.0;   // the injected faults (lost .. corrupted) start here
  std::vector<int> cpus;        // empty: every CPU
  int priority = 0;  // 0: time-shared; 1..98: SCHED_FIFO at this priority (a board answers at once)
};

struct ComediSettings {
  std::string device = "/dev/comedi0";
  int ai_subdevice = -1;
  int ao_subdevice = -1;
  double input_range_V = 10.0;
  double output_range_V = 10.0;
  std::string analog_reference = "ground";
  std::string calibration = "auto";
  std::vector<int> sensor_channels;   // the AI channel of each rig sensor channel, in the rig's order
  std::vector<int> command_channels;  // the AO channel of each rig command channel
  int digital_subdevice = -1;
  int enable_channel = -1;
  std::string rotation = "none";
  int counter_subdevice = -1, counter_channel = 0;
  std::int64_t counts_per_rev = 0;
  int pulse_subdevice = -1, pulse_channel = 0;
};

struct HardwareSettings {
  std::string kind = "simulated";  // "simulated" | "udp_io" | "comedi"
  UdpIoSettings udp;
  IoSimSettings io_sim;
  ComediSettings comedi;
  /// Whole samples the exchange with the hardware adds to the loop delay the controller is designed for:
  /// udp_io ceil(receive_timeout_s / Ts) (the command reaches the board up to that late within its sample),
  /// 0 otherwise.
  int exchange_steps = 0;
  bool simulated() const noexcept { return kind == "simulated"; }
};

/// Reads [hardware] (null: simulated) into e.hardware, after e.rig_info and e.sample_time_s are known.
/// Throws ConfigError naming the key and the value. Returns the resolved table.
toml::table read_hardware(const toml::table* hardware, Experiment& e);

/// "host:port" split and checked (IPv4 dotted quad, port 0..65535); throws ConfigError naming `key`.
void parse_host_port(const std::string& key, const std::string& text, std::string& host, int& port);

}  // namespace amb::experiment
