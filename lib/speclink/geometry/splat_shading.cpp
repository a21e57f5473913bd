// The SplatCloud's shading (splat_cloud.h): the blend of the normal fields over the splats whose
// ball holds a point, with its derivative, and the smooth surface's Newton steps. Compiled with
// -march=native -ffp-contract=off (SPECLINK_NATIVE, lib/CMakeLists.txt): include no Eigen or
// PCL header here, directly or through a speclink header, and define every inline function here
// only (splat_layout.h).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <iterator>
#include <limits>
#include <optional>
#include <span>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat3x3.hpp>

#include "speclink/geometry/hit_record.h"
#include "speclink/geometry/splat_cloud.h"
#include "speclink/geometry/splat_inspect.h"
#include "speclink/geometry/splat_layout.h"

#ifdef EIGEN_WORLD_VERSION
#error "compiled with -march=native: Eigen's layouts would not match the precompiled libraries"
#endif

namespace speclink {
namespace {

using Layout = SplatCloud::Layout;

glm::dmat3 shape_matrix(const std::array<float, 6>& s) {
  // glm is column-major; the matrix is symmetric so the layout does not matter.
  return glm::dmat3(s[0], s[1], s[2], s[1], s[3], s[4], s[2], s[4], s[5]);
}

// Cluster c's neighbour row (Layout::HotCluster): a range of std::uint32_t decoded from 16-bit
// offsets from the row's first index, or pairs of 16-bit halves (kWide).
class NeighbourRow {
 public:
  class iterator {
   public:
    using value_type = std::uint32_t;
    using difference_type = std::ptrdiff_t;
    iterator() = default;
    iterator(const std::uint16_t* p, std::uint32_t base) : p_(p), base_(base) {}
    std::uint32_t operator*() const {
      return base_ == Layout::kWide ? std::uint32_t(p_[0]) | std::uint32_t(p_[1]) << 16
                                    : base_ + p_[0];
    }
    iterator& operator++() {
      p_ += base_ == Layout::kWide ? 2 : 1;
      return *this;
    }
    iterator operator++(int) {
      iterator t = *this;
      ++*this;
      return t;
    }
    bool operator==(const iterator& o) const { return p_ == o.p_; }

   private:
    const std::uint16_t* p_ = nullptr;
    std::uint32_t base_ = 0;
  };
  NeighbourRow(const std::uint16_t* p, std::size_t units, std::uint32_t base)
      : p_(p), units_(units), base_(base) {}
  iterator begin() const { return {p_, base_}; }
  iterator end() const { return {p_ + units_, base_}; }
  std::size_t size() const { return base_ == Layout::kWide ? units_ / 2 : units_; }

 private:
  const std::uint16_t* p_;
  std::size_t units_;
  std::uint32_t base_;
};

NeighbourRow neighbours(const Layout& l, std::size_t c) {
  const Layout::HotCluster& h = l.clusters_[c];
  return {l.row_units_.data() + h.row_begin, h.row_units, h.row_base};
}

}  // namespace

inline unsigned SplatCloud::Layout::covers_cluster(std::size_t c, const glm::vec3& x,
                                                   float margin) const {
  using V = float __attribute__((vector_size(4 * kClusterSize)));
  using M = int __attribute__((vector_size(4 * kClusterSize)));
  const HotCluster& h = clusters_[c];
  V dx, dy, dz, lim;
  __builtin_memcpy(&dx, h.cx.data(), sizeof(V));
  __builtin_memcpy(&dy, h.cy.data(), sizeof(V));
  __builtin_memcpy(&dz, h.cz.data(), sizeof(V));
  __builtin_memcpy(&lim, h.radius.data(), sizeof(V));
  dx = x.x - dx;
  dy = x.y - dy;
  dz = x.z - dz;
  lim += margin;
  const M in = ((dx * dx + dy * dy) + dz * dz) <= lim * lim * (1.0f + 1e-5f);
  unsigned mask = 0;
  for (std::size_t k = 0; k < kClusterSize; ++k) mask |= unsigned(in[k] & 1) << k;
  return mask & ((1u << cluster_size(*this, c)) - 1u);
}

// Blend's sums, lane k of each vector over the splats added at positions k mod 4; finish()
// adds the lanes as (0 + 1) + (2 + 3). A splat adds nothing where q <= 0 (x outside its ball)
// or q is NaN, as if skipped. The vectors are built from the four splats' records in registers
// (a vector load of four separate scalar stores would wait for them to retire). Without
// `normals`, the sums of f only: the same operations for those, bit for bit.
struct SplatCloud::Layout::BlendSum {
  using D = double __attribute__((vector_size(32)));
  glm::dvec3 x;
  D w{}, wd{}, gw[3]{}, gwd[3]{}, bn[3]{}, jac[3][3]{};
  const Splat* staged[4] = {};
  int count = 0;
  bool normals = true;
  Splat inert;  // outside its ball at x: pads the last step

