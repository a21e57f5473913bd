#include "speclink/render/integrator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <numbers>
#include <stdexcept>

#include <glm/geometric.hpp>

#include "speclink/core/finite.h"
#include "speclink/core/parallel.h"
#include "speclink/geometry/denormals.h"

namespace speclink {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// The connections' sphere-light points: this share on the disk facing x, the rest on the whole
// sphere (chains that arrive from behind).
constexpr double kDiskShare = 0.9;
// A chain focuses when |det J_perp| is below its length squared (free space) by this factor.
constexpr double kFocusGain = 10.0;
constexpr double kPi = std::numbers::pi;

// A direction about n with density cos(theta) / pi, from u uniform in [0, 1)^2: the unit disk
// by Shirley and Chiu's concentric map (area-preserving, and it keeps strata of the square
// compact, unlike the polar map), lifted to the hemisphere.
glm::dvec3 cosine_direction(const glm::dvec3& n, const glm::dvec2& u) {
  const double a = 2.0 * u.x - 1.0, b = 2.0 * u.y - 1.0;
  double r = 0.0, phi = 0.0;
  if (a * a > b * b) {
    r = a;
    phi = 0.25 * kPi * (b / a);
  } else if (b != 0.0) {
    r = b;
    phi = 0.5 * kPi - 0.25 * kPi * (a / b);
  }
  glm::dvec3 b1, b2;
  orthonormal_basis(n, b1, b2);
  return glm::normalize(r * std::cos(phi) * b1 + r * std::sin(phi) * b2 +
                        std::sqrt(std::max(0.0, 1.0 - r * r)) * n);
}

glm::dvec2 uniform2(Rng& rng) {
  const double u1 = rng.uniform();
  return {u1, rng.uniform()};
}

glm::dvec3 cosine_direction(const glm::dvec3& n, Rng& rng) {
  return cosine_direction(n, uniform2(rng));
}

// A direction uniform on the unit sphere, from u uniform in [0, 1)^2.
glm::dvec3 uniform_sphere(const glm::dvec2& u) {
  const double z = 1.0 - 2.0 * u.x, phi = 2.0 * kPi * u.y;
  const double rxy = std::sqrt(std::max(0.0, 1.0 - z * z));
  return {rxy * std::cos(phi), rxy * std::sin(phi), z};
}

glm::dvec3 reflect(const glm::dvec3& v, const glm::dvec3& n) {
  return v - 2.0 * glm::dot(v, n) * n;
}

// The nearer root t > tnear of |o + t d - c| = r (d unit), or nullopt.
std::optional<double> sphere_root(const glm::dvec3& o, const glm::dvec3& d, const glm::dvec3& c,
                                  double r, double tnear) {
  const glm::dvec3 oc = o - c;
  const double b = glm::dot(oc, d);
  const double q = glm::dot(oc, oc) - r * r;
  const double disc = b * b - q;
  if (disc < 0.0) return std::nullopt;
  const double s = std::sqrt(disc);
  // The larger-magnitude root without cancellation, the other from t0 t1 = q.
  const double big = b > 0.0 ? -b - s : -b + s;
  double t0 = big, t1 = big != 0.0 ? q / big : big;
  if (t0 > t1) std::swap(t0, t1);
  if (t0 > tnear) return t0;
  if (t1 > tnear) return t1;
  return std::nullopt;
}

}  // namespace

std::string_view to_string(ConnectEstimator estimator) {
  return estimator == ConnectEstimator::kBiased ? "biased" : "unbiased";
}

std::string_view to_string(CausticMethod method) {
  switch (method) {
    case CausticMethod::kConnect:
      return "connect";
    case CausticMethod::kPathTrace:
      return "path-trace";
    case CausticMethod::kMis:
      return "mis";
    case CausticMethod::kNone:
      return "none";
  }
  return "unknown";
}

void RenderStats::add(const RenderStats& o) {
  camera_samples += o.camera_samples;
  diffuse_vertices += o.diffuse_vertices;
  caustic_searches += o.caustic_searches;
  caustic_solves += o.caustic_solves;
  caustic_paths += o.caustic_paths;
  caustic_skipped += o.caustic_skipped;
  caustic_capped += o.caustic_capped;
  caustic_traced += o.caustic_traced;
  caustic_focus += o.caustic_focus;
  caustic_photon_seeds += o.caustic_photon_seeds;
  caustic_missed += o.caustic_missed;
}

double fresnel_dielectric(double cos_i, double eta) {
  cos_i = std::clamp(cos_i, 0.0, 1.0);
  const double k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
  if (k <= 0.0) return 1.0;
  const double cos_t = std::sqrt(k);
  const double rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
  const double rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
  return 0.5 * (rs * rs + rp * rp);
}

Integrator::Integrator(const World& world, const RenderOptions& options)
    : world_(&world), options_(options), tracer_(world), scale_(world.scale()) {
  if (options.samples < 1) throw std::invalid_argument("render: samples must be >= 1");
  if (options.max_depth < 0 || options.diffuse_bounces < 0)
    throw std::invalid_argument("render: depths must be >= 0");
  if (options.max_events < 1) throw std::invalid_argument("render: max_events must be >= 1");
  if (options.max_trials < 1) throw std::invalid_argument("render: max_trials must be >= 1");
  if (options.mis_paths < 1 || options.mis_paths > 1024)
    throw std::invalid_argument("render: mis_paths must be in 1..1024");
  if (options.connect_seeds < 0 || options.warm_random_seeds < 0 || options.fresnel_seeds < 0)
    throw std::invalid_argument(
        "render: connect_seeds, warm_random_seeds and fresnel_seeds must be >= 0");
  if (options.focus_seeds < 0 || options.photon_seeds < 0 || options.photon_seeds > 1024)
    throw std::invalid_argument("render: focus_seeds must be >= 0, photon_seeds in 0..1024");
  if (!(options.photon_skip >= 0.0))
    throw std::invalid_argument("render: photon_skip must be >= 0 (infinity: off)");
  if (options.guide_photons < 0 || options.guide_resolution < 1 ||
      options.guide_resolution > 1'000'000)
    throw std::invalid_argument("render: guide_photons must be >= 0, guide_resolution 1..1e6");
  options_.solve.trace.max_events = options.max_events;
  casters_ = default_casters(world, options_.solve.trace);
  for (const Light& l : world.lights())
    area_lights_ = area_lights_ || l.kind != Light::Kind::kPoint;
  build_kinds();
}

