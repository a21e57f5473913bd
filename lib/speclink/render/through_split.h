// The camera split of the pixels that meet a rough mirror or glass (a point cloud or a
// normal-mapped surface) or a light first
// (RenderPlan::through_split; docs/method.md section 2.5, step 6): their own pilot and the split
// it gives. Private to the planner (render/planner.cpp).
#pragma once

#include <cstdint>
#include <vector>

#include "speclink/render/integrator.h"

namespace speclink {

// The pixels that meet rough mirrors or glass or lights first (RenderPlan::through): every pixel
// probed at four fixed points (1/4 and 3/4 across and down; none where the world has no rough
// mirror or glass and no sphere or quad light); those where one meets such a surface or a light
// first, those a light's outline crosses (a light that covers a sliver of a pixel meets none of
// its probes), and the pixels beside them all (a silhouette covers parts of pixels whose probes
// miss it); and of those, as many as `budget`
// (counted rays) allows, up to all of them, kThroughSamples samples of direct light alone each (at
// least 2, jittered over the pixel as the split's are; fewer pixels, evenly spread, where 2 each
// would exceed it): the variance of one sample within each pixel sampled and its cost. A rough
// mirror's glints land in a few pixels at random, clustered, so one tile's few pilot pixels, or
// every fourth pixel, miss most of them. Where a sphere or quad light covers part of a pixel, its
// variance is at least that of the emission seen over an 8 x 8 grid of the pixel's points (the
// lights alone). With a budget too short for the probes (under 4.8 rays per pixel), the pixels a
// light's outline crosses and those beside them alone, none sampled: their variance the grid's,
// their cost the budget's guess (4 rays a sample), pilot_cost 0.
struct ThroughPilot {
  int width = 0, height = 0;
  std::vector<std::uint8_t> pixels_through;  // per pixel, row-major: one of them (empty: none)
  std::size_t count = 0;                     // of them
  std::vector<std::uint32_t> sampled;        // the pixels sampled (row-major indices)
  std::vector<double> var, cost;             // theirs, per sample (cost in counted rays)
  double pilot_cost = 0.0;                   // counted rays, probes included
};

ThroughPilot pilot_through(const Integrator& integrator, const Camera& cam,
                           const RenderOptions& options, double budget);

// Their splits, per pixel (row-major; 0 where a pixel meets none, and empty where every one's
// would be 1). Each pixel's variance v and cost c per sample are its pilot's, averaged over the
// sampled pixels of the (2 kThroughWindow + 1)^2 pixels around it and shrunk towards the mean of
// all of them by kThroughPrior pixels' weight (a pixel the pilot missed, or saw no glint in,
// still takes the mean's share). Their variance may be most of E, which their split then lowers,
// and with it the rate E / T that more samples must meet: each pixel's K = lambda sqrt(v / c),
// within 1 .. kMaxThroughSplit, at the fixed point lambda = sqrt(T / E) of
// E = E_o + sum v / K and T = T / S + sum (K - 1) c over them, given E_o (e_other: E S over the
// pixels seen directly) and T / S (ts); where no bound binds, d (E T) / dK = 0 at every pixel.
constexpr int kMaxThroughSplit = 255;
constexpr int kThroughWindow = 2;
constexpr double kThroughPrior = 2.0;
struct ThroughSplit {
  std::vector<std::uint8_t> k;  // per pixel
  double mean = 1.0;            // over the pixels that meet one
  int max = 1;
};
ThroughSplit through_split(const ThroughPilot& pilot, double e_other, double ts);

}  // namespace speclink
