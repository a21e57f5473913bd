#include "speclink/render/caustic_guide.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/geometric.hpp>

#include "speclink/connect/search.h"
#include "speclink/core/parallel.h"
#include "speclink/geometry/denormals.h"
#include "speclink/render/sampling.h"
#include "speclink/render/specular.h"

namespace speclink {

CausticGuide::CausticGuide(const RenderScene& scene, const RenderOptions& options)
    : lights_(&scene.world().lights()) {
  const std::size_t lights = lights_->size();
  fresnel_ = options.glass_reflection && scene.dielectric_casters();
  kinds_.assign(lights, {});
  const bool connect =
      options.caustics == CausticMethod::kConnect || options.caustics == CausticMethod::kMis;
  if (!connect || scene.casters().empty()) return;
  if (options.guide_photons > 0) {
    trace_photons(scene, options);
  } else {
    for (auto& kinds : kinds_)
      for (int k = 1; k <= options.max_events; ++k) {
        const std::uint32_t masks = fresnel_ ? 1u << std::min(k, kMaxFresnel) : 1u;
        for (std::uint32_t mask = 0; mask < masks; ++mask) kinds.push_back({k, mask});
      }
  }
  std::size_t total = 0;
  for (auto& kinds : kinds_)
    for (ChainKind& k : kinds) k.slot = total++;
  chain_kinds_ = total;
}

std::uint64_t CausticGuide::cell_key(const glm::dvec3& x) const {
  constexpr double kMax = double((1 << 21) - 1);
  std::uint64_t key = 0;
  for (int a = 0; a < 3; ++a) {
    const double c = std::floor((x[a] - origin_[a]) / cell_);
    key = (key << 21) | std::uint64_t(std::clamp(std::isfinite(c) ? c : 0.0, 0.0, kMax));
  }
  return key;
}

void CausticGuide::trace_photons(const RenderScene& scene, const RenderOptions& options) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const World& world = scene.world();
  const std::vector<Light>& lights = world.lights();
  guided_ = true;
  cell_ = scene.scale() / options.guide_resolution;
  // One cell of margin below the bounds, so that dilation never wraps.
  origin_ = world.bounds().min - glm::dvec3(2.0 * cell_);
  constexpr std::size_t kBlock = 4096;
  const std::size_t n = std::size_t(options.guide_photons);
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
    std::vector<std::uint64_t> block_rays(blocks.size(), 0);
    parallel_for(n, kBlock, [&](std::size_t begin, std::size_t end) {
      DenormalsZeroScope denormals;
      Rng rng(Rng::mix(options.seed ^ 0x9e3779b97f4a7c15ULL, li * 1'000'003 + begin / kBlock));
      std::vector<Landing>& keys = blocks[begin / kBlock];
      std::uint64_t& rays = block_rays[begin / kBlock];
      for (std::size_t i = begin; i < end; ++i) {
        glm::dvec3 p = l.position, nl(0.0);
        if (l.kind == Light::Kind::kSphere) {
          nl = uniform_sphere(uniform2(rng));
          p += l.radius * nl;
        } else if (l.kind == Light::Kind::kQuad) {
          p += rng.uniform() * l.e1 + rng.uniform() * l.e2;
          nl = glm::cross(l.e1, l.e2);
        }
        const std::optional<glm::dvec3> d = sample_seed(world, p, scene.casters(), rng);
        if (!d || (!is_delta(l) && glm::dot(*d, nl) <= 0.0)) continue;
        // The photon splits at glass (within the first kMaxFresnel events, with fresnel_):
        // the guide needs where each kind of chain lands, not how much light it carries, so
        // both branches are followed instead of one chosen by F.
        struct Branch {
          Ray ray;
          int events;
          std::uint32_t reflected;  // photon events that were Fresnel reflections
          glm::dvec3 last{0.0};     // the last specular vertex
        };
        std::vector<Branch> stack{{Ray{p, *d, scene.tnear(p), kInf}, 0, 0u}};
        while (!stack.empty()) {
          Branch br = stack.back();
          stack.pop_back();
          for (;; ++br.events) {
            const std::optional<HitRecord> hit =
                world.scene().intersect(br.ray, Scene::SplatShading::kDisks);
            ++rays;
            if (!hit) break;
            const Material& m = world.material_of(*hit);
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
            if (br.events >= options.max_events) break;
            br.last = hit->p;
            const double tnear = scene.tnear(hit->p);
            if (fresnel_ && m.kind == Material::Kind::kDielectric && br.events < kMaxFresnel) {
              const std::optional<Scattered> s = scatter_specular(
                  *hit, m, br.ray.dir, GlassChoice::kReflect, rng, tnear, Transport::kPower);
              if (s && s->fresnel_reflected) {
                Branch mirrored = br;
                mirrored.ray = s->ray;
                mirrored.reflected |= 1u << br.events;
                ++mirrored.events;
                stack.push_back(mirrored);
              }
            }
            const std::optional<Scattered> s = scatter_specular(
                *hit, m, br.ray.dir, GlassChoice::kRefract, rng, tnear, Transport::kPower);
            if (!s) break;
            br.ray = s->ray;
          }
        }
      }
    });
    std::vector<Landing> landed;
    for (const auto& b : blocks) landed.insert(landed.end(), b.begin(), b.end());
    landed_ += landed.size();
    for (const std::uint64_t r : block_rays) rays_ += r;
    // Stable: a cell's photons stay in block order, so the seeds kept do not depend on threads.
    std::stable_sort(landed.begin(), landed.end(), key_less);
    // Per chain, the landing cells dilated by one cell in every direction (27 neighbours).
    constexpr std::uint64_t kMask = (1u << 21) - 1;
    for (std::size_t a = 0; a < landed.size();) {
      std::size_t b = a;
      while (b < landed.size() && landed[b].chain == landed[a].chain) ++b;
      ChainKind kind{int(landed[a].chain >> 32), std::uint32_t(landed[a].chain)};
      std::size_t distinct = 0;
      for (std::size_t q = a; q < b; ++q)
        distinct += q == a || landed[q - 1].cell != landed[q].cell;
      kind.cells.reserve(distinct * 27);
      std::size_t in_cell = 0;
      for (std::size_t q = a; q < b; ++q) {
        const std::uint64_t k = landed[q].cell;
        in_cell = q > a && landed[q - 1].cell == k ? in_cell + 1 : 0;
        if (in_cell < std::size_t(options.photon_seeds)) {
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

std::size_t CausticGuide::cells() const {
  std::size_t n = 0;
  for (const auto& kinds : kinds_)
    for (const ChainKind& k : kinds) n += k.cells.size();
  return n;
}

bool CausticGuide::allows(const ChainKind& kind, const glm::dvec3& x) const {
  return !guided_ || std::binary_search(kind.cells.begin(), kind.cells.end(), cell_key(x));
}

const ChainKind* CausticGuide::searched_kind(std::size_t li, int events, std::uint32_t mask,
                                             const glm::dvec3& x) const {
  for (const ChainKind& k : kinds_[li])
    if (k.events == events && k.fresnel == mask) return allows(k, x) ? &k : nullptr;
  return nullptr;
}

bool CausticGuide::area_light_cell(const glm::dvec3& x, const LightModes& modes) const {
  const auto counted = [&](std::size_t li) {
    return !is_delta((*lights_)[li]) && modes.counted(li);
  };
  if (!guided_) {
    for (std::size_t li = 0; li < lights_->size(); ++li)
      if (counted(li)) return true;
    return false;
  }
  const std::uint64_t key = cell_key(x);
  for (std::size_t li = 0; li < lights_->size(); ++li)
    if (counted(li))
      for (const ChainKind& kind : kinds_[li])
        if (std::binary_search(kind.cells.begin(), kind.cells.end(), key)) return true;
  return false;
}

std::span<const glm::dvec3> CausticGuide::photons(const ChainKind& kind,
                                                  const glm::dvec3& x) const {
  const auto range =
      std::equal_range(kind.photon_cells.begin(), kind.photon_cells.end(), cell_key(x));
  return std::span<const glm::dvec3>(kind.photon_vertices)
      .subspan(std::size_t(range.first - kind.photon_cells.begin()),
               std::size_t(range.second - range.first));
}

}  // namespace speclink
