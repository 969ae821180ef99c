#include "core/common/simd_target.h"

#include <opencv2/core/hal/intrin.hpp>

namespace dub4 {

SimdTarget simd_target() {
  SimdTarget t;
#if CV_SIMD
  t.vector_bytes = CV_SIMD_WIDTH;
#endif
  t.simd128 = CV_SIMD128 != 0;
  t.simd128_f64 = CV_SIMD128_64F != 0;
  t.neon = CV_NEON != 0;
  t.sse2 = CV_SSE2 != 0;
  t.avx2 = CV_AVX2 != 0;
  if (t.neon) t.name = "NEON";
  else if (t.avx2) t.name = "AVX2";
  else if (CV_SSE4_1) t.name = "SSE4.1";
  else if (t.sse2) t.name = "SSE2";
  return t;
}

}  // namespace dub4