std::uint64_t Integrator::cell_key(const glm::dvec3& x) const {
  constexpr double kMax = double((1 << 21) - 1);
  std::uint64_t key = 0;
  for (int a = 0; a < 3; ++a) {
    const double c = std::floor((x[a] - guide_origin_[a]) / guide_cell_);
    key = (key << 21) | std::uint64_t(std::clamp(std::isfinite(c) ? c : 0.0, 0.0, kMax));
  }
  return key;
}

void Integrator::build_kinds() {
  const std::vector<Light>& lights = world_->lights();
  fresnel_ = options_.glass_reflection && any_dielectric(*world_, casters_);
  kinds_.assign(lights.size(), {});
  const bool connect =
      options_.caustics == CausticMethod::kConnect || options_.caustics == CausticMethod::kMis;
  if (!connect || casters_.empty()) return;
  if (options_.guide_photons > 0) {
    build_guide();
  } else {
    // Every event count, and with Fresnel reflection every subset of its first kMaxFresnel
    // events that reflects.
    for (auto& kinds : kinds_)
      for (int k = 1; k <= options_.max_events; ++k) {
        const std::uint32_t masks = fresnel_ ? 1u << std::min(k, kMaxFresnel) : 1u;
        for (std::uint32_t mask = 0; mask < masks; ++mask)
          kinds.push_back({k, mask, {}, {}, {}, 0});
      }
  }
  std::size_t total = 0;
  for (auto& kinds : kinds_)
    for (ChainKind& k : kinds) k.slot = total++;
  chain_kinds_ = total;
}

void Integrator::build_guide() {
  const std::vector<Light>& lights = world_->lights();
  guided_ = true;
  guide_cell_ = scale_ / options_.guide_resolution;
  // One cell of margin below the bounds, so that dilation never wraps.
  guide_origin_ = world_->bounds().min - glm::dvec3(2.0 * guide_cell_);
  constexpr std::size_t kBlock = 4096;
  const std::size_t n = std::size_t(options_.guide_photons);
  // A photon's chain ((events << 32) | Fresnel mask), the cell where it landed and its last
  // specular vertex.
  struct Landing {
    std::uint64_t chain, cell;
    glm::dvec3 vertex;
  };
  const auto key_less = [](const Landing& a, const Landing& b) {
    return a.chain != b.chain ? a.chain < b.chain : a.cell < b.cell;
  };
  for (std::size_t li = 0; li < lights.size(); ++li) {
    const Light& l = lights[li];
    std::vector<std::vector<Landing>> blocks((n + kBlock - 1) / kBlock);
    parallel_for(n, kBlock, [&](std::size_t begin, std::size_t end) {
      DenormalsZeroScope denormals;
      Rng rng(Rng::mix(options_.seed ^ 0x9e3779b97f4a7c15ULL, li * 1'000'003 + begin / kBlock));
      std::vector<Landing>& keys = blocks[begin / kBlock];
      for (std::size_t i = begin; i < end; ++i) {
        glm::dvec3 p = l.position, nl(0.0);
        if (l.kind == Light::Kind::kSphere) {
          nl = uniform_sphere(uniform2(rng));
          p += l.radius * nl;
        } else if (l.kind == Light::Kind::kQuad) {
          p += rng.uniform() * l.e1 + rng.uniform() * l.e2;
          nl = glm::cross(l.e1, l.e2);
        }
        const std::optional<glm::dvec3> d = sample_seed(*world_, p, casters_, rng);
        if (!d || (l.kind != Light::Kind::kPoint && glm::dot(*d, nl) <= 0.0)) continue;
        // The photon splits at glass (within the first kMaxFresnel events, with fresnel_):
        // the guide needs where each kind of chain lands, not how much light it carries, so
        // both branches are followed instead of one chosen by F.
        struct Branch {
          Ray ray;
          int events;
          std::uint32_t reflected;  // photon events that were Fresnel reflections
          glm::dvec3 last{0.0};     // the last specular vertex
        };
        std::vector<Branch> stack{{Ray{p, *d, tracer_.tnear(p), kInf}, 0, 0u}};
        while (!stack.empty()) {
          Branch br = stack.back();
          stack.pop_back();
          for (;; ++br.events) {
            const std::optional<HitRecord> hit = world_->scene().intersect(br.ray);
            if (!hit) break;
            const Material& m = world_->material_of(*hit);
            if (!m.specular()) {
              if (br.events < 1) break;
              // The connection runs from the diffuse point back to the light: its event j is
              // the photon's event (events - 1 - j).
              std::uint32_t mask = 0;
              for (int j = 0; j < br.events && j < 32; ++j)
                if ((br.reflected >> j) & 1u) mask |= 1u << (br.events - 1 - j);
              keys.push_back({std::uint64_t(br.events) << 32 | mask, cell_key(hit->p), br.last});
              break;
            }
            if (br.events >= options_.max_events) break;
            br.last = hit->p;
            if (fresnel_ && m.kind == Material::Kind::kDielectric && br.events < kMaxFresnel) {
              Branch mirrored = br;
              glm::dvec3 w(1.0);
              bool fresnel = false;
              if (scatter_specular(*hit, m, mirrored.ray, w, rng, false, &fresnel, true) &&
                  fresnel) {
                mirrored.reflected |= 1u << br.events;
                ++mirrored.events;
                stack.push_back(mirrored);
              }
            }
            glm::dvec3 weight(1.0);
            if (!scatter_specular(*hit, m, br.ray, weight, rng, false)) break;
          }
        }
      }
    });
    std::vector<Landing> landed;
    for (const auto& b : blocks) landed.insert(landed.end(), b.begin(), b.end());
    guide_landed_ += landed.size();
    // Stable: a cell's photons stay in block order, so the seeds kept do not depend on threads.
    std::stable_sort(landed.begin(), landed.end(), key_less);
    // Per chain, the landing cells dilated by one cell in every direction (27 neighbours).
    constexpr std::uint64_t kMask = (1u << 21) - 1;
    for (std::size_t a = 0; a < landed.size();) {
      std::size_t b = a;
      while (b < landed.size() && landed[b].chain == landed[a].chain) ++b;
      ChainKind kind{int(landed[a].chain >> 32), std::uint32_t(landed[a].chain), {}, {}, {}, 0};
      std::size_t distinct = 0;
      for (std::size_t q = a; q < b; ++q)
        distinct += q == a || landed[q - 1].cell != landed[q].cell;
      kind.cells.reserve(distinct * 27);
      std::size_t in_cell = 0;
      for (std::size_t q = a; q < b; ++q) {
        const std::uint64_t k = landed[q].cell;
        in_cell = q > a && landed[q - 1].cell == k ? in_cell + 1 : 0;
        if (in_cell < std::size_t(options_.photon_seeds)) {
          kind.photon_cells.push_back(k);
          kind.photon_vertices.push_back(landed[q].vertex);
        }
        if (in_cell > 0) continue;  // the cell's neighbours are marked
        const std::uint64_t x = k >> 42, y = (k >> 21) & kMask, z = k & kMask;
        for (std::uint64_t dx = x - 1; dx <= x + 1; ++dx)
          for (std::uint64_t dy = y - 1; dy <= y + 1; ++dy)
            for (std::uint64_t dz = z - 1; dz <= z + 1; ++dz)
              kind.cells.push_back((dx << 42) | (dy << 21) | dz);
      }
      std::sort(kind.cells.begin(), kind.cells.end());
      kind.cells.erase(std::unique(kind.cells.begin(), kind.cells.end()), kind.cells.end());
      kinds_[li].push_back(std::move(kind));
      a = b;
    }
  }
}

