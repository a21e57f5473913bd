// libFuzzer target for speclink view's solve requests (apps/speclink/view/api.h): any body must
// either parse into a request within the limits (finite points, counts in range) or be refused
// with an ApiError 400; never crash, hang, allocate without bound or throw anything else.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "view/api.h"

namespace {

bool finite(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace speclink::view;
  static const Limits limits;
  static const Defaults defaults = [] {
    Defaults d;
    d.from = {0, 0, 0};
    d.to = {0, 0, 1};
    d.bounces = 2;
    d.seeds = 64;
    return d;
  }();
  const std::string_view body(reinterpret_cast<const char*>(data), size);
  try {
    const SolveRequest r = parse_solve_request(body, defaults, limits);
    const speclink::SearchOptions& o = r.options;
    if (!finite(r.from) || !finite(r.to)) std::abort();
    if (o.solve.trace.max_events < 1 || o.solve.trace.max_events > limits.max_bounces) std::abort();
    if (o.seeds < 1 || o.seeds > limits.max_seeds) std::abort();
    if (!(o.solve.tolerance > 0.0) || !(o.solve.tolerance <= 0.1)) std::abort();
    if (o.time_limit != limits.time_limit) std::abort();
  } catch (const ApiError& e) {
    if (e.status() != 400) std::abort();
  }
  return 0;
}
