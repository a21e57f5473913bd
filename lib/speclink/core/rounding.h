// Doubles to floats rounded outwards: the float side of a conservative test (Embree's float
// bounds and ray intervals, the splat BVH's boxes) never excludes what the double test accepts.
// Under flush-to-zero / denormals-are-zero (the tracing threads' mode, geometry/denormals.h) the
// bracket holds where |x| >= FLT_MIN, the smallest normal float; below it the result is within
// FLT_MIN of x, which the float tests' error margins cover many times over.
// Static: each translation unit compiles its own copy with its own flags (the splat traversal is
// compiled for the build machine, lib/CMakeLists.txt), so no copy is shared between them.
#pragma once

#include <cmath>
#include <limits>

namespace speclink {

// The largest float <= x (x finite or infinite; NaN stays NaN).
static inline float float_down(double x) {
  float f = float(x);
  if (double(f) > x) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
  return f;
}

// The smallest float >= x.
static inline float float_up(double x) {
  float f = float(x);
  if (double(f) < x) f = std::nextafter(f, std::numeric_limits<float>::infinity());
  return f;
}

}  // namespace speclink