std::size_t Integrator::guide_cells() const {
  std::size_t n = 0;
  for (const auto& kinds : kinds_)
    for (const ChainKind& k : kinds) n += k.cells.size();
  return n;
}

bool Integrator::kind_allows(const ChainKind& kind, const glm::dvec3& x) const {
  return !guided_ || std::binary_search(kind.cells.begin(), kind.cells.end(), cell_key(x));
}

bool Integrator::visible(const glm::dvec3& from, const glm::dvec3& to) const {
  const glm::dvec3 d = to - from;
  const double dist = glm::length(d);
  if (!(dist > 0.0)) return true;
  const Ray ray{from, d / dist, tracer_.tnear(from), dist * (1.0 - 1e-9)};
  return !world_->scene().occluded(ray);
}

std::optional<Integrator::LightHit> Integrator::hit_light(const Ray& ray, double tmax) const {
  std::optional<LightHit> best;
  const std::vector<Light>& lights = world_->lights();
  for (std::size_t li = 0; li < lights.size(); ++li) {
    const Light& l = lights[li];
    if (l.kind == Light::Kind::kSphere) {
      const std::optional<double> t =
          sphere_root(ray.origin, ray.dir, l.position, l.radius, ray.tnear);
      if (t && *t < tmax && (!best || *t < best->t)) best = LightHit{*t, l.emission, li};
    } else if (l.kind == Light::Kind::kQuad) {
      const glm::dvec3 n = glm::cross(l.e1, l.e2);
      const double dn = glm::dot(ray.dir, n);
      if (dn == 0.0) continue;
      const double t = glm::dot(l.position - ray.origin, n) / dn;
      if (!(t > ray.tnear && t < tmax) || (best && t >= best->t)) continue;
      // Coordinates of the hit in (e1, e2).
      const glm::dvec3 p = ray.origin + t * ray.dir - l.position;
      const double n2 = glm::dot(n, n);
      const double a = glm::dot(glm::cross(p, l.e2), n) / n2;
      const double b = glm::dot(glm::cross(l.e1, p), n) / n2;
      if (a < 0.0 || a > 1.0 || b < 0.0 || b > 1.0) continue;
      // Emits on the cross(e1, e2) side; its back is black (and still blocks the path).
      best = LightHit{t, dn < 0.0 ? l.emission : glm::dvec3(0.0), li};
    }
  }
  return best;
}

glm::dvec3 Integrator::direct_irradiance(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                                         const PixelSample* ps) const {
  glm::dvec3 e(0.0);
  const std::vector<Light>& lights = world_->lights();
  for (std::size_t li = 0; li < lights.size(); ++li) {
    const Light& l = lights[li];
    if (l.kind == Light::Kind::kPoint) {
      const glm::dvec3 d = l.position - x;
      const double d2 = glm::dot(d, d);
      const double cos_x = glm::dot(d, n) / std::sqrt(d2);
      if (cos_x > 0.0 && visible(x, l.position)) e += l.emission * (cos_x / d2);
      continue;
    }
    const glm::dvec2 u = ps ? ps->point(direct_dimension(li)) : uniform2(rng);
    switch (l.kind) {
      case Light::Kind::kPoint:  // above
        break;
      case Light::Kind::kSphere: {
        // Uniform in the cone the sphere subtends: pdf 1 / (2 pi (1 - cos_max)).
        const glm::dvec3 to_c = l.position - x;
        const double dist = glm::length(to_c);
        if (!(dist > l.radius)) break;
        const double sin_max = l.radius / dist;
        const double cos_max = std::sqrt(std::max(0.0, 1.0 - sin_max * sin_max));
        const double cos_t = 1.0 - u.x * (1.0 - cos_max);
        const double sin_t = std::sqrt(std::max(0.0, 1.0 - cos_t * cos_t));
        const double phi = 2.0 * kPi * u.y;
        const glm::dvec3 w = to_c / dist;
        glm::dvec3 b1, b2;
        orthonormal_basis(w, b1, b2);
        const glm::dvec3 dir =
            glm::normalize(cos_t * w + sin_t * (std::cos(phi) * b1 + std::sin(phi) * b2));
        const double cos_x = glm::dot(dir, n);
        if (!(cos_x > 0.0)) break;
        const std::optional<double> t = sphere_root(x, dir, l.position, l.radius, 0.0);
        const double t_hit = t ? *t : dist;  // grazing the cone's edge
        if (!visible(x, x + t_hit * dir)) break;
        e += l.emission * (cos_x * 2.0 * kPi * (1.0 - cos_max));
        break;
      }
      case Light::Kind::kQuad: {
        const glm::dvec3 y = l.position + u.x * l.e1 + u.y * l.e2;
        const glm::dvec3 nl = glm::cross(l.e1, l.e2);
        const double area = glm::length(nl);
        const glm::dvec3 d = y - x;
        const double d2 = glm::dot(d, d);
        const double dist = std::sqrt(d2);
        const double cos_x = glm::dot(d, n) / dist;
        const double cos_l = -glm::dot(d, nl) / (dist * area);
        if (cos_x > 0.0 && cos_l > 0.0 && visible(x, y))
          e += l.emission * (cos_x * cos_l * area / d2);
        break;
      }
    }
  }
  return e;
}

