#pragma once
// Configuration of the cable emulator (amb-link): one DirectionConfig per direction, read strictly from
// the experiment's [link] table (unknown keys are errors) and written back with every default filled in.
//
// Uplink = rig -> shore (sensor samples), downlink = shore -> rig (commands). Each direction is
// configured on its own. Times are seconds from the start of the run (lockstep: t = k * Ts of the sending
// step; realtime: the epoch given to RealtimeChannel::start()).
//
//   [link]
//   seed = 1                         # integer >= 0; same seed => same replay of every impairment
//
//   [link.realtime]                  # only used by the realtime timing mode
//   time_base = "arrival"            # "arrival": release = arrival - transport_estimate_s + delay
//                                    # "source_stamp": release = source stamp + delay when the stamp is
//                                    #   plausible (same host, shared CLOCK_MONOTONIC), else as "arrival"
//   transport_estimate_s = 0.0       # measured upstream transport latency (>= 0), subtracted from arrival
//   max_source_age_s = 1.0           # a stamp older than this (or in the future) is not trusted
//   capacity = 0                     # messages in flight per direction; 0 = recommended_capacity()
//   carry_max_interval_s = 1.25e-4   # arrivals at most this far apart (median) release what is due
//                                    #   (amb-link: no timed wake per release, a release off by up to half
//                                    #   that interval); 0 = every release is timed
//
//   [link.uplink]                    # [link.downlink] takes the same keys
//   # Propagation: EITHER cable_length_km (+ velocity_factor, default 0.66) OR delay_s, not both.
//   # Neither = no propagation delay (a direct link).
//   cable_length_km = 33.0           # >= 0; delay = length / (velocity_factor * c), c = 299792458 m/s
//   velocity_factor = 0.66           # in (0, 1]; copper 0.59-0.77, fibre about 0.67
//   # delay_s = 1.7e-4               # >= 0, the one-way propagation delay given directly
//   equipment_latency_s = 0.0        # >= 0, repeaters and terminal equipment
//   bit_rate_bps = 0.0               # serialization = frame_bytes * 8 / bit_rate_bps;
//   frame_bytes = 0                  #   both 0 = off; one without the other is an error
//   outages = [{start_s = 1.0, end_s = 1.2}]   # every message sent in [start_s, end_s) is lost
//
//   [link.uplink.profile]            # time-varying delay D(t) added to the nominal delay
//   kind = "constant"                # "constant" | "step" | "ramp" | "sine" | "csv"
//   # step:  time_s, size_s (change of delay, may be < 0), transition_s = 0 (linear over this time)
//   # ramp:  start_s, end_s, size_s   (0 before start_s, size_s after end_s, linear in between)
//   # sine:  amplitude_s, frequency_hz, phase_rad = 0, offset_s = 0
//   #        D = offset_s + amplitude_s * sin(2 pi frequency_hz t + phase_rad)
//   # csv:   file = "profile.csv"  (columns time_s,delay_s; optional header line; '#' starts a comment;
//   #        piecewise linear between rows, held constant before the first and after the last row;
//   #        a relative path is taken from the experiment file's folder)
//
//   [link.uplink.jitter]             # a random delay added to each message
//   distribution = "none"            # "none" | "uniform" | "normal" | "pareto"
//   # uniform: mean_s = 0, width_s  -> mean_s + U(-width_s/2, width_s/2)
//   # normal:  mean_s = 0, std_s    -> N(mean_s, std_s^2)
//   # pareto:  scale_s, shape       -> Pareto(x_m = scale_s, alpha = shape), values >= scale_s
//   correlation = 0.0                # rho in [0, 1): lag-1 correlation of the latent Gaussian AR(1)
//   order = "keep"                   # "keep": never overtakes an earlier message; "reorder": may
//
//   [link.uplink.loss]
//   model = "none"                   # "none" | "bernoulli" | "gilbert_elliott"
//   # bernoulli:       probability
//   # gilbert_elliott: p_good_to_bad, p_bad_to_good (> 0), loss_in_good = 0, loss_in_bad = 1
//
//   [link.uplink.duplicate]
//   probability = 0.0                # in [0, 1]
//   delay_s = 0.0                    # >= 0, the copy is released this long after the original
//
// Ranges (config::limits.hpp): every delay term (delay_s, equipment_latency_s, jitter mean/width/std/scale,
// duplicate.delay_s, a profile's size/amplitude/offset, transport_estimate_s) within kMaxOneWayDelay_s = 1 s,
// every time (outages, profile times, transition_s) in [0, kMaxRunDuration_s], cable_length_km up to
// 40 075 km, bit_rate_bps up to 1e12 with frame_bytes * 8 / bit_rate_bps <= 1 s, frame_bytes up to 65536,
// pareto shape in (0, 100], probabilities in [0, 1], correlation in [0, 1), phase_rad within +-2 pi.
//
// The delay model follows eq. (4.1)-(4.2) of the dissertation: the receiver at time t gets what was
// sent at phi(t) = t - D(t), with D(t) >= 0 and dphi/dt > 0, i.e. dD/dt < 1. D(t) here is the total
// deterministic delay, nominal + profile; a profile that breaks dD/dt < 1 anywhere, or makes D < 0,
// is refused with a ConfigError naming the key and the value.
#include <toml++/toml.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace amb::link {

