#pragma once
// What OpenCV's universal intrinsics (opencv2/core/hal/intrin.hpp) compile to in dub4_core: NEON on
// aarch64 (the Cortex-A cores of ECUs), SSE2 (baseline x86-64; SSE4 / AVX2 only when the compiler is
// told the CPU has them) on x86-64. Read from the macros of core's own translation unit, so it says
// how the kernels were built, not how the caller was. tests/simd checks it per architecture;
// docs/ECU.md lists the kernels.
namespace dub4 {

struct SimdTarget {
  const char* name = "none";  // "NEON", "SSE2", "SSE4.1", "AVX2" or "none" (scalar fallback)
  int vector_bytes = 0;       // CV_SIMD_WIDTH of the widest universal-intrinsic type, 0 without SIMD
  bool simd128 = false;       // CV_SIMD128: the 128-bit types (v_uint8x16, v_float32x4, ...)
  bool simd128_f64 = false;   // CV_SIMD128_64F: v_float64x2
  bool neon = false;          // CV_NEON
  bool sse2 = false;          // CV_SSE2
  bool avx2 = false;          // CV_AVX2
};

SimdTarget simd_target();

}  // namespace dub4
