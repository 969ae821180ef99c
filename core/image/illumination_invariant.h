#pragma once
// Illumination-invariant image of thesis eq. 2.45:
//   F = log(R2) - alpha log(R1) - (1 - alpha) log(R3), with R1, R2, R3 the blue, green, red responses.
// The camera response is taken as linear. Output is float, one channel, caller-owned.
#include <cstdint>

#include "core/image/image_view.h"

namespace dub4 {

struct InvariantConfig {
  double alpha = 0.46;
  // Which interleaved channel holds the shortest (R1), middle (R2) and longest (R3) wavelength.
  int channel_short = 2, channel_mid = 1, channel_long = 0;
  float floor = 0.5f;  // added before log so black pixels stay finite (sensor units)
};

void illumination_invariant(ConstImageU8 rgb, ImageF32 out, const InvariantConfig& cfg);

// The same as an 8-bit image, for the detectors and descriptors of the invariant cues:
//   out = clamp(round(128 + gain * F), 0, 255),
// a grey surface (R = G = B) maps to 128 whatever its brightness. The tables hold each channel's
// term for every 8-bit value in fixed point, so a pixel costs three lookups and an add.
struct InvariantTables {
  std::int32_t mid[256], shortw[256], longw[256];  // gain * log terms, x 2^8
};
InvariantTables make_invariant_tables(const InvariantConfig& cfg, float gain);
// False (nothing written) unless rgb has 3 channels and out is one channel of the same size.
bool illumination_invariant_u8(ConstImageU8 rgb, ImageU8 out, const InvariantConfig& cfg, const InvariantTables& t);

}  // namespace dub4
