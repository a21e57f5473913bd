// The camera split of the pixels that meet a mirror or glass point cloud first
// (RenderPlan::through_split; docs/method.md section 2.5, step 6): their own pilot and the split
// it gives. Private to the planner (render/planner.cpp).
#pragma once

#include <cstdint>
#include <vector>

#include "speclink/render/integrator.h"

namespace speclink {

// The pixels that meet mirror or glass point clouds first (RenderPlan::through_split): every pixel
// probed at four fixed points (1/4 and 3/4 across and down; none where the world has no mirror or
// glass cloud), and of those that meet one, as many as `budget` (counted rays) allows, up to all of
// them, kThroughSamples samples of direct light alone each (at least 2, jittered over the pixel as
// the split's are; fewer pixels, evenly spread, where 2 each would exceed it): the variance of one
// sample within a pixel, its cost, and the share of the pixels that meet mirrors and glass first. A
// rough mirror's glints land in a few pixels at random, clustered, so one tile's few pilot pixels,
// or every fourth pixel, miss most of them.
struct ThroughPilot {
  double var = 0.0, cost = 0.0, share = 0.0;  // per sample; share of the pixels
  int pixels = 0;                             // sampled
  double pilot_cost = 0.0;                    // counted rays, probes included
  std::vector<std::uint8_t> pixels_through;   // per pixel, row-major: meets one (empty: none)
};

ThroughPilot pilot_through(const Integrator& integrator, const Camera& cam,
                           const RenderOptions& options, double budget);

// Their K, within 1 .. kMaxThroughSplit: P of them (p_through), v and c from the pilot, their
// variance may be most of E, which their split then lowers, and with it the rate E / T that more
// samples must meet: the fixed point of K = sqrt(v T(K) / (c E(K))), E(K) = E_o + P v / K,
// T(K) = T / S + P (K - 1) c, given E_o (e_other: E S over the pixels seen directly) and T / S
// (ts). 1 where the pilot saw none or nothing varies.
constexpr int kMaxThroughSplit = 255;
int through_split(const ThroughPilot& pilot, double p_through, double e_other, double ts);

}  // namespace speclink
