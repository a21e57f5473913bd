// The SplatCloud's private structure through geometry/splat_inspect.h: the neighbour rows and
// sheets, the BVH (every cluster once, inside its boxes), closest_hit and occluded against brute
// force (also at disk rims), the clusters a query tested against the splats covering its hit,
// interleaved queries against single ones, and shading from the tested clusters against the rows.
#include "speclink/geometry/splat_cloud.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "geometry/geometry_test_util.h"
#include "speclink/geometry/scene.h"
#include "speclink/geometry/splat_inspect.h"

namespace speclink {
namespace {

namespace inspect = splat_inspect;
using test::Rng;
using test::sphere_splats;

// The closest valid hit over every splat: the reference the BVH must reproduce exactly.
std::optional<SplatCloud::SplatHit> brute_closest(const SplatCloud& s, const Ray& ray) {
  std::optional<SplatCloud::SplatHit> best;
  double tfar = ray.tfar;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (const std::optional<double> t = s.hit_splat(i, ray, tfar)) {
      tfar = *t;
      best = SplatCloud::SplatHit{*t, std::uint32_t(i)};
    }
  return best;
}

// Walks the BVH from the root: every cluster is reached exactly once, the boxes on its path
// (intersected) hold its disks (the rim, sampled, and the centre), empty slots have empty boxes,
// and nodes are reached once (a tree).
void check_bvh(const SplatCloud& s) {
  const std::vector<inspect::Node> nodes = inspect::bvh(s);
  ASSERT_FALSE(nodes.empty());
  std::vector<int> cluster_seen(inspect::cluster_count(s), 0), node_seen(nodes.size(), 0);
  struct Box {
    glm::dvec3 lo, hi;
  };
  auto contains = [](const Box& b, const glm::dvec3& p) {
    return p.x >= b.lo.x && p.x <= b.hi.x && p.y >= b.lo.y && p.y <= b.hi.y && p.z >= b.lo.z &&
           p.z <= b.hi.z;
  };
  std::vector<std::pair<std::size_t, Box>> stack{
      {0, Box{glm::dvec3(-std::numeric_limits<double>::infinity()),
              glm::dvec3(std::numeric_limits<double>::infinity())}}};
  while (!stack.empty()) {
    const auto [index, parent] = stack.back();
    stack.pop_back();
    ASSERT_LT(index, nodes.size());
    ++node_seen[index];
    const inspect::Node& node = nodes[index];
    for (std::size_t k = 0; k < inspect::kBvhWidth; ++k) {
      const glm::vec3 lo = node.lo[k], hi = node.hi[k];
      const std::int32_t child = node.child[k];
      if (child == inspect::kNoChild) {
        EXPECT_GT(lo.x, hi.x);
        continue;
      }
      const Box box{glm::max(parent.lo, glm::dvec3(lo)), glm::min(parent.hi, glm::dvec3(hi))};
      if (child >= 0) {
        stack.push_back({std::size_t(child), box});
        continue;
      }
      const std::size_t c = std::size_t(~child);
      ASSERT_LT(c, inspect::cluster_count(s));
      ++cluster_seen[c];
      for (std::size_t i = c * inspect::kClusterSize;
           i < c * inspect::kClusterSize + inspect::cluster_size(s, c); ++i) {
        const inspect::Disk disk = inspect::disk(s, i);
        const glm::dvec3 centre = disk.centre - inspect::origin(s), n = disk.normal;
        const double r = disk.radius;
        const glm::dvec3 u = test::tangent_of(n, {1, 0, 0}), v = glm::cross(n, u);
        EXPECT_TRUE(contains(box, centre)) << i;
        for (int a = 0; a < 32; ++a) {
          const double phi = 2.0 * std::numbers::pi * a / 32;
          EXPECT_TRUE(contains(box, centre + r * (std::cos(phi) * u + std::sin(phi) * v))) << i;
        }
      }
    }
  }
  for (int seen : cluster_seen) EXPECT_EQ(seen, 1);
  for (int seen : node_seen) EXPECT_EQ(seen, 1);
}

// Brute force over every pair of splats (|p_i - p_j| < r_i + r_j): the row of each cluster is
// exactly the sorted clusters of the splats overlapping one of its own, and itself; each sheet
// bounds every disk overlapping its splat (thickness >= |d . n_i| + r_j |n_i x n_j|, reach >= |d| +
// r_j, and >= r_i) and exceeds the largest bound only by the rounding allowances of finish().
void check_rows_and_sheets(const SplatCloud& s) {
  const std::size_t n = s.size(), k = inspect::kClusterSize;
  std::vector<std::vector<std::uint32_t>> rows(inspect::cluster_count(s));
  for (std::size_t c = 0; c < rows.size(); ++c) rows[c].push_back(std::uint32_t(c));
  std::vector<double> h(n, 0.0), reach(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const SplatCloud::Splat& a = s.splat(i);
    const glm::dvec3 ni(a.normal);
    reach[i] = a.radius;
    for (std::size_t j = 0; j < n; ++j) {
      const SplatCloud::Splat& b = s.splat(j);
      const glm::dvec3 d = b.centre - a.centre;
      const double sum = double(a.radius) + double(b.radius);
      if (j == i || !(glm::dot(d, d) < sum * sum)) continue;
      rows[i / k].push_back(std::uint32_t(j / k));
      h[i] =
          std::max(h[i], std::abs(glm::dot(d, ni)) +
                             double(b.radius) * glm::length(glm::cross(ni, glm::dvec3(b.normal))));
      reach[i] = std::max(reach[i], glm::length(d) + double(b.radius));
    }
  }
  for (std::size_t c = 0; c < rows.size(); ++c) {
    std::sort(rows[c].begin(), rows[c].end());
    rows[c].erase(std::unique(rows[c].begin(), rows[c].end()), rows[c].end());
    EXPECT_EQ(inspect::neighbours(s, c), rows[c]) << "cluster " << c;
  }
  for (std::size_t i = 0; i < n; ++i) {
    // The floor (1e-6 r) and the float rounding of centres (~2e-7 of the coordinates).
    const glm::dvec3 c = s.splat(i).centre;
    const double slack = 1e-5 * s.splat(i).radius +
                         1e-6 * (1.0 + std::max({std::abs(c.x), std::abs(c.y), std::abs(c.z)}));
    EXPECT_GE(double(s.thickness(i)), h[i]) << i;
    EXPECT_LE(double(s.thickness(i)), h[i] * (1 + 1e-5) + slack) << i;
    EXPECT_GE(double(s.reach(i)), reach[i]) << i;
    EXPECT_LE(double(s.reach(i)), reach[i] * (1 + 1e-5) + slack) << i;
  }
}

TEST(SplatBuild, RowsAndSheetsMatchBruteForce) {
  // Radii from the spacing on a torus of 10:1 density; random radii over 10:1; equal radii (the
  // overlap search's ties); a small cloud of one partial cluster.
  std::vector<glm::dvec3> normals;
  const PointCloud torus =
      sample_surface(Surface::torus(), 6000, 0.0, Density::kNonUniform, 61, &normals);
  {
    SCOPED_TRACE("torus");
    check_rows_and_sheets(SplatCloud::build(torus.positions, normals, {}, {}));
  }
  Rng rng(62);
  std::vector<double> radii(torus.size()), equal(torus.size(), 0.15);
  for (double& r : radii) r = 0.03 * std::pow(10.0, rng.uniform(0.0, 1.0));
  {
    SCOPED_TRACE("random radii");
    check_rows_and_sheets(SplatCloud::build_with_radii(torus.positions, normals, {}, radii));
  }
  {
    SCOPED_TRACE("equal radii");
    check_rows_and_sheets(SplatCloud::build_with_radii(torus.positions, normals, {}, equal));
  }
  {
    SCOPED_TRACE("5 splats");
    const std::span<const glm::dvec3> p(torus.positions.data(), 5), nr(normals.data(), 5);
    check_rows_and_sheets(SplatCloud::build_with_radii(p, nr, {}, std::vector<double>(5, 3.0)));
  }
}

TEST(SplatBvh, EveryClusterOnceInsideItsBoxes) {
  // One cluster, two, two full ones, a root with an inner child, and large trees.
  for (const std::size_t n : {2, 3, 9, 16, 17, 65, 4001, 20000}) {
    SCOPED_TRACE(n);
    check_bvh(sphere_splats(n, 51 + n));
  }
  const std::vector<glm::dvec3> c{{0, 0, 0}}, nrm{{0, 0, 1}};
  check_bvh(SplatCloud::build_with_radii(c, nrm, {}, std::vector<double>{0.5}));
}

// Rays of every kind the traversal's float slab test could get wrong: axis-parallel directions
// (zero components, infinite reciprocals), origins inside boxes and on splats, far origins,
// tnear > 0 and finite tfar; on a sphere, on a flat plane (boxes of zero height, rays in its
// plane) and on a plane 1e6 from the origin.
TEST(SplatBvh, ClosestHitAndOcclusionMatchBruteForce) {
  Rng rng(52);
  std::vector<glm::dvec3> pc, pn;
  for (int ix = 0; ix < 60; ++ix)
    for (int iy = 0; iy < 60; ++iy) {
      pc.push_back({ix * 0.02 + rng.uniform(-0.004, 0.004), iy * 0.02, 0.0});
      pn.push_back({0, 0, 1});
    }
  std::vector<glm::dvec3> far = pc;
  for (glm::dvec3& p : far) p += glm::dvec3(1e6, -2e6, 3e6);
  const SplatCloud sphere = sphere_splats(5000, 53);
  const SplatCloud plane = SplatCloud::build(pc, pn, {});
  const SplatCloud offset = SplatCloud::build(far, pn, {});
  const glm::dvec3 axes[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  int hits = 0, total = 0;
  for (const SplatCloud* s : {&sphere, &plane, &offset}) {
    const glm::dvec3 base = s == &offset ? glm::dvec3(1e6, -2e6, 3e6) : glm::dvec3(0.0);
    const glm::dvec3 mid = s == &sphere ? glm::dvec3(0.0) : base + glm::dvec3(0.6, 0.6, 0.0);
    for (int k = 0; k < 3000; ++k) {
      Ray ray;
      const int kind = k % 6;
      if (kind == 0) {  // from anywhere near towards anywhere near
        ray.origin = mid + rng.box(1.5);
        ray.dir = glm::normalize(mid + rng.box(1.0) - ray.origin);
      } else if (kind == 1) {  // axis-parallel
        ray.origin = mid + rng.box(1.2);
        ray.dir = axes[rng.index(6)];
      } else if (kind == 2) {  // leaving a splat centre
        const std::size_t i = rng.index(std::uint32_t(s->size()));
        ray.origin = s->splat(i).centre;
        ray.dir = rng.unit();
      } else if (kind == 3) {  // from far away, tnear > 0
        ray.origin = mid + 1e3 * rng.unit();
        ray.dir = glm::normalize(mid + rng.box(0.8) - ray.origin);
        ray.tnear = rng.uniform(0.0, 1e3);
      } else if (kind == 4) {  // in the plane z = 0 (grazes the flat cloud), axis-parallel or not
        ray.origin = mid + glm::dvec3(rng.uniform(-1, 1), rng.uniform(-1, 1), 0.0);
        ray.origin.z = base.z;
        ray.dir = k % 12 == 4
                      ? axes[rng.index(4)]
                      : glm::normalize(glm::dvec3(rng.uniform(-1, 1), rng.uniform(-1, 1), 0));
      } else {  // short rays: tfar cuts the hit off half the time; some start behind the origin
        ray.origin = mid + rng.box(1.2);
        ray.dir = glm::normalize(mid + rng.box(0.5) - ray.origin);
        ray.tfar = rng.uniform(0.0, 2.0);
        if (k % 12 == 11) ray.tnear = -rng.uniform(0.0, 1.0);
      }
      const std::optional<SplatCloud::SplatHit> want = brute_closest(*s, ray);
      const std::optional<SplatCloud::SplatHit> got = s->closest_hit(ray, ray.tfar);
      ++total;
      ASSERT_EQ(got.has_value(), want.has_value()) << k;
      ASSERT_EQ(s->occluded(ray), want.has_value()) << k;
      if (!got) continue;
      ++hits;
      EXPECT_EQ(got->t, want->t) << k;
      EXPECT_EQ(s->hit_splat(got->splat, ray), got->t) << k;
    }
  }
  EXPECT_GT(hits, total / 4);  // the rays do meet the clouds
}

// Rays aimed at a disk's rim where it touches its box (within 1e-9 r inside it), from near and from
// 1e3 away (where the float ray origin is off by ~6e-5, far more than the disks' box padding): the
// BVH must not cull the box of a disk the exact test hits. Sparse disks with random normals, so the
// rim point is on that disk alone.
TEST(SplatBvh, RaysAtDiskRimsAreNotCulled) {
  Rng rng(54);
  std::vector<glm::dvec3> c, n;
  std::vector<double> r;
  for (int i = 0; i < 400; ++i) {
    c.push_back(rng.box(1.0) + glm::dvec3(5.0, -3.0, 2.0));
    n.push_back(rng.unit());
    r.push_back(rng.uniform(0.002, 0.01));
  }
  const SplatCloud s = SplatCloud::build_with_radii(c, n, {}, r);
  int hits = 0;
  for (int k = 0; k < 4000; ++k) {
    const std::size_t i = rng.index(std::uint32_t(s.size()));
    const inspect::Disk disk = inspect::disk(s, i);
    const glm::dvec3 centre = disk.centre, nrm = glm::normalize(disk.normal);
    const double radius = disk.radius;
    // The rim's extreme point along a random axis: on a face of the disk's box.
    glm::dvec3 axis(0.0);
    axis[int(rng.index(3))] = rng.uniform() < 0.5 ? -1.0 : 1.0;
    const glm::dvec3 u = test::tangent_of(nrm, axis);
    const glm::dvec3 target = centre + radius * (1.0 - 1e-9) * u;
    glm::dvec3 d;
    do d = rng.unit();
    while (std::abs(glm::dot(d, nrm)) < 0.2);
    const Ray ray{target - (k % 2 ? 1e3 : 1.0) * d, d};
    const std::optional<SplatCloud::SplatHit> want = brute_closest(s, ray);
    const std::optional<SplatCloud::SplatHit> got = s.closest_hit(ray, ray.tfar);
    ASSERT_EQ(got.has_value(), want.has_value()) << k;
    ASSERT_EQ(s.occluded(ray), want.has_value()) << k;
    if (!got) continue;
    ++hits;
    EXPECT_EQ(got->t, want->t) << k;
  }
  EXPECT_GT(hits, 3900);
}

// A cap of the sphere of radius 10 through the origin (centre (0, 0, -10)), over about
// [-0.5, 0.5]^2, sampled on a jittered grid of spacing 0.02, with exact normals and shape
// operators: curved, but dense enough for its sheets to be thin (h ~ 0.02 r).
SplatCloud cap_splats(Rng& rng, const SplatOptions& options = {}) {
  constexpr double kR = 10.0;
  std::vector<glm::dvec3> c, n;
  std::vector<std::array<float, 6>> shapes;
  for (int ix = 0; ix < 50; ++ix)
    for (int iy = 0; iy < 50; ++iy) {
      const double x = (ix - 24.5) * 0.02 + rng.uniform(-0.004, 0.004);
      const double y = (iy - 24.5) * 0.02 + rng.uniform(-0.004, 0.004);
      const glm::dvec3 v = glm::normalize(glm::dvec3(x, y, kR));
      c.push_back(kR * v - glm::dvec3(0, 0, kR));
      n.push_back(v);
      shapes.push_back({float((1 - v.x * v.x) / kR), float(-v.x * v.y / kR), float(-v.x * v.z / kR),
                        float((1 - v.y * v.y) / kR), float(-v.y * v.z / kR),
                        float((1 - v.z * v.z) / kR)});
    }
  return SplatCloud::build(c, n, shapes, options);
}

// The clusters closest_hit reports as tested hold every thin splat whose ball holds the hit
// point (what lets the kDisks shading blend over them): on a dense cap and a noisy plane (thin
// everywhere: every cluster shades from its tested clusters), and on a coarse sphere and two
// overlapping layers half a radius apart (thick: no cluster does, and the few thin splats at the
// layers' edges still count).
TEST(SplatBvh, TestedClustersHoldEveryThinSplatCoveringTheHit) {
  Rng rng(55);
  std::vector<glm::dvec3> pc, pn, lc, ln;
  for (int ix = 0; ix < 50; ++ix)
    for (int iy = 0; iy < 50; ++iy) {
      pc.push_back({ix * 0.02 + rng.uniform(-0.004, 0.004), iy * 0.02, rng.uniform(-1e-4, 1e-4)});
      pn.push_back(glm::normalize(glm::dvec3(rng.uniform(-0.01, 0.01), 0.0, 1.0)));
      for (const double z : {0.0, 0.02}) {  // radius ~ 0.04
        lc.push_back({ix * 0.02 + rng.uniform(-0.004, 0.004), iy * 0.02, z});
        ln.push_back({0, 0, 1});
      }
    }
  const SplatCloud cap = cap_splats(rng);
  const SplatCloud plane = SplatCloud::build(pc, pn, {});
  const SplatCloud sphere = sphere_splats(5000, 56);
  const SplatCloud layers = SplatCloud::build(lc, ln, {});
  for (const SplatCloud* s : {&cap, &plane, &sphere, &layers}) {
    const bool dense = s == &cap || s == &plane;
    SCOPED_TRACE(s == &cap ? "cap" : s == &plane ? "plane" : s == &sphere ? "sphere" : "layers");
    std::size_t thin = 0, flagged = 0;
    for (std::size_t i = 0; i < s->size(); ++i) thin += inspect::thin(*s, i);
    for (std::size_t c = 0; c < inspect::cluster_count(*s); ++c)
      flagged += inspect::shade_tested(*s, c);
    if (dense) {
      EXPECT_EQ(thin, s->size());
      EXPECT_EQ(flagged, inspect::cluster_count(*s));
    } else {
      EXPECT_LT(thin, s->size() / 4);
      EXPECT_EQ(flagged, 0u);
    }
    const glm::dvec3 mid = s == &sphere ? glm::dvec3(0.0)
                           : s == &cap  ? glm::dvec3(0.0, 0.0, -0.01)
                                        : glm::dvec3(0.5, 0.5, 0.0);
    int hits = 0, checked = 0, covering = 0;
    for (int k = 0; k < 2000; ++k) {
      Ray ray;
      ray.origin = mid + (k % 2 ? 3.0 : 1.0) * rng.unit();
      ray.dir = glm::normalize(mid + rng.box(0.6) - ray.origin);
      SplatCloud::Tested tested;
      const std::optional<SplatCloud::SplatHit> h = s->closest_hit(ray, ray.tfar, &tested);
      if (!h) continue;
      ++hits;
      if (!tested.complete) continue;  // grazing rays through the layers
      ++checked;
      const glm::dvec3 x = ray.origin + h->t * ray.dir;
      const std::uint32_t* begin = tested.cluster;
      const std::uint32_t* end = begin + tested.count;
      EXPECT_NE(std::find(begin, end, std::uint32_t(h->splat / inspect::kClusterSize)), end);
      for (std::size_t j = 0; j < s->size(); ++j) {
        const SplatCloud::Splat& sj = s->splat(j);
        if (!inspect::thin(*s, j) || !(glm::length(x - sj.centre) < double(sj.radius))) continue;
        ++covering;
        EXPECT_NE(std::find(begin, end, std::uint32_t(j / inspect::kClusterSize)), end)
            << k << " " << j;
      }
    }
    EXPECT_GT(hits, 500);
    EXPECT_GT(checked, hits * 9 / 10);
    if (dense) {
      EXPECT_GT(covering, 5 * hits);
    }
  }
}

// closest_hits runs many queries with their traversals interleaved: each answer (hit, t, splat
// and the clusters tested, in order) is the single query's, for groups smaller and larger than
// the number in flight, with per-query tfar, on rays that hit, miss, start on a splat or are cut
// short.
TEST(SplatBvh, InterleavedQueriesEqualSingleQueries) {
  Rng rng(57);
  const SplatCloud sphere = sphere_splats(20000, 58);
  const SplatCloud cap = cap_splats(rng);
  std::vector<glm::dvec3> pc, pn;  // a flat grid, where rays in its plane test many clusters
  for (int ix = 0; ix < 150; ++ix)
    for (int iy = 0; iy < 150; ++iy) {
      pc.push_back({(ix - 74.5) * 0.01, (iy - 74.5) * 0.01, 0.0});
      pn.push_back({0, 0, 1});
    }
  const SplatCloud plane = SplatCloud::build(pc, pn, {});
  for (const SplatCloud* s : {&sphere, &cap, &plane}) {
    SCOPED_TRACE(s == &sphere ? "sphere" : s == &cap ? "cap" : "plane");
    std::vector<Ray> rays(3001);
    for (std::size_t k = 0; k < rays.size(); ++k) {
      Ray& ray = rays[k];
      if (s == &plane && k % 5 == 2) {  // in the plane, across the grid
        ray.origin = {-1.0, rng.uniform(-0.7, 0.7), 0.0};
        ray.dir = glm::normalize(glm::dvec3(1.0, rng.uniform(-0.2, 0.2), 0.0));
      } else if (k % 5 == 0) {  // leaving a splat
        ray.origin = s->splat(rng.index(std::uint32_t(s->size()))).centre;
        ray.dir = rng.unit();
      } else {
        ray.origin = (k % 2 ? 3.0 : 1.0) * rng.unit();
        ray.dir = glm::normalize(rng.box(0.8) - ray.origin);
      }
      if (k % 7 == 3) ray.tfar = rng.uniform(0.0, 2.5);
      if (k % 11 == 5) ray.tnear = rng.uniform(0.0, 1.0);
    }
    std::vector<std::optional<SplatCloud::SplatHit>> want(rays.size());
    std::vector<SplatCloud::Tested> want_tested(rays.size());
    int hits = 0, overflows = 0;
    for (std::size_t k = 0; k < rays.size(); ++k) {
      want[k] = s->closest_hit(rays[k], rays[k].tfar, &want_tested[k]);
      hits += want[k].has_value();
      overflows += !want_tested[k].complete;
    }
    EXPECT_GT(hits, 600);  // the cap is a 1 x 1 patch: fewer rays meet it
    EXPECT_LT(hits, 2900);
    if (s == &plane) {
      EXPECT_GT(overflows, 100);  // more than Tested::kSize clusters
    }
    for (const std::size_t group : {1, 3, 16, 17, 100, 3001}) {
      SCOPED_TRACE(group);
      std::vector<SplatCloud::Tested> tested(rays.size());
      for (std::size_t begin = 0; begin < rays.size(); begin += group) {
        const std::size_t end = std::min(rays.size(), begin + group);
        std::vector<SplatCloud::Query> queries(end - begin);
        for (std::size_t k = begin; k < end; ++k) {
          SplatCloud::Query& q = queries[k - begin];
          q.ray = &rays[k];
          // Some queries without Tested, some with a tfar below the ray's (an earlier hit).
          q.tfar = k % 13 == 0 ? std::min(0.5 * rays[k].tfar, 1.5) : rays[k].tfar;
          q.tested = k % 3 == 1 ? nullptr : &tested[k];
          q.hit = SplatCloud::SplatHit{-1.0, 7};  // overwritten
        }
        s->closest_hits(queries);
        for (std::size_t k = begin; k < end; ++k) {
          const SplatCloud::Query& q = queries[k - begin];
          SplatCloud::Tested single;
          const std::optional<SplatCloud::SplatHit> h =
              k % 13 == 0 ? s->closest_hit(rays[k], q.tfar, &single) : want[k];
          if (k % 13 != 0) single = want_tested[k];
          ASSERT_EQ(q.hit.has_value(), h.has_value()) << k;
          if (h) {
            EXPECT_EQ(q.hit->t, h->t) << k;
            EXPECT_EQ(q.hit->splat, h->splat) << k;
          }
          if (!q.tested) continue;
          ASSERT_EQ(q.tested->count, single.count) << k;
          EXPECT_EQ(q.tested->complete, single.complete) << k;
          for (std::uint32_t m = 0; m < single.count; ++m)
            EXPECT_EQ(q.tested->cluster[m], single.cluster[m]) << k << " " << m;
        }
      }
    }
  }
}

// A Scene shades a kDisks hit from the clusters its ray tested: the same record, bit for bit, as
// the neighbour rows give (intersect_brute_force), including the derivative.
TEST(SplatBvh, ShadingFromTestedClustersEqualsTheRows) {
  Rng rng(58);
  SplatOptions options;
  options.surface = SplatOptions::Surface::kDisks;
  const SplatCloud s = cap_splats(rng, options);
  for (std::size_t c = 0; c < inspect::cluster_count(s); ++c)
    ASSERT_TRUE(inspect::shade_tested(s, c)) << c;
  Scene scene;
  scene.add(s, 0);
  scene.commit();
  int hits = 0;
  for (int k = 0; k < 1000; ++k) {
    const glm::dvec3 o = 3.0 * rng.unit();
    const Ray ray{o, glm::normalize(rng.box(0.45) - o)};
    const std::optional<HitRecord> want = s.intersect_brute_force(ray);
    const std::optional<HitRecord> got = scene.intersect(ray);
    ASSERT_EQ(got.has_value(), want.has_value()) << k;
    if (!got) continue;
    ++hits;
    EXPECT_EQ(got->t, want->t) << k;
    EXPECT_EQ(got->ns, want->ns) << k;
    EXPECT_EQ(got->dn_dp, want->dn_dp) << k;
  }
  EXPECT_GT(hits, 300);
}

}  // namespace
}  // namespace speclink
