// The layer rule of docs/architecture.md, checked against the includes of lib/speclink: the order
// of the areas and the stated exceptions are read from the page, so that adding an area (or an
// exception) is one line there. Also where third-party and private headers may be included.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test_paths.h"

namespace speclink {
namespace {

namespace fs = std::filesystem;

fs::path lib_dir() { return test::source_dir() / "lib" / "speclink"; }
fs::path doc_path() { return test::source_dir() / "docs" / "architecture.md"; }

std::string read_text(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

struct Include {
  std::string file;  // relative to lib/speclink, e.g. "io/ply.cpp"
  int line = 0;
  std::string target;  // what it includes: "cloud/point_cloud.h", or "<pcl/io.h>"
};

// Every #include of every source and header under lib/speclink.
std::vector<Include> includes() {
  std::vector<Include> out;
  const std::regex own(R"re(^\s*#\s*include\s*"speclink/([^"]+)")re");
  const std::regex system(R"re(^\s*#\s*include\s*<([^>]+)>)re");
  for (const auto& entry : fs::recursive_directory_iterator(lib_dir())) {
    const std::string ext = entry.path().extension().string();
    if (!entry.is_regular_file() || (ext != ".h" && ext != ".cpp")) continue;
    const std::string file = fs::relative(entry.path(), lib_dir()).generic_string();
    std::istringstream text(read_text(entry.path()));
    std::string line;
    std::smatch m;
    for (int n = 1; std::getline(text, line); ++n) {
      if (std::regex_search(line, m, own)) out.push_back({file, n, m[1]});
      if (std::regex_search(line, m, system)) {
        std::string target(1, '<');  // appended piecewise: g++ 12 warns falsely (-Wrestrict)
        target += m[1].str();
        target += '>';
        out.push_back({file, n, target});
      }
    }
  }
  return out;
}

std::string stem(const std::string& path) { return path.substr(0, path.rfind('.')); }
std::string area_dir(const std::string& path) { return path.substr(0, path.find('/')); }

// The page's rule: the areas in order, each level one area or several side by side ("a | b"),
// and the exceptions (files -> header).
struct Rule {
  std::vector<std::vector<std::string>> levels;
  std::vector<std::pair<std::string, std::string>> exceptions;

  // The area of a file: the file itself if it is named in the list, else its directory; and
  // an area's level, or levels.size() if it is in none.
  std::string area(const std::string& path) const {
    for (const auto& level : levels)
      if (std::find(level.begin(), level.end(), stem(path)) != level.end()) return stem(path);
    return area_dir(path);
  }
  std::size_t level(const std::string& area_name) const {
    for (std::size_t k = 0; k < levels.size(); ++k)
      if (std::find(levels[k].begin(), levels[k].end(), area_name) != levels[k].end()) return k;
    return levels.size();
  }
  // Whether the rule lets `file` include `target`: its own area, or a level before its own.
  bool allows(const std::string& file, const std::string& target) const {
    const std::string from = area(file), to = area(target);
    return from == to || level(to) < level(from);
  }
  // The exception allowing `file` to include `target`, or -1.
  int exception(const std::string& file, const std::string& target) const {
    for (std::size_t k = 0; k < exceptions.size(); ++k) {
      const auto& [who, what] = exceptions[k];
      if ((who == stem(file) || who == area_dir(file)) && what == target) return int(k);
    }
    return -1;
  }
};

Rule read_rule() {
  Rule rule;
  std::istringstream text(read_text(doc_path()));
  std::string line;
  const std::regex order(R"(Layer rule: `([^`]+)`)");
  const std::regex exception(R"(^- `([^`]+)` includes `([^`]+)`)");
  std::smatch m;
  while (std::getline(text, line)) {
    if (std::regex_search(line, m, order)) {
      auto trim = [](std::string t) {
        t.erase(0, t.find_first_not_of(' '));
        t.erase(t.find_last_not_of(' ') + 1);
        return t;
      };
      std::istringstream list(m[1].str());
      std::string level;
      while (std::getline(list, level, '<')) {
        std::istringstream side_by_side(level);
        std::string area;
        rule.levels.emplace_back();
        while (std::getline(side_by_side, area, '|')) rule.levels.back().push_back(trim(area));
      }
    } else if (std::regex_search(line, m, exception)) {
      rule.exceptions.emplace_back(m[1], m[2]);
    }
  }
  return rule;
}

TEST(Architecture, IncludesFollowTheLayerRule) {
  const Rule rule = read_rule();
  ASSERT_GE(rule.levels.size(), 2u)
      << doc_path() << " has no line \"Layer rule: `core < io < ...`\"";
  // Every area of lib/speclink is in the list.
  for (const auto& entry : fs::directory_iterator(lib_dir())) {
    if (!entry.is_directory()) continue;
    const std::string area = entry.path().filename().string();
    EXPECT_LT(rule.level(area), rule.levels.size())
        << "lib/speclink/" << area << " is not in the layer rule of " << doc_path();
  }
  std::vector<int> used(rule.exceptions.size(), 0);
  std::size_t checked = 0;
  for (const Include& inc : includes()) {
    if (inc.target.starts_with("<")) continue;
    ++checked;
    if (rule.allows(inc.file, inc.target)) continue;
    const int k = rule.exception(inc.file, inc.target);
    if (k >= 0) {
      ++used[std::size_t(k)];
      continue;
    }
    ADD_FAILURE() << "lib/speclink/" << inc.file << ":" << inc.line << " includes " << inc.target
                  << ", not of a layer before its own (" << doc_path() << ", \"Layer rule\")";
  }
  EXPECT_GT(checked, 100u);  // the includes were found
  for (std::size_t k = 0; k < used.size(); ++k)
    EXPECT_GT(used[k], 0) << "the exception \"" << rule.exceptions[k].first << " includes "
                          << rule.exceptions[k].second << "\" of " << doc_path()
                          << " is not needed any more: remove it";
}

// Third-party headers where docs/architecture.md puts them (PCL only in its module,
// lib/pcl_module/, outside the library's sources; Embree, FLANN, nlohmann, OpenEXR and libpng stay
// behind their files or area; MPI stays out of the library), and the private headers of the splat
// sources (geometry/splat_layout.h) and of the PLY sources (io/ply_header.h).
TEST(Architecture, HeavyAndPrivateHeadersStayInTheirFiles) {
  struct Confined {
    std::string prefix;                // what is included, e.g. "<pcl/"
    std::vector<std::string> allowed;  // files, or areas (ending in '/')
  };
  const std::vector<Confined> rules = {
      {"<pcl/", {}},  // lib/pcl_module/speclink_pcl.cpp, loaded on first use
      {"<flann/", {"cloud/kd_tree.cpp"}},
      {"<embree3/", {"geometry/"}},
      {"<nlohmann/", {"scene/"}},
      {"<png.h>", {"render/image.cpp", "io/texture.cpp"}},
      {"<Imf", {"render/image.cpp", "io/texture.cpp"}},
      {"<Imath", {"render/image.cpp", "io/texture.cpp"}},
      {"<OpenEXR/", {"render/image.cpp", "io/texture.cpp"}},
      {"<mpi.h>", {}},  // the library is MPI-free: apps/speclink/render_mpi.cpp holds MPI
      {"geometry/splat_layout.h",
       {"geometry/splat_build.cpp", "geometry/splat_inspect.cpp", "geometry/splat_shading.cpp",
        "geometry/splat_traversal.cpp"}},
      {"io/ply_header.h", {"io/ply.cpp", "io/ply_header.cpp", "io/ply_write.cpp"}},
  };
  for (const Include& inc : includes()) {
    for (const Confined& c : rules) {
      if (!inc.target.starts_with(c.prefix)) continue;
      const bool ok = std::any_of(c.allowed.begin(), c.allowed.end(), [&](const std::string& a) {
        return a.back() == '/' ? inc.file.starts_with(a) : inc.file == a;
      });
      EXPECT_TRUE(ok) << "lib/speclink/" << inc.file << ":" << inc.line << " includes "
                      << inc.target
                      << ", which only these may: " << ::testing::PrintToString(c.allowed);
    }
  }
}

}  // namespace
}  // namespace speclink
