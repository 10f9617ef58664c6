#pragma once
// `amb-design fallback --rig-file R.toml [--from R0.toml] [--max-evaluations 600]`: gains for the rig's
// local fallback controller ([fallback], core/rig/fallback_gains.hpp) at that rig file's sample rate.
//
// A gain set holds the rig only at the rate it was tuned for (the 12 kHz rotor gains at 6 kHz: spectral
// radius 1.004), so a rig file at a new rate needs its own. The search is NLopt's Nelder-Mead over the
// logarithms of kp, kd, the derivative filter, the low-pass and the notch (frequency and quality; ki and
// the polarity stay as they start), minimising the spectral radius of the discrete closed loop of the rig's
// linear plant (the rotor's 92-state full model, the beam's design model) and the fallback through one
// sample of delay (the computation sample: the fallback runs inside amb-rig), plus a penalty on the radius
// at two samples above 1 (a margin of one more sample). Filter frequencies stay below Nyquist. It starts
// from the rig file's own [fallback], or from --from's.
//
// Prints the [fallback] table to paste into the rig file on standard output, with both radii in its
// comment (the starting radii on standard error). Exit status 0
// when the radius at one sample is below 1, 1 when the search ends above it, 2 for bad input.
#include <string>

namespace amb::tools {

struct FallbackDesignOptions {
  std::string rig_file;          ///< --rig-file: the rig, at the rate the gains are for
  std::string start_from;        ///< --from: start from this rig file's [fallback] ("" = the rig file's own)
  int max_evaluations = 600;     ///< --max-evaluations, in [1, 100000]
  double two_sample_weight = 0.1;  ///< weight of max(0, radius at two samples - 1) in the objective
};

int design_fallback(const FallbackDesignOptions& options);

}  // namespace amb::tools
