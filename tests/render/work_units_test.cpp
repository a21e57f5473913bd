// A render as work units (render/render_job.h, render/work_units.h): the units cover every light
// block and image row once, in the order they are handed out; results put together in any order
// make render()'s image bit for bit, also when the units ran in separately built jobs (as in
// separate processes: mpirun, apps/speclink/render_mpi.cpp).
#include "speclink/render/work_units.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <numeric>
#include <random>
#include <stdexcept>

#include "speclink/render/render_job.h"
#include "speclink/scene/scene_file.h"
#include "test_paths.h"

namespace speclink {
namespace {

TEST(WorkUnits, CoverEveryBlockThenEveryRowOnceInBandsThatShrink) {
  for (const std::size_t blocks :
       {std::size_t(0), std::size_t(1), std::size_t(7), std::size_t(1000)})
    for (const int height : {1, 5, 48, 1000})
      for (const int workers : {1, 2, 3, 16})
        for (const int min_rows : {1, 4}) {
          SCOPED_TRACE(testing::Message() << blocks << " blocks, " << height << " rows, " << workers
                                          << " workers, min " << min_rows);
          const std::vector<WorkUnit> units = work_units(blocks, 640, height, workers, min_rows);
          std::size_t i = 0, block = 0;
          for (; i < units.size() && units[i].kind == WorkUnit::Kind::kLight; ++i) {
            EXPECT_EQ(units[i].begin, block);
            EXPECT_GT(units[i].end, units[i].begin);
            EXPECT_LE(units[i].end - units[i].begin, kMaxLightChunk);
            block = units[i].end;
          }
          EXPECT_EQ(block, blocks);
          std::uint32_t row = 0, last = ~0u;
          for (; i < units.size(); ++i) {
            ASSERT_EQ(units[i].kind, WorkUnit::Kind::kRows);
            EXPECT_EQ(units[i].begin, row);
            const std::uint32_t band = units[i].end - units[i].begin;
            EXPECT_GT(band, 0u);
            EXPECT_LE(band, last);  // guided: never larger than the band before
            if (units[i].end < std::uint32_t(height)) {
              EXPECT_GE(band, std::uint32_t(min_rows));
            }
            last = band;
            row = units[i].end;
          }
          EXPECT_EQ(row, std::uint32_t(height));
          // Every worker gets at least two bands when there are rows enough.
          const std::size_t bands =
              units.size() -
              (blocks == 0
                   ? 0
                   : std::size_t(std::count_if(units.begin(), units.end(), [](const WorkUnit& u) {
                       return u.kind == WorkUnit::Kind::kLight;
                     })));
          if (height >= 2 * workers * min_rows) {
            EXPECT_GE(bands, std::size_t(2 * workers));
          }
        }
}

TEST(WorkUnits, BandsStayUnderTheMessageSize) {
  const int width = 16384;
  for (const WorkUnit& u : work_units(0, width, 16384, 1, 1))
    EXPECT_LE(std::size_t(u.end - u.begin) * width, kMaxBandPixels);
}

// Synthetic results of every unit of a 13 x 11 frame with 9 light blocks.
struct Results {
  std::vector<WorkUnit> units;
  std::vector<std::vector<LightSplat>> splats;  // per unit (light)
  std::vector<std::vector<glm::dvec3>> means;   // per unit (rows)
};

Results synthetic(int width, int height, std::size_t blocks, int workers) {
  Results r;
  r.units = work_units(blocks, width, height, workers, 1);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (const WorkUnit& unit : r.units) {
    r.splats.emplace_back();
    r.means.emplace_back();
    if (unit.kind == WorkUnit::Kind::kLight) {
      // Several splats per pixel, of very different sizes: the sum's rounding depends on order.
      for (int i = 0; i < 40 * int(unit.end - unit.begin); ++i)
        r.splats.back().push_back({std::uint32_t(rng() % std::uint64_t(width * height)),
                                   glm::dvec3(u(rng) * 1e-8, u(rng), u(rng) * 1e8)});
    } else {
      for (std::size_t i = 0; i < std::size_t(unit.end - unit.begin) * std::size_t(width); ++i)
        r.means.back().push_back(glm::dvec3(u(rng), u(rng) * 1e-3, u(rng) * 1e3));
    }
  }
  return r;
}

Image assemble(const Results& r, int width, int height, std::size_t blocks,
               const std::vector<std::size_t>& order) {
  FrameAssembler frame(width, height, blocks);
  for (const std::size_t i : order) {
    EXPECT_FALSE(frame.complete());
    if (r.units[i].kind == WorkUnit::Kind::kLight)
      frame.add_light(r.units[i], r.splats[i]);
    else
      frame.add_rows(r.units[i], r.means[i]);
  }
  EXPECT_TRUE(frame.complete());
  return frame.image();
}

TEST(FrameAssembler, ResultsInAnyOrderMakeTheImageOfTheFilmSummedInBlockOrder) {
  const int width = 13, height = 11;
  const std::size_t blocks = 9;
  const Results r = synthetic(width, height, blocks, 3);
  // By hand: the film summed unit by unit in block order, then each pixel's mean plus film.
  LightFilm film;
  film.pixels.assign(std::size_t(width * height), glm::dvec3(0.0));
  Image expected(width, height);
  for (std::size_t i = 0; i < r.units.size(); ++i)
    if (r.units[i].kind == WorkUnit::Kind::kLight) add_splats(film, r.splats[i]);
  for (std::size_t i = 0; i < r.units.size(); ++i)
    if (r.units[i].kind == WorkUnit::Kind::kRows)
      for (std::uint32_t y = r.units[i].begin; y < r.units[i].end; ++y)
        for (int x = 0; x < width; ++x) {
          const std::size_t p = std::size_t(y) * width + std::size_t(x);
          expected.at(x, int(y)) =
              glm::vec3(r.means[i][std::size_t(y - r.units[i].begin) * width + std::size_t(x)] +
                        film.pixels[p]);
        }
  std::vector<std::size_t> order(r.units.size());
  std::iota(order.begin(), order.end(), 0);
  std::mt19937 shuffle(3);
  bool differs_from_unordered = false;
  for (int trial = 0; trial < 20; ++trial) {
    const Image im = assemble(r, width, height, blocks, order);
    ASSERT_EQ(
        std::memcmp(im.pixels.data(), expected.pixels.data(), im.pixels.size() * sizeof(glm::vec3)),
        0)
        << "trial " << trial;
    std::shuffle(order.begin(), order.end(), shuffle);
  }
  // The check can fail: summing the same splats in another order changes some pixels' bits.
  LightFilm reversed;
  reversed.pixels.assign(film.pixels.size(), glm::dvec3(0.0));
  for (std::size_t i = r.units.size(); i-- > 0;)
    if (r.units[i].kind == WorkUnit::Kind::kLight) {
      std::vector<LightSplat> s(r.splats[i].rbegin(), r.splats[i].rend());
      add_splats(reversed, s);
    }
  for (std::size_t p = 0; p < film.pixels.size(); ++p)
    differs_from_unordered = differs_from_unordered || reversed.pixels[p] != film.pixels[p];
  EXPECT_TRUE(differs_from_unordered);
}

TEST(FrameAssembler, RejectsUnitsOutOfRangeTwiceOrOfTheWrongSize) {
  FrameAssembler frame(4, 3, 2);
  const WorkUnit rows{WorkUnit::Kind::kRows, 0, 2};
  const std::vector<glm::dvec3> eight(8, glm::dvec3(1.0)), seven(7, glm::dvec3(1.0));
  EXPECT_THROW(frame.add_rows(rows, seven), std::invalid_argument);
  EXPECT_THROW(frame.add_rows({WorkUnit::Kind::kRows, 2, 4}, eight), std::invalid_argument);
  EXPECT_THROW(frame.add_rows({WorkUnit::Kind::kRows, 1, 1}, {}), std::invalid_argument);
  frame.add_rows(rows, eight);
  EXPECT_THROW(frame.add_rows(rows, eight), std::invalid_argument);
  EXPECT_THROW(frame.add_rows({WorkUnit::Kind::kRows, 1, 2}, std::span(eight).first(4)),
               std::invalid_argument);
  EXPECT_THROW(frame.add_light({WorkUnit::Kind::kLight, 0, 3}, {}), std::invalid_argument);
  EXPECT_THROW(frame.add_light({WorkUnit::Kind::kLight, 0, 1}, {{12, glm::dvec3(1.0)}}),
               std::invalid_argument);
  EXPECT_THROW(frame.add_light(rows, {}), std::invalid_argument);
  frame.add_light({WorkUnit::Kind::kLight, 1, 2}, {{11, glm::dvec3(1.0)}});
  EXPECT_THROW(frame.add_light({WorkUnit::Kind::kLight, 1, 2}, {}), std::invalid_argument);
  frame.add_rows({WorkUnit::Kind::kRows, 2, 3}, std::span(eight).first(4));
  EXPECT_FALSE(frame.complete());  // block 0 is missing
  EXPECT_THROW(frame.image(), std::logic_error);
  frame.add_light({WorkUnit::Kind::kLight, 0, 1}, {{11, glm::dvec3(2.0)}});
  EXPECT_THROW(frame.add_light({WorkUnit::Kind::kLight, 0, 1}, {}), std::invalid_argument);
  ASSERT_TRUE(frame.complete());
  EXPECT_EQ(frame.image().at(3, 2), glm::vec3(4.0f));
  EXPECT_EQ(frame.image().at(0, 0), glm::vec3(1.0f));
}

// A bundled scene at a small size.
LoadedScene small_scene(const std::string& name, int width, int height, Camera& cam) {
  LoadedScene s = load_scene(test::data_dir() / "scenes" / name);
  cam = *s.world.camera();
  cam.width = width;
  cam.height = height;
  return s;
}

// Every unit run by one of two jobs built apart (as two processes would), alternately in a
// shuffled order, and the results put together in another order.
Image render_by_units(const World& world, const Camera& cam, const RenderOptions& options,
                      RenderStats& stats, std::size_t& light_blocks) {
  const RenderJob a(world, cam, options), b(world, cam, options);
  light_blocks = a.light_blocks();
  EXPECT_EQ(b.light_blocks(), light_blocks);
  const std::vector<WorkUnit> units = work_units(a.light_blocks(), cam.width, cam.height, 3);
  std::vector<std::size_t> order(units.size());
  std::iota(order.begin(), order.end(), 0);
  std::mt19937 shuffle(11);
  std::shuffle(order.begin(), order.end(), shuffle);
  std::vector<std::vector<LightSplat>> splats(units.size());
  std::vector<std::vector<glm::dvec3>> means(units.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    const RenderJob& job = k % 2 ? b : a;
    const WorkUnit& u = units[order[k]];
    if (u.kind == WorkUnit::Kind::kLight) {
      job.trace_light(u.begin, u.end,
                      [&](std::size_t, std::vector<LightSplat>&& s, const RenderStats& st) {
                        splats[order[k]].insert(splats[order[k]].end(), s.begin(), s.end());
                        stats.light_photons += st.light_photons;
                      });
    } else {
      means[order[k]].resize(std::size_t(u.end - u.begin) * cam.width);
      job.render_rows(int(u.begin), int(u.end), stats, [&](int y, std::span<const glm::dvec3> m) {
        std::copy(m.begin(), m.end(),
                  means[order[k]].begin() + std::ptrdiff_t(y - int(u.begin)) * cam.width);
      });
    }
  }
  std::shuffle(order.begin(), order.end(), shuffle);
  FrameAssembler frame(cam.width, cam.height, a.light_blocks());
  for (const std::size_t i : order)
    if (units[i].kind == WorkUnit::Kind::kLight)
      frame.add_light(units[i], std::move(splats[i]));
    else
      frame.add_rows(units[i], means[i]);
  return frame.image();
}

void expect_same_bits(const Image& a, const Image& b) {
  ASSERT_EQ(a.width, b.width);
  ASSERT_EQ(a.height, b.height);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i)
    differ += std::memcmp(&a.pixels[i], &b.pixels[i], sizeof(glm::vec3)) != 0 ? 1 : 0;
  EXPECT_EQ(differ, 0u) << "pixels differ of " << a.pixels.size();
}

// The glass ball's caustic: the pilot gives light tracing the focused caustic and photons, the
// connections render the rest.
// A scene rendered at 2 spp by render() (planned by its pilot) and by units on two jobs.
struct TwoWays {
  RenderStats one, parts;
  Image single, units;
  std::size_t blocks = 0;
};

TwoWays render_two_ways(const char* scene, int width, int height) {
  Camera cam;
  const LoadedScene s = small_scene(scene, width, height, cam);
  RenderOptions o;
  o.samples = 2;
  TwoWays r;
  RenderPlan plan;
  r.single = render(s.world, cam, o, &r.one, {}, &plan);
  EXPECT_TRUE(plan.piloted);
  r.units = render_by_units(s.world, cam, o, r.parts, r.blocks);
  return r;
}

TEST(RenderJob, UnitsInAnyOrderOnTwoJobsMakeRendersImageWithLightTracingAndConnections) {
  const TwoWays r = render_two_ways("glass-ball-caustic.json", 40, 30);
  ASSERT_GT(r.one.light_splats, 0u);   // light tracing landed photons in view
  ASSERT_GT(r.one.caustic_paths, 0u);  // and connections found chains
  EXPECT_GT(r.blocks, 1u);
  expect_same_bits(r.units, r.single);
  EXPECT_EQ(r.parts.camera_samples, r.one.camera_samples);
  EXPECT_EQ(r.parts.caustic_paths, r.one.caustic_paths);
  EXPECT_EQ(r.parts.light_photons, r.one.light_photons);
}

// A glass plane with a bumpy normal map under a sphere light: the pilot splits the tiles between
// light tracing and MIS (connections and path-traced chains).
TEST(RenderJob, UnitsInAnyOrderOnTwoJobsMakeRendersImageUnderASphereLight) {
  const TwoWays r = render_two_ways("gaussian-glass-plane.json", 32, 24);
  ASSERT_GT(r.one.caustic_traced + r.one.caustic_paths, 0u);
  expect_same_bits(r.units, r.single);
  EXPECT_EQ(r.parts.caustic_traced, r.one.caustic_traced);
  EXPECT_EQ(r.parts.caustic_searches, r.one.caustic_searches);
}

}  // namespace
}  // namespace speclink
