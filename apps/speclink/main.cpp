// speclink: specular light paths through point clouds, meshes and analytic shapes.
#include <cstdio>
#include <exception>
#include <string_view>

#include "cli.h"
#include "speclink/io/pcl_module.h"

namespace {

struct Command {
  std::string_view name;
  int (*run)(speclink::cli::Args&);
  std::string_view summary;
};

constexpr Command kCommands[] = {
    {"info", speclink::cli::run_info,
     "summarize point cloud files (PLY, PCD, LAS, XYZ/CSV/PTS text, .conf)"},
    {"normals", speclink::cli::run_normals,
     "estimate normals and curvature (PCA / jet, auto scale), write PLY"},
    {"accuracy", speclink::cli::run_accuracy,
     "normal and curvature accuracy on analytic surfaces and raw scans (vs PCL)"},
    {"connect", speclink::cli::run_connect,
     "specular connections from a point to a target through mirrors and glass"},
    {"render", speclink::cli::run_render,
     "render the scene's camera view with caustics (OpenEXR + PNG)"},
    {"view", speclink::cli::run_view,
     "the connection solver live in a browser (127.0.0.1, three.js)"},
};

void print_usage(std::FILE* out) {
  std::fprintf(out, "usage: speclink COMMAND [options]\n\ncommands:\n");
  for (const Command& c : kCommands)
    std::fprintf(out, "  %-10s %.*s\n", c.name.data(), int(c.summary.size()), c.summary.data());
  std::fprintf(out, "\n'speclink COMMAND --help' shows a command's options.\n");
}

}  // namespace

int main(int argc, char** argv) {
  // Under mpirun only rank 0 speaks for the job: the others' standard output is silenced, and
  // the usage errors every rank meets alike are printed by rank 0 alone (any other error still by
  // the rank that meets it).
  const bool speaks = speclink::cli::launcher_rank() == 0;
  if (!speaks && !std::freopen("/dev/null", "w", stdout)) return 1;
  if (argc < 2) {
    print_usage(stderr);
    return 2;
  }
  const std::string_view name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    print_usage(stdout);
    return 0;
  }
  if (name == "--version") {
    // The PCL module is loaded on first use (speclink/io/pcl_module.h): say which one.
    std::printf("speclink 0.1.0\nPCL module: %s\n", speclink::pcl_module::location().c_str());
    return 0;
  }
  for (const Command& c : kCommands) {
    if (c.name != name) continue;
    // Errors go to stderr after what the command printed: flush stdout first, so that the
    // two stay in order when they share a file.
    try {
      speclink::cli::Args args({argv + 2, argv + argc});
      return c.run(args);
    } catch (const speclink::cli::UsageError& e) {
      std::fflush(stdout);
      if (speaks) std::fprintf(stderr, "speclink %s: %s\n", argv[1], e.what());
      return 2;
    } catch (const speclink::Error& e) {
      std::fflush(stdout);
      std::fprintf(stderr, "speclink %s: %s\n", argv[1], e.what());
      return 1;
    } catch (const std::bad_alloc&) {
      std::fflush(stdout);
      std::fprintf(stderr, "speclink %s: out of memory\n", argv[1]);
      return 1;
    } catch (const std::exception& e) {
      std::fflush(stdout);
      std::fprintf(stderr, "speclink %s: internal error: %s\n", argv[1], e.what());
      return 3;
    }
  }
  std::fprintf(stderr, "speclink: unknown command '%s'\n\n", argv[1]);
  print_usage(stderr);
  return 2;
}
