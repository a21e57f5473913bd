// The SplatCloud's queries (splat_cloud.h): the exact disk test, the float pre-tests and the
// cloud's own BVH traversal (closest_hit, closest_hits, occluded). Compiled with -march=native
// -ffp-contract=off (SPECLINK_NATIVE, lib/CMakeLists.txt): include no Eigen or PCL header here,
// directly or through a speclink header, and define every inline function here only
// (splat_layout.h).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

#include <glm/geometric.hpp>

#include "speclink/core/rounding.h"
#include "speclink/geometry/splat_cloud.h"
#include "speclink/geometry/splat_inspect.h"
#include "speclink/geometry/splat_layout.h"

#ifdef EIGEN_WORLD_VERSION
#error "compiled with -march=native: Eigen's layouts would not match the precompiled libraries"
#endif

namespace speclink {

using Layout = SplatCloud::Layout;

// --- the exact test and the float pre-tests

inline glm::dvec3 SplatCloud::Layout::disk_centre(std::size_t i) const {
  const HotCluster& c = clusters_[i / kClusterSize];
  const std::size_t k = i % kClusterSize;
  return origin_ + glm::dvec3(glm::vec3(c.cx[k], c.cy[k], c.cz[k]));
}

inline glm::dvec3 SplatCloud::Layout::normal_of(std::size_t i) const {
  const HotCluster& c = clusters_[i / kClusterSize];
  const std::size_t k = i % kClusterSize;
  return {c.nx[k], c.ny[k], c.nz[k]};
}

inline std::optional<double> SplatCloud::Layout::intersect_disk(std::size_t i,
                                                                const Ray& ray) const {
  const glm::dvec3 centre = disk_centre(i), n = normal_of(i);
  const double radius = clusters_[i / kClusterSize].radius[i % kClusterSize];
  const double dn = glm::dot(ray.dir, n);
  if (dn == 0.0) return std::nullopt;
  const double t = glm::dot(centre - ray.origin, n) / dn;
  if (!std::isfinite(t)) return std::nullopt;
  const glm::dvec3 d = ray.origin + t * ray.dir - centre;
  if (glm::dot(d, d) > radius * radius) return std::nullopt;
  return t;
}

// Whether `origin` lies in the sheet of splat i (hits on i from there are ignored).
inline bool SplatCloud::Layout::in_sheet(std::size_t i, const glm::dvec3& origin) const {
  const glm::dvec3 d = origin - disk_centre(i);
  // Farther than any splat's reach (rays from the camera or the light): no need to load the
  // sheet.
  if (glm::dot(d, d) > max_reach_ * max_reach_) return false;
  const Sheet& sh = sheets_[i];
  const double reach = sh.reach;
  return std::abs(glm::dot(d, normal_of(i))) <= double(sh.thickness) &&
         glm::dot(d, d) <= reach * reach;
}

inline std::optional<double> SplatCloud::Layout::hit_splat(std::size_t i, const Ray& ray,
                                                           double tfar) const {
  const std::optional<double> t = intersect_disk(i, ray);
  if (!t || !(*t > ray.tnear && *t < tfar) || in_sheet(i, ray.origin)) return std::nullopt;
  return t;
}

// Conservative: the margins bound the float rounding of the inputs and of every operation
// (a = (c - o) . n, b = d . n, the disk test |a d - b (c - o)| <= r |b| and tnear < a / b < tfar
// without a division). NaN passes.
inline bool SplatCloud::Layout::may_hit(std::size_t i, const FloatRay& r, float tfar) const {
  const HotSplat h = hot(*this, i);
  const glm::vec3 w = h.centre - r.origin;
  float a = glm::dot(w, h.normal), b = glm::dot(r.dir, h.normal);
  if (b < 0.0f) {
    a = -a;
    b = -b;
  }
  constexpr float kU = 1.2e-7f;  // 2 ulp(1)
  // a / b < tfar and a / b > tnear, with tfar = inf or b = 0 never rejecting (either bound may
  // be negative: the error terms take its magnitude).
  const float btf = b * tfar, btn = b * r.tnear;
  if (a - btf > r.margin_a + r.margin_b * std::abs(tfar) + kU * (std::abs(a) + std::abs(btf)))
    return false;
  if (btn - a > r.margin_a + r.margin_b * std::abs(r.tnear) + kU * (std::abs(a) + std::abs(btn)))
    return false;
  const glm::vec3 v = a * r.dir - b * w;
  const float lim = h.radius * (b + r.margin_b) + r.margin_v;
  return !(glm::dot(v, v) > lim * lim * (1.0f + 1e-5f));
}

// may_hit for every splat of cluster c at once: the same float operations, in SIMD.
inline unsigned SplatCloud::Layout::may_hit_cluster(std::size_t c, const FloatRay& r, float tfar,
                                                    float* depth) const {
  using V = float __attribute__((vector_size(4 * kClusterSize)));
  using M = int __attribute__((vector_size(4 * kClusterSize)));
  const HotCluster& h = clusters_[c];
  // By reference: vectors as values would change the ABI with and without AVX (-Wpsabi).
  auto load = [](V& v, const std::array<float, kClusterSize>& a) {
    __builtin_memcpy(&v, a.data(), sizeof(v));
  };
  V nx, ny, nz, wx, wy, wz, rad;
  load(nx, h.nx);
  load(ny, h.ny);
  load(nz, h.nz);
  load(wx, h.cx);
  load(wy, h.cy);
  load(wz, h.cz);
  load(rad, h.radius);
  wx -= r.origin.x;
  wy -= r.origin.y;
  wz -= r.origin.z;
  V a = (wx * nx + wy * ny) + wz * nz;
  V b = (r.dir.x * nx + r.dir.y * ny) + r.dir.z * nz;
  const M neg = b < 0.0f;
  a = neg ? -a : a;
  b = neg ? -b : b;
  const V abs_a = a < 0.0f ? -a : a;
  constexpr float kU = 1.2e-7f;
  const V btf = b * tfar, btn = b * r.tnear;
  const V abs_btf = btf < 0.0f ? -btf : btf, abs_btn = btn < 0.0f ? -btn : btn;
  M ok = ~((a - btf) > (r.margin_a + r.margin_b * std::abs(tfar)) + kU * (abs_a + abs_btf));
  ok &= ~((btn - a) > (r.margin_a + r.margin_b * std::abs(r.tnear)) + kU * (abs_a + abs_btn));
  const V vx = a * r.dir.x - b * wx, vy = a * r.dir.y - b * wy, vz = a * r.dir.z - b * wz;
  const V lim = rad * (b + r.margin_b) + r.margin_v;
  ok &= ~(((vx * vx + vy * vy) + vz * vz) > lim * lim * (1.0f + 1e-5f));
  unsigned mask = 0;
  for (std::size_t k = 0; k < kClusterSize; ++k) mask |= unsigned(ok[k] & 1) << k;
  if (depth) {
    const V t = a / b;
    __builtin_memcpy(depth, &t, sizeof(t));
  }
  return mask & ((1u << cluster_size(*this, c)) - 1u);
}

namespace {

void clear(SplatCloud::Tested& tested) {
  tested.count = 0;
  tested.complete = true;
}

void add(SplatCloud::Tested& tested, std::size_t c) {
  if (tested.count < SplatCloud::Tested::kSize)
    tested.cluster[tested.count++] = std::uint32_t(c);
  else
    tested.complete = false;
}

// Stack-based traversal of a SplatCloud's BVH for one ray (FloatRay, relative to the cloud's
// origin). Each slab test is widened by eps in space: it bounds the float rounding of the ray's
// origin (from double) and of the boxes' and the slab parameters' arithmetic, so that no box is
// culled whose splats the exact double test would accept.
static_assert(offsetof(Layout::BvhNode, lo_x) == 0 &&
                  offsetof(Layout::BvhNode, hi_z) == 5 * Layout::kBvhWidth * sizeof(float) &&
                  offsetof(Layout::BvhNode, child) == 6 * Layout::kBvhWidth * sizeof(float),
              "traverse reads a node's boxes as 6 consecutive arrays of floats");
// One ray's traversal as a resumable state: step() runs one node (pushing the children the ray
// meets, going on to the nearest) or one leaf, so that several rays' traversals can be
// interleaved (SplatCloud::closest_hits) as well as run one after the other (traverse).
class Traversal {
 public:
  Traversal(const Layout::FloatRay& r, float box_extent) : tnear_(r.tnear) {
    const float eps =
        2e-6f *
        (box_extent + std::max({std::abs(r.origin.x), std::abs(r.origin.y), std::abs(r.origin.z)}));
    for (int a = 0; a < 3; ++a) {
      const float d = r.dir[a];
      const bool neg = std::signbit(d);
      // A (near) zero component: a large finite reciprocal, so that no 0 x inf appears.
      const float dd = std::abs(d) < 1e-18f ? (neg ? -1e-18f : 1e-18f) : d;
      inv_[a] = 1.0f / dd;
      near_plane_[a] = 2 * kW * a + (neg ? kW : 0);  // float offset of lo_a (or hi_a) in a node
      far_plane_[a] = 2 * kW * a + (neg ? 0 : kW);
      near_o_[a] = r.origin[a] + (neg ? -eps : eps);
      far_o_[a] = r.origin[a] - (neg ? -eps : eps);
    }
  }
  // Ordered: children nearest first (closest hit). leaf(c) tests cluster c and may lower tfar;
  // it returns true to stop. False once the traversal is over.
  template <bool kOrdered, class Leaf>
  bool step(std::span<const Layout::BvhNode> nodes, const Layout::HotCluster* clusters,
            const float& tfar, Leaf&& leaf) {
    using V = float __attribute__((vector_size(4 * Layout::kBvhWidth)));
    using M = int __attribute__((vector_size(4 * Layout::kBvhWidth)));
    if (ref_ >= 0) {
      const Layout::BvhNode& node = nodes[std::size_t(ref_)];
      const float* f = reinterpret_cast<const float*>(&node);
      // By reference: vectors as values would change the ABI with and without AVX (-Wpsabi).
      auto plane = [f](V& v, int offset) { __builtin_memcpy(&v, f + offset, sizeof(v)); };
      V nx, ny, nz, fx, fy, fz;
      plane(nx, near_plane_[0]);
      plane(ny, near_plane_[1]);
      plane(nz, near_plane_[2]);
      plane(fx, far_plane_[0]);
      plane(fy, far_plane_[1]);
      plane(fz, far_plane_[2]);
      nx = (nx - near_o_[0]) * inv_[0];
      ny = (ny - near_o_[1]) * inv_[1];
      nz = (nz - near_o_[2]) * inv_[2];
      fx = (fx - far_o_[0]) * inv_[0];
      fy = (fy - far_o_[1]) * inv_[1];
      fz = (fz - far_o_[2]) * inv_[2];
      V t0 = nx > ny ? nx : ny;
      t0 = t0 > nz ? t0 : nz;
      t0 = t0 > tnear_ ? t0 : tnear_ + V{};
      V t1 = fx < fy ? fx : fy;
      t1 = t1 < fz ? t1 : fz;
      const float tf = tfar;
      t1 = t1 < tf ? t1 : tf + V{};
      const M hit = t0 <= t1;
      unsigned mask = 0;
      for (int k = 0; k < kW; ++k) mask |= unsigned(hit[k] & 1) << k;
      Entry found[kW];
      int count = 0;
      for (; mask; mask &= mask - 1) {  // the children met, in slot order
        const int k = __builtin_ctz(mask);
        const std::int32_t c = node.child[std::size_t(k)];
        const void* p = c >= 0 ? static_cast<const void*>(&nodes[std::size_t(c)])
                               : static_cast<const void*>(&clusters[std::size_t(~c)]);
        // Every line of the child (four, node or cluster).
        const std::size_t lines =
            (c >= 0 ? sizeof(Layout::BvhNode) : sizeof(Layout::HotCluster)) / 64;
        for (std::size_t line = 0; line < lines; ++line)
          __builtin_prefetch(static_cast<const char*>(p) + 64 * line);
        // Insertion, farthest first.
        int at = count++;
        if constexpr (kOrdered)
          for (; at > 0 && found[at - 1].t < t0[k]; --at) found[at] = found[at - 1];
        found[at] = {c, t0[k]};
      }
      if (count > 0) {
        for (int k = 0; k < count - 1; ++k) stack_[sp_++] = found[k];
        ref_ = found[count - 1].ref;
        return true;
      }
    } else if (leaf(std::size_t(~ref_))) {
      return false;
    }
    for (;;) {  // pop the next entry still in front of tfar
      if (sp_ == 0) return false;
      const Entry e = stack_[--sp_];
      if (e.t <= tfar) {
        ref_ = e.ref;
        return true;
      }
    }
  }