/// Speed of light in vacuum, m/s.
inline constexpr double kSpeedOfLight_m_s = 299792458.0;

enum class JitterDistribution { kNone, kUniform, kNormal, kPareto };
enum class OrderPolicy { kKeep, kReorder };
enum class LossModel { kNone, kBernoulli, kGilbertElliott };
enum class ProfileKind { kConstant, kStep, kRamp, kSine, kCsv };
enum class PropagationForm { kNone, kCable, kDelay };
enum class TimeBase { kArrival, kSourceStamp };
enum class Direction { kUplink = 0, kDownlink = 1 };

struct JitterConfig {
  JitterDistribution distribution = JitterDistribution::kNone;
  double mean_s = 0.0;   // uniform, normal
  double width_s = 0.0;  // uniform: full width
  double std_s = 0.0;    // normal
  double scale_s = 0.0;  // pareto: x_m > 0
  double shape = 0.0;    // pareto: alpha > 0 (mean finite for alpha > 1, variance for alpha > 2)
  double correlation = 0.0;
  OrderPolicy order = OrderPolicy::kKeep;
};

struct LossConfig {
  LossModel model = LossModel::kNone;
  double probability = 0.0;  // bernoulli
  double p_good_to_bad = 0.0;
  double p_bad_to_good = 1.0;
  double loss_in_good = 0.0;
  double loss_in_bad = 1.0;
};

struct DuplicateConfig {
  double probability = 0.0;
  double delay_s = 0.0;
};

/// One breakpoint of a piecewise-linear profile; `line` is the CSV line it came from (0 if none).
struct ProfilePoint {
  double time_s = 0.0;
  double delay_s = 0.0;
  int line = 0;
};

struct ProfileConfig {
  ProfileKind kind = ProfileKind::kConstant;
  double time_s = 0.0;               // step
  double size_s = 0.0;               // step, ramp
  double transition_s = 0.0;         // step
  double start_s = 0.0;              // ramp
  double end_s = 0.0;                // ramp
  double amplitude_s = 0.0;          // sine
  double frequency_hz = 0.0;         // sine
  double phase_rad = 0.0;            // sine
  double offset_s = 0.0;             // sine
  std::string file;                  // csv: the resolved path
  std::vector<ProfilePoint> points;  // csv: the rows, read at parse time
};

struct OutageWindow {
  double start_s = 0.0;
  double end_s = 0.0;
};

struct DirectionConfig {
  PropagationForm propagation = PropagationForm::kNone;
  double cable_length_km = 0.0;
  double velocity_factor = 0.66;
  double delay_s = 0.0;  // PropagationForm::kDelay
  double equipment_latency_s = 0.0;
  double bit_rate_bps = 0.0;
  std::int64_t frame_bytes = 0;
  ProfileConfig profile;
  JitterConfig jitter;
  LossConfig loss;
  DuplicateConfig duplicate;
  std::vector<OutageWindow> outages;
};

struct RealtimeConfig {
  TimeBase time_base = TimeBase::kArrival;
  double transport_estimate_s = 0.0;
  double max_source_age_s = 1.0;
  std::int64_t capacity = 0;  // 0 = recommended_capacity()
  double carry_max_interval_s = 1.25e-4;
};

struct LinkConfig {
  std::uint64_t seed = 1;
  double sample_time_s = 0.0;  // from the rig, not a [link] key; used for lockstep rounding
  RealtimeConfig realtime;
  DirectionConfig uplink;
  DirectionConfig downlink;

  const DirectionConfig& direction(Direction d) const { return d == Direction::kUplink ? uplink : downlink; }
};

/// Reads the [link] table (nullptr = all defaults: no delay, no impairments). `sample_time_s` > 0 is the
/// rig's sampling time. Relative CSV paths are resolved against `base_dir` (the experiment's folder).
/// Every value is checked (see validate_direction_config) and every profile is built once, so a bad
/// profile fails here. Throws amb::ConfigError naming the key and the value ("link.uplink.loss.probability
/// = 1.5: must be in [0, 1]").
LinkConfig parse_link_config(const toml::table* link_table, double sample_time_s,
                             const std::filesystem::path& base_dir = {});

/// The resolved [link] table, every default filled in; parse_link_config() of it gives `config` back.
/// CSV profiles are written as their resolved file path.
toml::table link_config_to_toml(const LinkConfig& config);

/// Checks every range and combination of one direction; `path` prefixes the keys in messages
/// ("link.uplink"). Throws amb::ConfigError. The profile shape (dD/dt < 1, D >= 0) is checked by
/// DelayProfile, which LinkDirection builds.
void validate_direction_config(const DirectionConfig& config, const std::string& path);

/// Reads a delay profile CSV (columns time_s,delay_s). `key` names the config key in messages. Errors
/// (cannot open, malformed row, non-finite value, no rows) are amb::ConfigError with the line number;
/// the order of the times and the slopes are checked by DelayProfile (also with line numbers).
std::vector<ProfilePoint> read_delay_csv(const std::filesystem::path& file, const std::string& key);

/// Name of a direction as used in config keys: "uplink" / "downlink".
const char* direction_name(Direction d);

}  // namespace amb::link
