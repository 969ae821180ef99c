#pragma once
// Illumination-invariant image of thesis eq. 2.45:
//   F = log(R2) - alpha log(R1) - (1 - alpha) log(R3), with R1, R2, R3 the blue, green, red responses.
// The camera response is taken as linear. Output is float, one channel, caller-owned.
#include "core/image/image_view.h"

namespace dub4 {

struct InvariantConfig {
  double alpha = 0.46;
  // Which interleaved channel holds the shortest (R1), middle (R2) and longest (R3) wavelength.
  int channel_short = 2, channel_mid = 1, channel_long = 0;
  float floor = 0.5f;  // added before log so black pixels stay finite (sensor units)
};

void illumination_invariant(ConstImageU8 rgb, ImageF32 out, const InvariantConfig& cfg);

}  // namespace dub4