  BlendSum(const glm::dvec3& at, bool with_normals) : x(at), normals(with_normals) {
    inert.centre = at + glm::dvec3(2.0, 0.0, 0.0);
    inert.normal = glm::vec3(0.0f);
    inert.radius = 1.0f;
  }
  void add(const Splat& s) {
    staged[count] = &s;
    if (++count == 4) step();
  }
  void step() {
    const Splat &s0 = *staged[0], &s1 = *staged[1], &s2 = *staged[2], &s3 = *staged[3];
    auto lanes = [&](auto get) { return D{get(s0), get(s1), get(s2), get(s3)}; };
    const D ex = x.x - lanes([](const Splat& s) { return s.centre.x; });
    const D ey = x.y - lanes([](const Splat& s) { return s.centre.y; });
    const D ez = x.z - lanes([](const Splat& s) { return s.centre.z; });
    const D rr = lanes([](const Splat& s) { return double(s.radius) * double(s.radius); });
    const D nx = lanes([](const Splat& s) { return double(s.normal.x); });
    const D ny = lanes([](const Splat& s) { return double(s.normal.y); });
    const D nz = lanes([](const Splat& s) { return double(s.normal.z); });
    D sh[6];
    for (std::size_t m = 0; m < 6; ++m)
      sh[m] = D{s0.shape[m], s1.shape[m], s2.shape[m], s3.shape[m]};
    const D &sxx = sh[0], &sxy = sh[1], &sxz = sh[2], &syy = sh[3], &syz = sh[4], &szz = sh[5];
    const D q = 1.0 - ((ex * ex + ey * ey) + ez * ez) / rr;
    const auto valid = q > 0.0;
    const D zero{};
    const D ww = valid ? q * q : zero;
    const D c = valid ? (-4.0 * q) / rr : zero;
    const D g[3] = {c * ex, c * ey, c * ez};
    const D se[3] = {(sxx * ex + sxy * ey) + sxz * ez, (sxy * ex + syy * ey) + syz * ez,
                     (sxz * ex + syz * ey) + szz * ez};
    const D f[3] = {nx + se[0], ny + se[1], nz + se[2]};
    const D dist = ((nx * ex + ny * ey) + nz * ez) + 0.5 * ((ex * se[0] + ey * se[1]) + ez * se[2]);
    const D S[3][3] = {{sxx, sxy, sxz}, {sxy, syy, syz}, {sxz, syz, szz}};
    w += ww;
    wd += valid ? ww * dist : zero;
    for (int a = 0; a < 3; ++a) {
      gw[a] += g[a];
      gwd[a] += valid ? ww * f[a] + dist * g[a] : zero;
    }
    if (normals)
      for (int a = 0; a < 3; ++a) {
        bn[a] += valid ? ww * f[a] : zero;
        for (int r = 0; r < 3; ++r)  // column a, row r: f_r g_a + w S_ar (glm::outerProduct)
          jac[a][r] += valid ? f[r] * g[a] + ww * S[a][r] : zero;
      }
    count = 0;
  }
  void finish(Blend& b) {
    if (count > 0) {
      for (int k = count; k < 4; ++k) staged[k] = &inert;
      step();
    }
    auto sum = [](const D& v) { return (v[0] + v[1]) + (v[2] + v[3]); };
    b.w = sum(w);
    b.wd = sum(wd);
    for (int a = 0; a < 3; ++a) {
      b.grad_w[a] = sum(gw[a]);
      b.grad_wd[a] = sum(gwd[a]);
      b.big_n[a] = sum(bn[a]);
      for (int r = 0; r < 3; ++r) b.jac[a][r] = sum(jac[a][r]);
    }
  }
};

void SplatCloud::Layout::blend(std::size_t i, const glm::dvec3& x, Blend& b, BlendCache* cache,
                               const Tested* tested, bool normals) const {
  BlendSum sum(x, normals);
  // The candidates of an earlier call near x (Newton iterates): every splat whose ball reaches
  // within `slack` of x0, so every one whose ball holds x.
  if (cache && cache->anchor == i) {
    const glm::dvec3 dx = x - cache->x0;
    if (glm::dot(dx, dx) <= cache->slack * cache->slack) {
      for (std::uint32_t k = 0; k < cache->count; ++k) sum.add(splats_[cache->index[k]]);
      sum.finish(b);
      return;
    }
  }
  // Float pre-filter, a cluster at a time: skips only splats whose ball certainly misses x
  // (those add nothing), so the blend equals testing every splat of the row in double. First
  // every cluster's mask, prefetching the records of the splats that pass (independent misses),
  // then the sums. With a cache, the filter is widened by its slack and what passes is kept.
  const glm::dvec3 xo = x - origin_;
  const glm::vec3 xf(xo);
  float margin =
      float(4e-6 * (double(extent_) + std::max({std::abs(xo.x), std::abs(xo.y), std::abs(xo.z)})));
  if (tested && tested->complete && !cache && clusters_[i / kClusterSize].shade_tested) {
    // The clusters the ray's traversal tested (in cache): every splat that passes, in ascending
    // order, as the row would give them.
    std::uint32_t pass[Tested::kSize * kClusterSize];
    std::size_t count = 0;
    for (std::uint32_t k = 0; k < tested->count; ++k) {
      const std::uint32_t c = tested->cluster[k];
      for (unsigned m = covers_cluster(c, xf, margin); m; m &= m - 1) {
        const std::uint32_t j = c * std::uint32_t(kClusterSize) + unsigned(__builtin_ctz(m));
        __builtin_prefetch(&splats_[j]);
        std::size_t at = count++;
        for (; at > 0 && pass[at - 1] > j; --at) pass[at] = pass[at - 1];
        pass[at] = j;
      }
    }
    for (std::size_t k = 0; k < count; ++k) sum.add(splats_[pass[k]]);
    sum.finish(b);
    return;
  }
  const NeighbourRow row = neighbours(*this, i / kClusterSize);
  // Independent cache misses first (the rows of random hits are rarely cached): each row
  // cluster's first two lines, its centres and radii.
  for (std::uint32_t c : row) {
    __builtin_prefetch(&clusters_[c]);
    __builtin_prefetch(reinterpret_cast<const char*>(&clusters_[c]) + 64);
  }
  if (cache) {
    cache->anchor = kNone;
    cache->x0 = x;
    cache->slack = 0.0625 * double(splats_[i].radius);
    cache->count = 0;
    margin += float(cache->slack);
  }
  constexpr std::size_t kBatch = 64;
  std::uint32_t pass[kBatch];
  std::size_t count = 0;
  bool fits = true;
  auto flush = [&] {
    for (std::size_t k = 0; k < count; ++k) {
      sum.add(splats_[pass[k]]);
      if (cache && fits) {
        if (cache->count < BlendCache::kSize)
          cache->index[cache->count++] = pass[k];
        else
          fits = false;
      }
    }
    count = 0;
  };
  for (std::uint32_t c : row) {
    for (unsigned m = covers_cluster(c, xf, margin); m; m &= m - 1) {
      const std::uint32_t j = c * std::uint32_t(kClusterSize) + unsigned(__builtin_ctz(m));
      __builtin_prefetch(&splats_[j]);
      pass[count++] = j;
    }
    if (count > kBatch - kClusterSize) flush();
  }
  flush();
  sum.finish(b);
  if (cache && fits) cache->anchor = i;
}

void SplatCloud::Layout::shade_blend(std::size_t i, const glm::dvec3& x, const Blend& b,
                                     const glm::dvec3* ng, HitRecord& hit) const {
  const Splat& si = splats_[i];
  hit.prim_id = source_[i];
  hit.p = x;
  hit.ng = ng ? *ng : glm::normalize(glm::dvec3(si.normal));
  glm::dvec3 big_n = b.big_n;
  glm::dmat3 jac = b.jac;
  double len = glm::length(big_n);
  if (!(len > 1e-200)) {  // x on the rim of an isolated splat: its own field
    const glm::dmat3 shape = shape_matrix(si.shape);
    big_n = glm::dvec3(si.normal) + shape * (x - si.centre);
    jac = shape;
    len = glm::length(big_n);
  }
  hit.ns = big_n / len;
  hit.dn_dp = tangent_shape_operator(jac, len, hit.ns, hit.ng);
}

void SplatCloud::Layout::surface_hit(std::size_t i, const Ray& ray, double t, HitRecord& hit,
                                     const Tested* tested, bool disks) const {
  Blend b;
  const glm::dvec3 x_disk = ray.origin + t * ray.dir;
  if (disks || surface_ == SplatOptions::Surface::kDisks) {
    blend(i, x_disk, b, nullptr, tested);
    hit.t = t;
    shade_blend(i, x_disk, b, nullptr, hit);
    return;
  }
  const double r = double(splats_[i].radius);
  const double dir_len = glm::length(ray.dir);
  // Converged when f is at the rounding level of the coordinates or 1e-13 of the splat size.
  const double f_tol = std::max(
      1e-13 * r, 8e-16 * std::max({std::abs(x_disk.x), std::abs(x_disk.y), std::abs(x_disk.z)}));
  // Start from the ray's crossing of splat i's own osculating quadric (its neighbours' nearly
  // agree, so f is already small there): d_i(o + t d) = a t^2 + b t + c, the root nearest the
  // disk hit by Newton from it (one blend evaluation fewer than starting on the disk).
  double tk = t;
  {
    const Splat& s = splats_[i];
    const glm::dmat3 shape = shape_matrix(s.shape);
    const glm::dvec3 n(s.normal), e0 = x_disk - s.centre;
    const glm::dvec3 se0 = shape * e0, sd = shape * ray.dir;
    const double qa = 0.5 * glm::dot(ray.dir, sd);
    const double qb = glm::dot(n, ray.dir) + glm::dot(ray.dir, se0);
    double u = 0.0;  // t - t_disk; d_i(u) = qa u^2 + qb u + qc
    const double qc = glm::dot(n, e0) + 0.5 * glm::dot(e0, se0);
    for (int it = 0; it < 4; ++it) {
      const double slope = 2.0 * qa * u + qb;
      if (!(std::abs(slope) > 0.0)) break;
      u -= (qa * u * u + qb * u + qc) / slope;
    }
    if (std::isfinite(u) && std::abs(u) * dir_len <= 0.5 * r) tk = t + u;
  }
  glm::dvec3 x = ray.origin + tk * ray.dir;
  bool ok = false;
  glm::dvec3 grad(0.0);
  // blend(a, x) is exact while x is in splat a's ball; when an iterate leaves it (oblique rays
  // on misregistered scans meet the blended sheet radii away from the disk), move on to a
  // splat whose ball holds x.
  std::size_t a = i;
  BlendCache cache;
  // Newton's method, safeguarded: where f wiggles along an oblique ray (the blend of layers a
  // fraction of r apart), a Newton step can shoot off or stall. Until a sign change brackets
  // the root, steps longer than r / 2 become r / 2 towards where the disk's orientation puts
  // the surface; once bracketed, steps that leave the bracket bisect it.
  const double max_step = 0.5 * r / dir_len;
  double sigma = 0.0;  // march direction in t, from the first f
  double t_prev = 0.0, f_prev = 0.0;
  bool have_prev = false, bracketed = false;
  double t_pos = 0.0, t_neg = 0.0;  // bracket: f(t_pos) > 0 > f(t_neg)
  bool normals = false;             // b holds the normals' sums
  for (int it = 0; it < kSmoothIterations; ++it) {
    if (!in_ball(a, x)) {
      const std::size_t found = find_ball(a, x);
      if (found == kNone) {
        // Off the sheet (no ball holds x): back half way to the last iterate.
        if (!have_prev) break;
        tk = 0.5 * (tk + t_prev);
        x = ray.origin + tk * ray.dir;
        continue;
      }
      a = found;
    }
    // The normals' sums only where this iterate is likely the root (the last f was small: Newton
    // squares the error), else f's alone; the root's normals are summed below if they are not.
    normals = have_prev && std::abs(f_prev) <= kNearRoot * r;
    blend(a, x, b, &cache, nullptr, normals);
    if (!(b.w > 0.0)) break;
    const double f = b.wd / b.w;
    grad = (b.grad_wd - f * b.grad_w) / b.w;
    if (std::abs(f) <= f_tol) {
      ok = true;
      break;
    }
    if (!std::isfinite(f)) break;
    if (bracketed) {
      (f > 0.0 ? t_pos : t_neg) = tk;
    } else if (have_prev && (f > 0.0) != (f_prev > 0.0)) {
      bracketed = true;
      t_pos = f > 0.0 ? tk : t_prev;
      t_neg = f > 0.0 ? t_prev : tk;
    }
    if (sigma == 0.0) {
      const double dn = glm::dot(ray.dir, glm::dvec3(splats_[i].normal));
      sigma = (f > 0.0) != (dn > 0.0) ? 1.0 : -1.0;  // f falls along the ray where d . n < 0
    }
    t_prev = tk;
    f_prev = f;
    have_prev = true;
    const double slope = glm::dot(grad, ray.dir);
    const bool steep = std::abs(slope) > 1e-3 * glm::length(grad) * dir_len;
    double next = steep ? tk - f / slope : std::numeric_limits<double>::quiet_NaN();
    if (bracketed) {
      if (!(next > std::min(t_pos, t_neg) && next < std::max(t_pos, t_neg)))
        next = 0.5 * (t_pos + t_neg);
    } else if (!(std::abs(next - tk) <= max_step)) {
      next = tk + sigma * max_step;
    }
    tk = next;
    x = ray.origin + tk * ray.dir;
    if (!(glm::length(x - x_disk) <= kSmoothReach * r)) break;
  }
  const double glen = glm::length(grad);
  if (!ok || !(glen > 0.0) || !(tk > ray.tnear && tk < ray.tfar)) {
    blend(i, x_disk, b, nullptr, tested);
    hit.t = t;
    shade_blend(i, x_disk, b, nullptr, hit);
    return;
  }
  const glm::dvec3 ng = grad / glen;
  hit.t = tk;
  if (!normals) blend(a, x, b, &cache);  // the normals' sums at the root (candidates cached)
  shade_blend(a, x, b, &ng, hit);
}

bool SplatCloud::Layout::in_ball(std::size_t a, const glm::dvec3& x) const {
  const Splat& s = splats_[a];
  const glm::dvec3 e = x - s.centre;
  return glm::dot(e, e) <= double(s.radius) * double(s.radius);
}

std::size_t SplatCloud::Layout::find_ball(std::size_t a, const glm::dvec3& x) const {
  // Greedy walk over the neighbour rows towards the splat with the smallest |x - p_j| / r_j
  // (float ranking, double check of the winner); a handful of steps at most in practice.
  const glm::vec3 xf(x - origin_);
  auto ratio = [&](std::size_t j) {
    const HotSplat h = hot(*this, j);
    const glm::vec3 d = xf - h.centre;
    return glm::dot(d, d) / (h.radius * h.radius);
  };
  float best = ratio(a);
  for (int step = 0; step < 8; ++step) {
    std::size_t next = a;
    for (std::uint32_t c : neighbours(*this, a / kClusterSize))
      for (std::size_t j = c * kClusterSize; j < c * kClusterSize + cluster_size(*this, c); ++j) {
        const float q = ratio(j);
        if (q < best) {
          best = q;
          next = j;
        }
      }
    if (next == a) return kNone;
    a = next;
    if (in_ball(a, x)) return a;
  }
  return kNone;
}

std::optional<double> SplatCloud::Layout::implicit(
    const glm::dvec3& x, std::span<const std::uint32_t> candidates) const {
  double w_sum = 0.0, wd = 0.0;
  for (std::uint32_t j : candidates) {
    const Splat& s = splats_[j];
    const glm::dvec3 e = x - s.centre;
    const double q = 1.0 - glm::dot(e, e) / (double(s.radius) * double(s.radius));
    if (!(q > 0.0)) continue;
    const glm::dvec3 n(s.normal);
    w_sum += q * q;
    wd += q * q * (glm::dot(n, e) + 0.5 * glm::dot(e, shape_matrix(s.shape) * e));
  }
  if (!(w_sum > 0.0)) return std::nullopt;
  return wd / w_sum;
}

// --- the public queries

void SplatCloud::shade(std::size_t i, const glm::dvec3& x, HitRecord& hit) const {
  Layout::Blend b;
  layout_->blend(i, x, b);
  layout_->shade_blend(i, x, b, nullptr, hit);
}

void SplatCloud::surface_hit(std::size_t i, const Ray& ray, double t, HitRecord& hit,
                             const Tested* tested, bool disks) const {
  layout_->surface_hit(i, ray, t, hit, tested, disks);
}

std::optional<double> SplatCloud::implicit(const glm::dvec3& x,
                                           std::span<const std::uint32_t> candidates) const {
  return layout_->implicit(x, candidates);
}

std::optional<double> SplatCloud::implicit_brute_force(const glm::dvec3& x) const {
  std::vector<std::uint32_t> all(size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = std::uint32_t(i);
  return layout_->implicit(x, all);
}

// --- splat_inspect.h: the rows as shading decodes them

std::vector<std::uint32_t> splat_inspect::neighbours(const SplatCloud& s, std::size_t c) {
  const NeighbourRow row = speclink::neighbours(s.layout(), c);
  return {row.begin(), row.end()};
}

std::size_t splat_inspect::row_lines(const SplatCloud& s, std::size_t c) {
  const Layout& l = s.layout();
  const Layout::HotCluster& h = l.clusters_[c];
  const auto a = reinterpret_cast<std::uintptr_t>(l.row_units_.data() + h.row_begin);
  const std::size_t bytes = sizeof(std::uint16_t) * std::max<std::size_t>(h.row_units, 1);
  return (a + bytes - 1) / 64 - a / 64 + 1;
}

}  // namespace speclink