glm::dvec3 Integrator::chain_throughput(const Connection& c, const glm::dvec3& x0,
                                        double* choice) const {
  glm::dvec3 t(1.0);
  double q = 1.0;  // path tracing chooses F or 1 - F at glass with glass_reflection
  glm::dvec3 prev = x0;
  for (const PathVertex& v : c.vertices) {
    const Material& m = world_->material(v.material_id);
    const glm::dvec3 d = glm::normalize(v.p - prev);
    prev = v.p;
    switch (v.event) {
      case SpecularEvent::kReflect:
        t *= m.albedo;
        break;
      case SpecularEvent::kTotalInternalReflection:
        break;
      case SpecularEvent::kRefractIn:
      case SpecularEvent::kRefractOut: {
        const double eta = v.event == SpecularEvent::kRefractIn ? 1.0 / m.ior : m.ior;
        const double f = fresnel_dielectric(std::abs(glm::dot(d, v.n)), eta);
        t *= m.albedo * (1.0 - f);
        q *= 1.0 - f;
        break;
      }
      case SpecularEvent::kFresnelReflection: {  // untinted; from outside when d.n < 0
        const double eta = glm::dot(d, v.n) < 0.0 ? 1.0 / m.ior : m.ior;
        const double f = fresnel_dielectric(std::abs(glm::dot(d, v.n)), eta);
        t *= f;
        q *= f;
        break;
      }
    }
  }
  if (choice) *choice = options_.glass_reflection ? q : 1.0;
  return t;
}

const Integrator::ChainKind* Integrator::searched_kind(std::size_t li, int events,
                                                       std::uint32_t mask,
                                                       const glm::dvec3& x) const {
  for (const ChainKind& k : kinds_[li])
    if (k.events == events && k.fresnel == mask) return kind_allows(k, x) ? &k : nullptr;
  return nullptr;
}

bool Integrator::focuses(const SearchResult& r, const glm::dvec3& x0, const glm::dvec3& s) const {
  for (const Solution& sol : r.solutions) {
    const Connection& c = sol.connection;
    double length = 0.0;
    glm::dvec3 from = x0;
    for (const PathVertex& v : c.vertices) {
      length += glm::length(v.p - from);
      from = v.p;
    }
    length += glm::length(s - from);
    if (std::abs(c.jacobian_det) * kFocusGain < length * length) return true;
  }
  return false;
}

bool Integrator::chain_meets_light(const Connection& c, const glm::dvec3& x0,
                                   const glm::dvec3& s) const {
  glm::dvec3 from = x0;
  for (std::size_t i = 0; i <= c.vertices.size(); ++i) {
    const glm::dvec3 to = i < c.vertices.size() ? c.vertices[i].p : s;
    const glm::dvec3 d = to - from;
    const double len = glm::length(d);
    if (len > 0.0) {
      const Ray ray{from, d / len, tracer_.tnear(from), kInf};
      // Up to just before the segment's end: s itself is on the target light.
      if (hit_light(ray, len * (1.0 - 1e-9))) return true;
    }
    from = to;
  }
  return false;
}

double Integrator::light_point_pdf(const Light& l, const glm::dvec3& x, const glm::dvec3& nl) {
  if (l.kind == Light::Kind::kSphere) {
    const double r2 = l.radius * l.radius;
    const glm::dvec3 to_x = glm::normalize(x - l.position);
    return kDiskShare * std::max(0.0, glm::dot(nl, to_x)) / (kPi * r2) +
           (1.0 - kDiskShare) / (4.0 * kPi * r2);
  }
  if (l.kind == Light::Kind::kQuad) return 1.0 / glm::length(glm::cross(l.e1, l.e2));
  return 0.0;
}

double Integrator::connection_pdf(std::size_t li, const ChainKind* kind, const glm::dvec3& x,
                                  const glm::dvec3& v0, const glm::dvec3& s, const glm::dvec3& nl,
                                  int events, std::uint32_t mask, SolveWorkspace& ws,
                                  Connection* chain) const {
  if (!kind) return 0.0;
  if ((mask ? options_.fresnel_seeds : options_.connect_seeds) == 0) return 0.0;
  // The chain from v0 ends at s: the solver's first trace converges, and gives its Jacobian.
  SolveOptions so = options_.solve;
  so.trace.max_events = events;
  so.trace.fresnel = mask;
  so.coarse_until = 0.0;
  so.max_iterations = 2;
  Connection c = solve_connection(tracer_, x, s, v0, so, ws);
  if (!c.converged() || !has_kind(c, std::size_t(events), mask)) return 0.0;
  if (chain) *chain = c;
  for (const PathVertex& v : c.vertices)
    if (!std::binary_search(casters_.begin(), casters_.end(), v.object_id)) return 0.0;
  const double cos_l = -glm::dot(c.final_dir, nl);
  const double det = std::abs(c.jacobian_det);
  if (!(cos_l > 0.0) || !(det > 0.0) || !std::isfinite(det)) return 0.0;
  return light_point_pdf(world_->lights()[li], x, nl) * det / cos_l;
}

glm::dvec3 Integrator::caustic_irradiance_connect(const glm::dvec3& x, const glm::dvec3& n,
                                                  Rng& rng, Warm& warm, RenderStats& stats,
                                                  const PixelSample* ps) const {
  return connect_impl(x, n, rng, warm, stats, ps, false);
}

glm::dvec3 Integrator::caustic_irradiance_path_traced(const glm::dvec3& x, const glm::dvec3& n,
                                                      Rng& rng, const PixelSample* ps) const {
  return path_traced_impl(x, n, rng, ps, false, nullptr, nullptr);
}

