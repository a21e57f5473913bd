// RAII: flush-to-zero and denormals-are-zero for the calling thread while the object lives
// (Embree asks every tracing thread for both; it warns and runs slower otherwise). Restores
// the previous MXCSR on destruction. Scene::commit / intersect / occluded use it themselves;
// a tracing loop may hold one around the whole loop to save the two MXCSR writes per ray.
#pragma once

#if defined(__SSE__) || defined(__x86_64__) || defined(_M_X64)
#include <pmmintrin.h>
#include <xmmintrin.h>
#define SPECLINK_HAS_MXCSR 1
#endif

namespace speclink {

class DenormalsZeroScope {
 public:
  DenormalsZeroScope() {
#ifdef SPECLINK_HAS_MXCSR
    saved_ = _mm_getcsr();
    constexpr unsigned kBits = _MM_FLUSH_ZERO_ON | _MM_DENORMALS_ZERO_ON;
    if ((saved_ & kBits) != kBits) {
      _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
      _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
      changed_ = true;
    }
#endif
  }
  ~DenormalsZeroScope() {
#ifdef SPECLINK_HAS_MXCSR
    if (changed_) _mm_setcsr(saved_);
#endif
  }
  DenormalsZeroScope(const DenormalsZeroScope&) = delete;
  DenormalsZeroScope& operator=(const DenormalsZeroScope&) = delete;

 private:
  unsigned saved_ = 0;
  bool changed_ = false;
};

}  // namespace speclink
