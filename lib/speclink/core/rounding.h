// Doubles to floats rounded outwards: the float side of a conservative test (Embree's float
// bounds and ray intervals, the splat BVH's boxes) never excludes what the double test accepts.
#pragma once

#include <cmath>
#include <limits>

namespace speclink {

// The largest float <= x (x finite or infinite; NaN stays NaN).
inline float float_down(double x) {
  float f = float(x);
  if (double(f) > x) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
  return f;
}

// The smallest float >= x.
inline float float_up(double x) {
  float f = float(x);
  if (double(f) < x) f = std::nextafter(f, std::numeric_limits<float>::infinity());
  return f;
}

}  // namespace speclink