glm::dvec3 Integrator::caustic_irradiance_mis(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                                              Warm& warm, RenderStats& stats,
                                              const PixelSample* ps) const {
  // Where the guide skips every search of the area lights, no caustic of theirs was seen: the
  // paths are skipped too (what kConnect alone loses there, MIS loses alike).
  bool paths_here = area_lights_;
  if (paths_here && guided_) {
    bool any = false;
    const std::uint64_t key = cell_key(x);
    const std::vector<Light>& lights = world_->lights();
    for (std::size_t li = 0; li < lights.size() && !any; ++li)
      if (lights[li].kind != Light::Kind::kPoint)
        for (const ChainKind& kind : kinds_[li])
          any = any || std::binary_search(kind.cells.begin(), kind.cells.end(), key);
    paths_here = any;
  }
  // The warm seeds the connections start from at x: a path-traced chain's search runs again
  // with them (a copy only where paths are traced and warm seeds are kept).
  const bool again =
      paths_here && options_.estimator == ConnectEstimator::kBiased && options_.mis_search_again;
  Warm before;
  if (again && options_.reuse_solutions) before = warm;
  glm::dvec3 e = connect_impl(x, n, rng, warm, stats, ps, true);
  if (!paths_here) return e;
  if (again && before.size() != warm.size()) before.assign(warm.size(), {});
  SolveWorkspace ws;
  // mis_paths directions, each weighted 1 / mis_paths; with a pixel sample they are points of
  // one pattern of (samples x mis_paths) points.
  const std::uint32_t paths = std::uint32_t(options_.mis_paths);
  for (std::uint32_t i = 0; i < paths; ++i) {
    const PixelSample sub{ps ? ps->index * paths + i : 0, ps ? ps->count * paths : 1,
                          ps ? ps->pixel_seed : 0};
    e += path_traced_impl(x, n, rng, ps ? &sub : nullptr, true, &stats, &ws,
                          again ? &before : nullptr);
  }
  return e;
}

SearchOptions Integrator::search_options(const ChainKind& kind) const {
  SearchOptions so;
  so.solve = options_.solve;
  // Up to `events` events, keeping the chains of exactly that many: a chain of fewer is the
  // business of its own search. (Fewer-event paths still have a residual, on their last
  // segment, so seeds that start with too few events can gain one; with min_events = events
  // they would fail at once.)
  so.solve.trace.max_events = kind.events;
  so.solve.trace.fresnel = kind.fresnel;
  so.events = SearchOptions::Events::kExact;
  so.casters = casters_;
  so.seeds = kind.fresnel ? options_.fresnel_seeds : options_.connect_seeds;
  return so;
}

namespace {

// Appends the solutions of a later pass that r lacks (r's are kept even where the later pass,
// re-seeded at them, would not find them again), and counts its solves.
void add_new_solutions(SearchResult& r, SearchResult&& more, double distinct_angle) {
  for (Solution& sol : more.solutions) {
    bool have = false;
    for (const Solution& old : r.solutions)
      have = have || same_solution(sol.connection, old.connection, distinct_angle);
    if (!have) r.solutions.push_back(std::move(sol));
  }
  r.stats.seeds += more.stats.seeds;
}

}  // namespace

SearchResult Integrator::biased_search(const ChainKind& kind, const glm::dvec3& x,
                                       const glm::dvec3& target,
                                       std::span<const glm::dvec3> warm_seeds, Rng& rng,
                                       RenderStats* stats, const Connection* wanted,
                                       bool* found_wanted) const {
  SearchOptions so = search_options(kind);
  // Asked only whether it finds `wanted`: stop when it does (the answer is the same as with
  // every seed run, since the focus pass below keeps what the first pass found).
  bool found = false;
  if (found_wanted) *found_wanted = false;
  if (wanted)
    so.until = [&found, wanted, angle = so.distinct_angle](const Connection& c) {
      return found = found || same_solution(c, *wanted, angle);
    };
  const int seeds = so.seeds;
  so.seeds = warm_seeds.empty() ? seeds : std::min(seeds, options_.warm_random_seeds);
  so.rng_seed = rng.next_u64();
  // The photons that landed in x's cell: their last specular vertices.
  std::span<const glm::dvec3> photons;
  if (seeds > 0) {
    const auto range =
        std::equal_range(kind.photon_cells.begin(), kind.photon_cells.end(), cell_key(x));
    photons = std::span<const glm::dvec3>(kind.photon_vertices)
                  .subspan(std::size_t(range.first - kind.photon_cells.begin()),
                           std::size_t(range.second - range.first));
  }
  // The previous pixel's solutions, or else the photons, with the random seeds.
  std::span<const glm::dvec3> extra = warm_seeds;
  std::vector<glm::dvec3> with_photons;
  if (warm_seeds.empty() && !photons.empty()) {
    for (const glm::dvec3& v : photons) with_photons.push_back(v - x);
    if (stats) stats->caustic_photon_seeds += photons.size();
    extra = with_photons;
  }
  SearchResult r = find_connections(tracer_, x, target, so, extra);
  if (stats) stats->caustic_solves += std::uint64_t(r.stats.seeds);
  // With warm seeds, then the photons that left the caster away from every solution found.
  if (!found && !warm_seeds.empty() && !photons.empty()) {
    const double skip = options_.photon_skip * guide_cell_;
    std::vector<std::pair<double, std::size_t>> far;  // distance to the nearest solution
    for (std::size_t i = 0; i < photons.size(); ++i) {
      double nearest = kInf;  // so that an infinite photon_skip skips every photon
      for (const Solution& sol : r.solutions)
        nearest = std::min(nearest, glm::length(sol.connection.vertices.front().p - photons[i]));
      if (nearest > skip) far.emplace_back(nearest, i);
    }
    // Farthest first, until one finds a solution found before: the photons nearer the known
    // solutions would find them too (on a smooth caster, all of them).
    std::sort(far.begin(), far.end(), [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : a.second < b.second;
    });
    for (const auto& [distance, i] : far) with_photons.push_back(photons[i] - x);
    if (!with_photons.empty()) {
      SearchOptions po = so;
      po.seeds = 0;
      // The first pass's stop (the wanted chain), or a solution it found.
      po.until = [&, angle = so.distinct_angle](const Connection& c) {
        bool known = so.until && so.until(c);
        for (const Solution& old : r.solutions)
          known = known || same_solution(c, old.connection, angle);
        return known;
      };
      SearchResult more = find_connections(tracer_, x, target, po, with_photons);
      if (stats) {
        stats->caustic_solves += std::uint64_t(more.stats.seeds);
        stats->caustic_photon_seeds += std::uint64_t(more.stats.seeds);
      }
      add_new_solutions(r, std::move(more), so.distinct_angle);
    }
  }
  // A chain that focuses strongly (|det J| far below its length squared: near a fold or a
  // focus) has twins with small basins nearby, which the seeds often miss: look again with
  // focus_seeds more, seeded also by what was found (the photon seeds that converged among it).
  // The first pass's solutions are kept even where re-seeding at them would not find them again.
  if (!found && options_.focus_seeds > 0 && focuses(r, x, target)) {
    std::vector<glm::dvec3> again(warm_seeds.begin(), warm_seeds.end());
    for (const Solution& sol : r.solutions) again.push_back(sol.connection.direction);
    so.seeds = options_.focus_seeds;
    so.rng_seed = rng.next_u64();
    SearchResult more = find_connections(tracer_, x, target, so, again);
    if (stats) {
      stats->caustic_solves += std::uint64_t(more.stats.seeds);
      ++stats->caustic_focus;
    }
    add_new_solutions(r, std::move(more), so.distinct_angle);
  }
  if (found_wanted) *found_wanted = found;
  return r;
}

