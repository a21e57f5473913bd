#include "speclink/core/enum_names.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

#include "speclink/cloud/local_fit.h"
#include "speclink/cloud/orientation.h"
#include "speclink/cloud/point_cloud.h"
#include "speclink/cloud/surface_samples.h"
#include "speclink/connect/solver.h"
#include "speclink/connect/tracer.h"
#include "speclink/geometry/material.h"
#include "speclink/io/cloud_io.h"
#include "speclink/render/render_options.h"

namespace speclink {
namespace {

// Every value of a table: a distinct name that reads back as the value, and a distinct value.
template <NamedEnum E>
void expect_round_trip(std::size_t count) {
  const auto& values = EnumNames<E>::kValues;
  EXPECT_EQ(values.size(), count);
  std::set<std::string> names;
  std::set<int> seen;
  for (const EnumName<E>& e : values) {
    EXPECT_FALSE(e.name.empty());
    EXPECT_TRUE(names.insert(std::string(e.name)).second) << e.name;
    EXPECT_TRUE(seen.insert(int(e.value)).second) << e.name;
    EXPECT_EQ(to_string(e.value), e.name);
    ASSERT_TRUE(parse_enum<E>(e.name).has_value()) << e.name;
    EXPECT_EQ(*parse_enum<E>(e.name), e.value);
  }
  // Every value from 0 to count - 1 is in the table (the enums are dense from 0).
  for (std::size_t i = 0; i < count; ++i) EXPECT_TRUE(seen.count(int(i))) << i;
  EXPECT_EQ(to_string(static_cast<E>(count)), "invalid");
  EXPECT_FALSE(parse_enum<E>("").has_value());
  EXPECT_FALSE(parse_enum<E>("invalid").has_value());
}

TEST(EnumNames, EveryTableRoundTrips) {
  expect_round_trip<SpecularEvent>(5);
  expect_round_trip<LossKind>(2);
  expect_round_trip<SolverKind>(2);
  expect_round_trip<SolveStatus>(7);
  expect_round_trip<Material::Kind>(3);
  expect_round_trip<CausticMethod>(4);
  expect_round_trip<ConnectEstimator>(2);
  expect_round_trip<Surface::Kind>(6);
  expect_round_trip<OrientOptions::Method>(6);
  expect_round_trip<EstimateStatus>(5);
  expect_round_trip<ScalarType>(8);
  expect_round_trip<Sensor::Kind>(3);
  expect_round_trip<PlyEncoding>(3);
}

TEST(EnumNames, NamesAsTheFilesAndTheCommandLineSpellThem) {
  EXPECT_EQ(to_string(SpecularEvent::kRefractIn), "refract-in");
  EXPECT_EQ(to_string(SolveStatus::kMaxIterations), "max_iterations");
  EXPECT_EQ(to_string(CausticMethod::kPathTrace), "path-trace");
  EXPECT_EQ(to_string(ScalarType::kFloat32), "float");
  EXPECT_EQ(to_string(PlyEncoding::kBinaryBigEndian), "binary_big_endian");
  EXPECT_EQ(parse_enum<Material::Kind>("dielectric"), Material::Kind::kDielectric);
  EXPECT_FALSE(parse_enum<Material::Kind>("Dielectric").has_value());  // case matters
  EXPECT_FALSE(parse_enum<Material::Kind>("dielectric ").has_value());
  // The sized PLY aliases read as the same types.
  EXPECT_EQ(parse_ply_type("float32"), ScalarType::kFloat32);
  EXPECT_EQ(parse_ply_type("uchar"), ScalarType::kUInt8);
  EXPECT_FALSE(parse_ply_type("float16").has_value());
}

TEST(EnumNames, ChoicesListTheNamesInTheTablesOrder) {
  EXPECT_EQ(enum_choices<SolverKind>(), "lm|gd");
  EXPECT_EQ(enum_choices<CausticMethod>(), "mis|connect|path-trace|none");
  EXPECT_EQ(enum_choices<ConnectEstimator>(", "), "biased, unbiased");
}

}  // namespace
}  // namespace speclink