 private:
  static constexpr int kW = int(Layout::kBvhWidth);
  struct Entry {
    std::int32_t ref;
    float t;
  };
  int near_plane_[3], far_plane_[3];
  float inv_[3], near_o_[3], far_o_[3];
  float tnear_;  // rounded down; may be negative (hits behind the origin)
  int sp_ = 0;
  std::int32_t ref_ = 0;  // the root
  // Depth <= 32 (the binary k-d depth for 2^32 splats), at most kW - 1 pushes per level.
  Entry stack_[32 * (kW - 1) + 1];
};

template <bool kOrdered, class Leaf>
void traverse(std::span<const Layout::BvhNode> nodes, const Layout::HotCluster* clusters,
              const Layout::FloatRay& r, float box_extent, const float& tfar, Leaf&& leaf) {
  Traversal t(r, box_extent);
  while (t.step<kOrdered>(nodes, clusters, tfar, leaf)) {
  }
}

}  // namespace

void SplatCloud::Layout::hit_cluster(std::size_t c, const Ray& ray, const FloatRay& fray,
                                     double& tfar, float& tfar_f,
                                     std::optional<SplatHit>& best) const {
  float depth[kClusterSize];
  unsigned mask = may_hit_cluster(c, fray, tfar_f, depth);
  if (!mask) return;
  const std::size_t first = c * kClusterSize;
  // The exact test reads the cluster's floats and the candidates' sheets (one miss); a hit's
  // splat record and row, which its shading reads, are prefetched when it is found.
  {
    // Only rays that start near the cluster test a sheet (in_sheet; its other splats lie
    // within about a reach of the first).
    const glm::dvec3 d = ray.origin - disk_centre(first);
    const double near = 2.0 * max_reach_;
    if (glm::dot(d, d) <= near * near) __builtin_prefetch(&sheets_[first]);
  }
  while (mask) {
    // Nearest estimate first (NaN last; ties in index order): a hit there usually lets the
    // pre-test with the lowered tfar reject the others without their double test.
    unsigned k = unsigned(__builtin_ctz(mask));
    for (unsigned rest = mask & (mask - 1); rest; rest &= rest - 1) {
      const unsigned l = unsigned(__builtin_ctz(rest));
      if (depth[l] < depth[k] || std::isnan(depth[k])) k = l;
    }
    mask &= ~(1u << k);
    const std::size_t j = first + k;
    if (const std::optional<double> t = hit_splat(j, ray, tfar)) {
      best = SplatHit{*t, std::uint32_t(j)};
      // For its shading: the row, unless the clusters tested will do.
      if (!clusters_[c].shade_tested)
        __builtin_prefetch(row_units_.data() + clusters_[c].row_begin);
      __builtin_prefetch(&splats_[j]);
      __builtin_prefetch(&source_[j]);
      tfar = *t;
      tfar_f = float_up(*t);
      if (mask) mask &= may_hit_cluster(c, fray, tfar_f);
    }
  }
}

std::optional<SplatCloud::SplatHit> SplatCloud::Layout::closest_hit(const Ray& ray, double tfar,
                                                                    Tested* tested) const {
  std::optional<SplatHit> best;
  if (tested) clear(*tested);
  if (nodes_.empty() || !(tfar > ray.tnear)) return best;
  const FloatRay fray = float_ray(ray);
  float tfar_f = float_up(tfar);
  traverse<true>(nodes_, clusters_.data(), fray, box_extent_, tfar_f, [&](std::size_t c) {
    if (tested) add(*tested, c);
    hit_cluster(c, ray, fray, tfar, tfar_f, best);
    return false;
  });
  return best;
}

void SplatCloud::Layout::closest_hits(std::span<Query> queries) const {
  // kInFlight traversals at once, a step (a node or a cluster) of each in turn: by the time a
  // ray's turn comes again, the lines its last step prefetched have arrived. A finished slot
  // takes the next query.
  struct Slot {
    Query* query;
    FloatRay fray;
    double tfar;
    float tfar_f;
    std::optional<Traversal> traversal;
  };
  Slot slots[kInFlight];
  int order[kInFlight];  // the slots running, in turn
  std::size_t next = 0;
  auto start = [&](Slot& slot) {
    while (next < queries.size()) {
      Query& q = queries[next++];
      q.hit.reset();
      if (q.tested) clear(*q.tested);
      if (nodes_.empty() || !(q.tfar > q.ray->tnear)) continue;
      slot.query = &q;
      slot.fray = float_ray(*q.ray);
      slot.tfar = q.tfar;
      slot.tfar_f = float_up(q.tfar);
      slot.traversal.emplace(slot.fray, box_extent_);
      return true;
    }
    return false;
  };
  int running = 0;
  for (int k = 0; k < kInFlight && start(slots[k]); ++k) order[running++] = k;
  while (running > 0) {
    for (int k = 0; k < running;) {
      Slot& slot = slots[order[k]];
      Query& q = *slot.query;
      const bool more =
          slot.traversal->step<true>(nodes_, clusters_.data(), slot.tfar_f, [&](std::size_t c) {
            if (q.tested) add(*q.tested, c);
            hit_cluster(c, *q.ray, slot.fray, slot.tfar, slot.tfar_f, q.hit);
            return false;
          });
      if (more || start(slot))
        ++k;
      else
        order[k] = order[--running];
    }
  }
}

bool SplatCloud::Layout::occluded(const Ray& ray) const {
  if (nodes_.empty() || !(ray.tfar > ray.tnear)) return false;
  const FloatRay fray = float_ray(ray);
  const float tfar_f = float_up(ray.tfar);
  bool found = false;
  traverse<false>(nodes_, clusters_.data(), fray, box_extent_, tfar_f, [&](std::size_t c) {
    for (unsigned mask = may_hit_cluster(c, fray, tfar_f); mask; mask &= mask - 1)
      if (hit_splat(c * kClusterSize + std::size_t(__builtin_ctz(mask)), ray, ray.tfar))
        return found = true;
    return false;
  });
  return found;
}

SplatCloud::Layout::FloatRay SplatCloud::Layout::float_ray(const Ray& ray) const {
  FloatRay r;
  const glm::dvec3 o = ray.origin - origin_;
  r.origin = glm::vec3(o);
  r.dir = glm::vec3(ray.dir);
  r.tnear = float_down(ray.tnear);
  // A bounds every coordinate of c - origin, o - origin and c - o; the double test's own
  // rounding (relative to the absolute coordinates) is covered by the last term.
  const double big = std::max({std::abs(origin_.x), std::abs(origin_.y), std::abs(origin_.z)});
  const double a =
      double(extent_) + std::max({std::abs(o.x), std::abs(o.y), std::abs(o.z)}) + 1e-8 * big;
  const double dlen = glm::length(ray.dir);
  // About 16x the worst-case float rounding (u = 2^-24) of each quantity (may_hit).
  r.margin_a = float(2e-6 * a);
  r.margin_b = float(1e-6 * dlen);
  r.margin_v = float(6e-6 * a * dlen);
  return r;
}

// --- the public queries

std::optional<double> SplatCloud::hit_splat(std::size_t i, const Ray& ray) const {
  return layout_->hit_splat(i, ray, ray.tfar);
}

std::optional<double> SplatCloud::hit_splat(std::size_t i, const Ray& ray, double tfar) const {
  return layout_->hit_splat(i, ray, tfar);
}

std::optional<SplatCloud::SplatHit> SplatCloud::closest_hit(const Ray& ray, double tfar,
                                                            Tested* tested) const {
  return layout_->closest_hit(ray, tfar, tested);
}

void SplatCloud::closest_hits(std::span<Query> queries) const { layout_->closest_hits(queries); }

bool SplatCloud::occluded(const Ray& ray) const { return layout_->occluded(ray); }

std::optional<HitRecord> SplatCloud::intersect_brute_force(const Ray& ray) const {
  const Layout& l = *layout_;
  Ray r = ray;
  const std::size_t n = l.splats_.size();
  std::size_t best = n;
  for (std::size_t i = 0; i < n; ++i) {
    if (const std::optional<double> t = l.hit_splat(i, r, r.tfar)) {
      r.tfar = *t;
      best = i;
    }
  }
  if (best == n) return std::nullopt;
  HitRecord hit;
  l.surface_hit(best, ray, r.tfar, hit, nullptr, false);
  return hit;
}

// --- splat_inspect.h: the kernels themselves

splat_inspect::Disk splat_inspect::disk(const SplatCloud& s, std::size_t i) {
  const SplatCloud::Layout& l = s.layout();
  return {l.disk_centre(i), l.normal_of(i),
          double(l.clusters_[i / Layout::kClusterSize].radius[i % Layout::kClusterSize])};
}

bool splat_inspect::may_hit(const SplatCloud& s, std::size_t i, const Ray& ray, float tfar) {
  const SplatCloud::Layout& l = s.layout();
  return l.may_hit(i, l.float_ray(ray), tfar);
}

unsigned splat_inspect::may_hit_cluster(const SplatCloud& s, std::size_t c, const Ray& ray,
                                        float tfar) {
  const SplatCloud::Layout& l = s.layout();
  return l.may_hit_cluster(c, l.float_ray(ray), tfar);
}

}  // namespace speclink