bool Integrator::search_finds(const ChainKind& kind, const glm::dvec3& x, const glm::dvec3& s,
                              const Connection& chain, const Warm& warm, Rng& rng,
                              RenderStats* stats) const {
  const std::span<const glm::dvec3> warm_seeds = kind.slot < warm.size()
                                                     ? std::span<const glm::dvec3>(warm[kind.slot])
                                                     : std::span<const glm::dvec3>();
  bool found = false;
  const SearchResult r = biased_search(kind, x, s, warm_seeds, rng, nullptr, &chain, &found);
  if (stats) stats->caustic_solves += std::uint64_t(r.stats.seeds);
  return found;
}

glm::dvec3 Integrator::connect_impl(const glm::dvec3& x, const glm::dvec3& n, Rng& rng_in,
                                    Warm& warm, RenderStats& stats, const PixelSample* ps,
                                    bool mis) const {
  glm::dvec3 e(0.0);
  const std::vector<Light>& lights = world_->lights();
  if (casters_.empty() || lights.empty()) return e;
  if (warm.size() != chain_kinds_) warm.assign(chain_kinds_, {});
  SolveWorkspace ws;
  // Each search draws from its own stream, so skipping one (the guide) changes no other.
  const std::uint64_t stream = rng_in.next_u64();
  // One search per light and chain kind (number of events, and which reflect off glass): a
  // chain ends at the light, whatever lies beyond it. (A single search for up to max_events
  // events would follow a chain that passes the light on to the next caster behind it and miss
  // it.)
  std::size_t slot = 0;
  for (std::size_t li = 0; li < lights.size(); ++li)
    for (const ChainKind& kind : kinds_[li]) {
      const Light& l = lights[li];
      const int events = kind.events;
      const std::size_t search = slot++;
      std::vector<glm::dvec3>& warm_seeds = warm[search];
      // Seeded by what the search is, not by its place in the list (which the guide changes).
      Rng rng(Rng::mix(Rng::mix(stream, li), std::uint64_t(events) << 32 | kind.fresnel));
      if (!kind_allows(kind, x)) {
        ++stats.caustic_skipped;
        warm_seeds.clear();
        continue;
      }
      // The target: the point light, or a point s of an area light sampled per area, weight
      // cos_l / pdf for the chains that arrive at its front (so a chain that reaches only part
      // of the light is found where it exists; aiming at the centre first missed it). Sphere:
      // one-sample mixture of the projected disk facing x (pdf cos(n_s, x - c) / (pi R^2) on
      // that half; most chains arrive from there) and, for a tenth of the samples, the whole
      // sphere (1 / (4 pi R^2): chains that arrive from behind).
      // Quad: uniform. The previous pixel's solutions, found for another point of the light,
      // are still good seeds. With a pixel sample the point is its pattern's (stratified over
      // the pixel's samples; the mixture's choice is the first coordinate's).
      glm::dvec3 target = l.position, nl(0.0);
      double area = 1.0;  // 1 / pdf
      const glm::dvec2 u = l.kind == Light::Kind::kPoint ? glm::dvec2(0.0)
                           : ps                          ? ps->point(caustic_dimension(search))
                                                         : uniform2(rng);
      if (l.kind == Light::Kind::kSphere) {
        const glm::dvec3 to_x = glm::normalize(x - l.position);
        // Uniform on the projected disk = cosine-distributed normal about to_x.
        nl = u.x < kDiskShare ? cosine_direction(to_x, {u.x / kDiskShare, u.y})
                              : uniform_sphere({(u.x - kDiskShare) / (1.0 - kDiskShare), u.y});
        target = l.position + l.radius * nl;
        area = 1.0 / light_point_pdf(l, x, nl);
      } else if (l.kind == Light::Kind::kQuad) {
        target = l.position + u.x * l.e1 + u.y * l.e2;
        const glm::dvec3 cr = glm::cross(l.e1, l.e2);
        area = glm::length(cr);
        nl = cr / area;
      }
      const SearchOptions so = search_options(kind);
      // The chains found, each with its weight: 1 for the biased M-seed estimate (each distinct
      // solution once); for the unbiased one, 1 / p(solution) by Bernoulli trials over the
      // number of random seeds.
      struct Found {
        Connection connection;
        double weight;
      };
      std::vector<Found> found;
      const int seeds = so.seeds;
      if (options_.estimator == ConnectEstimator::kBiased) {
        const SearchResult r = biased_search(kind, x, target, warm_seeds, rng, &stats);
        if (options_.reuse_solutions) warm_seeds.clear();
        for (const Solution& sol : r.solutions) {
          if (options_.reuse_solutions) warm_seeds.push_back(sol.connection.direction);
          found.push_back({sol.connection, 1.0});
        }
      } else {
        for (int t = 0; t < seeds; ++t) {
          const std::optional<glm::dvec3> seed = sample_seed(*world_, x, casters_, rng);
          if (!seed) continue;
          Connection c = solve_connection(tracer_, x, target, *seed, so.solve, ws);
          ++stats.caustic_solves;
          if (!c.converged() || !has_kind(c, std::size_t(events), kind.fresnel)) continue;
          const InverseProbability ip =
              estimate_inverse_probability(tracer_, x, target, c, so, rng, options_.max_trials);
          stats.caustic_solves += std::uint64_t(ip.trials);
          stats.caustic_capped += ip.capped ? 1 : 0;
          found.push_back({std::move(c), double(ip.trials) / seeds});
        }
      }
      ++stats.caustic_searches;
      for (const Found& f : found) {
        const Connection* c = &f.connection;
        const double cos0 = glm::dot(c->direction, n);
        const double det = std::abs(c->jacobian_det);
        if (!(cos0 > 0.0) || !(det > 0.0) || !std::isfinite(det)) continue;
        if (area_lights_ && chain_meets_light(*c, x, target)) continue;
        double q = 1.0;
        const glm::dvec3 t = chain_throughput(*c, x, &q);
        double weight = f.weight * cos0;  // point light: intensity = emission, E = T I cos0 / det
        if (l.kind == Light::Kind::kPoint) {
          weight /= det;
        } else {
          const double cos_l = -glm::dot(c->final_dir, nl);
          if (!(cos_l > 0.0)) continue;  // arrives at the light's back
          // f / p_conn = T L cos0 cos_l / (pdf_A det); with MIS f / (p_conn + p_pt), finite
          // where det goes to zero.
          const double p_conn = det / (area * cos_l);
          weight /= mis ? p_conn + options_.mis_paths * q * cos0 / kPi : p_conn;
        }
        const glm::dvec3 add = t * l.emission * weight;
        if (!finite(add)) continue;
        e += add;
        ++stats.caustic_paths;
      }
    }
  return e;
}

