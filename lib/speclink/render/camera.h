// The pinhole camera of a scene (geometry/world.h's Camera) as the renderer uses it: primary
// rays through image positions.
#pragma once

#include "speclink/geometry/hit_record.h"
#include "speclink/geometry/world.h"

namespace speclink {

// The primary ray through image position (px, py) in pixels (0..width, 0..height, y down).
Ray camera_ray(const Camera& camera, double px, double py);

}  // namespace speclink
