// Hole filling for scans of closed objects: new oriented points where the scans saw nothing (the
// Stanford bunny's bottom, occluded pockets), so that a splat cloud built from the cloud plus
// these points is closed, as a glass object needs to be.
//
// The closed surface is PCL's Poisson reconstruction (Kazhdan, Bolitho & Hoppe 2006) of the
// oriented cloud: the level set of an indicator function fitted to the normals, closed by
// construction, smooth where there are no samples. Its triangles are sampled at the cloud's
// spacing (a 3D grid of that pitch keeps one sample per cell), and only the samples farther
// than `gap` spacings from every cloud point are kept: the new points cover the holes and
// nothing else. Normals are the mesh's, interpolated and oriented like the cloud's; shape
// operators are fitted to them (cloud/shape_from_normals.h).
//
// Opt in only: Poisson closes every surface, so a single view (a Kinect frame) or an open
// scene would gain a made-up back side.
#pragma once

#include <cstddef>

#include <glm/vec3.hpp>

#include "speclink/cloud/normals.h"
#include "speclink/cloud/point_cloud.h"

namespace speclink {

struct HoleFillOptions {
  // Poisson octree depth: the implicit function lives on at most 2^depth cells per side of 1.6
  // times the cloud's bounding cube. 0 = automatic: cells of at most 3 spacings, depth clamped
  // to [5, 10]. A depth given is capped at automatic + 2 (cells under a spacing add nothing but
  // time). Merged bunny scans: depth 8, 5 s, 0 leaks in 10^6 rays from inside.
  int depth = 0;
  double gap = 2.0;  // kept samples are more than gap * spacing from every cloud point
  int k = 16;        // neighbourhood of the new points' shape-operator fit
  // Poisson's threads; 0 = all cores. PCL's Poisson splits its work by thread count and its
  // surface changes with it (the merged bunny: 5,138 points filled on 1 thread, 5,142 on 2), so
  // the default is one: the same points, and the same renders, on any machine (about 1 s more
  // on the bunny).
  int threads = 1;
};

struct HoleFill {
  std::vector<glm::dvec3> positions;  // the new points
  SurfaceEstimates estimates;         // their oriented normals and shape operators
  double spacing = 0.0;               // the cloud's sample spacing used (see hole_fill.cpp)
  int depth = 0;                      // Poisson depth used
  std::size_t mesh_vertices = 0, mesh_triangles = 0;  // the Poisson surface
  double seconds = 0.0;
  std::size_t size() const { return positions.size(); }
};

// New points filling the holes of `cloud`, whose normals (`estimates`) must be oriented
// consistently (outward, or towards the sensors). Points without a normal are ignored. Throws
// std::invalid_argument if the sizes disagree, fewer than 16 points have a normal, depth is not
// 0 or in [1, 12], gap <= 0 or k < 3.
HoleFill fill_holes(const PointCloud& cloud, const SurfaceEstimates& estimates,
                    const HoleFillOptions& options = {});

// Appends b's points to a (every per-point array; a method kJet estimate with curvature stays
// one). Throws std::invalid_argument if a and b differ in method or in having curvature.
void append(SurfaceEstimates& a, const SurfaceEstimates& b);

// Appends the fill's points to the cloud they were made for, and their estimates to its: the
// positions; the normals if the cloud has some; 0 in every channel; and, if the cloud lists
// scans, a scan "fill_holes" (no sensor) that holds them. Throws std::invalid_argument if
// estimates do not match the cloud, or as append above.
void append(PointCloud& cloud, SurfaceEstimates& estimates, const HoleFill& fill);

}  // namespace speclink