bool Integrator::scatter_specular(const HitRecord& hit, const Material& m, Ray& ray,
                                  glm::dvec3& weight, Rng& rng, bool sample_reflection,
                                  bool* fresnel_reflected, bool force_reflection,
                                  double* choice) const {
  const glm::dvec3 v = ray.dir;
  const bool front = glm::dot(v, hit.ng) < 0.0;
  const glm::dvec3 ng = front ? hit.ng : -hit.ng;  // facing the incoming ray
  glm::dvec3 ns = glm::dot(hit.ns, hit.ng) >= 0.0 ? hit.ns : -hit.ns;
  if (!front) ns = -ns;
  const double cos_i = -glm::dot(v, ns);
  if (!(cos_i > 0.0)) return false;  // the shading normal disagrees with the side
  glm::dvec3 out;
  if (m.kind == Material::Kind::kMirror) {
    out = reflect(v, ns);
    weight *= m.albedo;
    if (glm::dot(out, ng) <= 0.0) return false;
  } else {
    const double eta = front ? 1.0 / m.ior : m.ior;
    const double k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
    const double f = fresnel_dielectric(cos_i, eta);
    bool reflected = k <= 0.0 || force_reflection;
    if (!reflected) {
      if (sample_reflection) {
        reflected = rng.uniform() < f;
        if (!reflected) weight *= m.albedo;
        if (choice) *choice *= reflected ? f : 1.0 - f;
      } else {
        weight *= m.albedo * (1.0 - f);
      }
    }
    if (reflected) {
      if (fresnel_reflected) *fresnel_reflected = k > 0.0;
      out = reflect(v, ns);
      if (glm::dot(out, ng) <= 0.0) return false;
    } else {
      out = eta * v + (eta * cos_i - std::sqrt(k)) * ns;
      if (glm::dot(out, ng) >= 0.0) return false;
    }
  }
  ray = Ray{hit.p, glm::normalize(out), tracer_.tnear(hit.p), kInf};
  return true;
}

glm::dvec3 Integrator::path_traced_impl(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                                        const PixelSample* ps, bool mis, RenderStats* stats,
                                        SolveWorkspace* ws, const Warm* warm) const {
  if (casters_.empty()) return glm::dvec3(0.0);
  const glm::dvec2 u = ps ? ps->point(kPathDimension) : uniform2(rng);
  const glm::dvec3 v0 = cosine_direction(n, u);
  Ray ray{x, v0, tracer_.tnear(x), kInf};
  glm::dvec3 weight(1.0);
  double q = 1.0;          // the probability of the Fresnel choices made
  std::uint32_t mask = 0;  // which events were Fresnel reflections (TraceOptions::fresnel)
  for (int events = 0;; ++events) {
    const std::optional<HitRecord> hit = world_->scene().intersect(ray);
    const std::optional<LightHit> lh = hit_light(ray, hit ? hit->t : kInf);
    if (lh) {
      if (events < 1) return glm::dvec3(0.0);  // direct light
      // E = integral of L cos = pi E[L] for cosine-sampled directions.
      glm::dvec3 e = kPi * weight * lh->radiance;
      if (mis && e != glm::dvec3(0.0)) {
        const Light& l = world_->lights()[lh->light];
        const glm::dvec3 s = ray.origin + lh->t * ray.dir;
        const glm::dvec3 nl = l.kind == Light::Kind::kSphere
                                  ? glm::normalize(s - l.position)
                                  : glm::normalize(glm::cross(l.e1, l.e2));
        const double p_pt = q * glm::dot(v0, n) / kPi;
        if (!(p_pt > 0.0)) return glm::dvec3(0.0);  // grazing: a set of measure zero
        // A kind of chain the guide expects nowhere near x is what kConnect loses there: MIS
        // loses it alike (counted with full weight it is a rare, bright speck).
        const ChainKind* kind = searched_kind(lh->light, events, mask, x);
        if (guided_ && !kind) return glm::dvec3(0.0);
        Connection chain;
        const double p_conn =
            connection_pdf(lh->light, kind, x, v0, s, nl, events, mask, *ws, &chain);
        // The balance heuristic assumes that the connections find every chain they can trace.
        // kBiased's seeds can miss one (its basin small: detailed geometry such as raw scans
        // has many solutions, each with a tiny basin), and then the chain's light would be lost
        // to both techniques. So the connections' search at x runs again, to this chain's s
        // with the warm seeds they had: if it misses the chain, the path counts it alone
        // (1 / n), which keeps the sum's mean: P f p_conn / (p_conn + n p_pt) from the
        // connections plus n p_pt (P f / (p_conn + n p_pt) + (1 - P) f / (n p_pt)) from the
        // paths is f, whatever the chance P that the search finds the chain.
        if (p_conn > 0.0 && warm && !search_finds(*kind, x, s, chain, *warm, rng, stats)) {
          e /= double(options_.mis_paths);
          if (stats) ++stats->caustic_missed;
        } else {
          e *= p_pt / (options_.mis_paths * p_pt + p_conn);
        }
      }
      if (stats && e != glm::dvec3(0.0)) ++stats->caustic_traced;
      return e;
    }
    if (!hit || events >= options_.max_events) return glm::dvec3(0.0);
    const Material& m = world_->material_of(*hit);
    if (!m.specular()) return glm::dvec3(0.0);
    bool reflected = false;
    if (!scatter_specular(*hit, m, ray, weight, rng, options_.glass_reflection, &reflected, false,
                          &q))
      return glm::dvec3(0.0);
    if (reflected && events < 32) mask |= 1u << events;
  }
}

glm::dvec3 Integrator::radiance(const Ray& camera, Rng& rng, Warm& warm, RenderStats& stats,
                                const PixelSample* ps) const {
  glm::dvec3 l(0.0), weight(1.0);
  Ray ray = camera;
  bool after_diffuse = false;
  int specular = 0, diffuse = 0;
  for (;;) {
    const std::optional<HitRecord> hit = world_->scene().intersect(ray);
    const std::optional<LightHit> lh = hit_light(ray, hit ? hit->t : kInf);
    if (lh) {
      if (!after_diffuse) l += weight * lh->radiance;
      break;
    }
    if (!hit) break;
    const Material& m = world_->material_of(*hit);
    if (m.specular()) {
      if (++specular > options_.max_depth) break;
      if (!scatter_specular(*hit, m, ray, weight, rng, options_.glass_reflection)) break;
      continue;
    }
    // Diffuse, two-sided: gather on the side the ray came from.
    ++stats.diffuse_vertices;
    glm::dvec3 n = glm::dot(hit->ns, hit->ng) >= 0.0 ? hit->ns : -hit->ns;
    if (glm::dot(ray.dir, hit->ng) > 0.0) n = -n;
    // The pixel's patterns serve its first diffuse vertex; the later ones draw from rng.
    const PixelSample* here = diffuse == 0 ? ps : nullptr;
    glm::dvec3 e = direct_irradiance(hit->p, n, rng, here);
    if (options_.caustics == CausticMethod::kConnect)
      e += connect_impl(hit->p, n, rng, warm, stats, here, false);
    else if (options_.caustics == CausticMethod::kMis)
      e += caustic_irradiance_mis(hit->p, n, rng, warm, stats, here);
    else if (options_.caustics == CausticMethod::kPathTrace)
      e += path_traced_impl(hit->p, n, rng, here, false, &stats, nullptr);
    l += weight * m.albedo * e / kPi;
    if (++diffuse > options_.diffuse_bounces) break;
    // Cosine sampling: the weight albedo / pi * cos / pdf is the albedo.
    weight *= m.albedo;
    after_diffuse = true;
    specular = 0;
    ray = Ray{hit->p, cosine_direction(n, rng), tracer_.tnear(hit->p), kInf};
  }
  return l;
}

Ray Integrator::camera_ray(const Camera& camera, double px, double py) {
  const glm::dvec3 f = glm::normalize(camera.look_at - camera.eye);
  const glm::dvec3 r = glm::normalize(glm::cross(f, camera.up));
  const glm::dvec3 u = glm::cross(r, f);
  const double tan_half = std::tan(0.5 * camera.fov_deg * kPi / 180.0);
  const double aspect = double(camera.width) / double(camera.height);
  const double sx = (2.0 * px / camera.width - 1.0) * tan_half * aspect;
  const double sy = (1.0 - 2.0 * py / camera.height) * tan_half;
  return Ray{camera.eye, glm::normalize(f + sx * r + sy * u), 0.0, kInf};
}

Image render(const World& world, const Camera& camera, const RenderOptions& options,
             RenderStats* stats, const std::function<void()>& row_done) {
  const auto start = std::chrono::steady_clock::now();
  const Integrator integrator(world, options);
  Image image(camera.width, camera.height);
  RenderStats total;
  total.guide_landed = integrator.guide_landed();
  total.guide_cells = integrator.guide_cells();
  total.chain_kinds = integrator.chain_kinds();
  total.guide_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::mutex mutex;
  parallel_for(std::size_t(camera.height), 1, [&](std::size_t begin, std::size_t end) {
    DenormalsZeroScope denormals;
    RenderStats local;
    for (std::size_t y = begin; y < end; ++y) {
      Integrator::Warm warm;  // per row: the result does not depend on the thread count
      for (int x = 0; x < camera.width; ++x) {
        glm::dvec3 sum(0.0);
        const std::uint64_t pixel = std::uint64_t(y) * std::uint64_t(camera.width) + x;
        for (int s = 0; s < options.samples; ++s) {
          Rng rng(Rng::mix(options.seed, pixel * std::uint64_t(options.samples) + s));
          const PixelSample ps{std::uint32_t(s), std::uint32_t(options.samples),
                               Rng::mix(options.seed ^ 0x5851f42d4c957f2dull, pixel)};
          const glm::dvec2 jitter =
              options.stratified ? ps.point(Integrator::kJitterDimension) : uniform2(rng);
          const Ray ray = Integrator::camera_ray(camera, x + jitter.x, double(y) + jitter.y);
          const glm::dvec3 l =
              integrator.radiance(ray, rng, warm, local, options.stratified ? &ps : nullptr);
          if (finite(l)) sum += l;
          ++local.camera_samples;
        }
        image.at(x, int(y)) = glm::vec3(sum / double(options.samples));
      }
      if (row_done) row_done();
    }
    const std::lock_guard<std::mutex> lock(mutex);
    total.add(local);
  });
  total.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (stats) *stats = total;
  return image;
}

}  // namespace speclink
