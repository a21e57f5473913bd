// speclink view --scene S.json [--port P]: the connection solver, live in a browser. Serves a page
// on 127.0.0.1 (view/server.h) that draws the scene and, as the start point or the target is
// dragged, the solutions of the same search as `speclink connect` with each iteration's path.
#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "cli.h"
#include "load_scene.h"
#include "view/server.h"

namespace speclink::cli {
namespace {

// {name}: the defaults, filled in by usage().
constexpr std::string_view kUsageTemplate =
    "usage: speclink view --scene S.json [--port P] [--from x,y,z] [--to x,y,z]\n"
    "                     [--time-limit S] [--quiet]\n"
    "  Serves a page on http://127.0.0.1:P/ (never another address) that draws the scene and\n"
    "  a start point and target; dragging either (or moving them by numbers) runs the search of\n"
    "  `speclink connect` and draws its solutions: vertices, normals, events, each iteration's\n"
    "  path (dimmed), residual and iterations per solution, the seeds that failed, the time.\n"
    "  Prints the page's address; Ctrl-C (or SIGTERM) stops it.\n"
    "  --port P        the port (default {port}: a free one)\n"
    "  --from x,y,z    the start point at first (default: the middle of the scene's floor)\n"
    "  --to x,y,z      the target at first (default: the first light's centre)\n"
    "  --time-limit S  seconds a solve may take, 0 < S <= 600 (default {time_limit}); past it\n"
    "                  no further seed starts and the answer says so\n"
    "  --quiet         leave out the scene summary\n";

std::string usage() {
  const view::Limits d;
  return fill(kUsageTemplate, {{"port", "0"}, {"time_limit", format_number(d.time_limit)}});
}

}  // namespace

int run_view(Args& args) {
  if (args.flag("--help") || args.flag("-h")) {
    std::fputs(usage().c_str(), stdout);
    return 0;
  }
  const bool quiet = args.flag("--quiet");
  const std::string scene_path = args.option("--scene");
  const std::string port = args.option("--port", "0");
  const std::string from = args.option("--from");
  const std::string to = args.option("--to");
  const std::string time_limit =
      args.option("--time-limit", format_number(view::Limits{}.time_limit));
  if (!args.positionals("view").empty())
    throw UsageError("unexpected argument (see speclink view --help)");
  if (scene_path.empty()) throw UsageError("--scene S.json is required\n" + usage());
  view::ServerOptions options;
  options.port = int(parse_int("--port", port, 0, 65535));
  options.limits.time_limit = parse_number_in("--time-limit", time_limit, 0.0, 600.0);
  if (!(options.limits.time_limit > 0.0))
    throw UsageError("--time-limit: '" + time_limit + "' is not in (0, 600]");
  const glm::dvec3 from_point = from.empty() ? glm::dvec3(0.0) : parse_point("--from", from);
  const glm::dvec3 to_point = to.empty() ? glm::dvec3(0.0) : parse_point("--to", to);

  // SIGINT and SIGTERM are taken by a thread of their own (blocked here, before the scene's and
  // the server's threads start, so that they inherit the mask): before the server exists it
  // ends the command, after it stops the server.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  std::atomic<view::Server*> running{nullptr};
  std::atomic<bool> done{false};
  std::thread waiter([&] {
    int signal = 0;
    sigwait(&stop_signals, &signal);
    if (done.load()) return;
    if (running.load() == nullptr) {
      std::fputs("speclink view: interrupted\n", stderr);
      std::_Exit(128 + signal);
    }
    // stop() takes effect once the server runs: repeated until run() has returned.
    while (!done.load()) {
      running.load()->stop();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  // Ends the waiter (before the server it stops goes), however this function is left.
  struct Join {
    std::thread& t;
    std::atomic<bool>& done;
    void finish() {
      if (!t.joinable()) return;
      done.store(true);
      pthread_kill(t.native_handle(), SIGTERM);
      t.join();
    }
    ~Join() { finish(); }
  } join{waiter, done};

  const LoadedScene loaded = load_scene_reporting(scene_path, quiet);
  const World& world = loaded.world;
  if (default_casters(world, TraceOptions{}).empty())
    throw Error(scene_path + ": no specular object (mirror or dielectric) to connect through");
  options.defaults = view::scene_defaults(world, kConnectSeeds);
  if (!from.empty()) options.defaults.from = from_point;
  if (!to.empty()) options.defaults.to = to_point;
  options.scene_name = std::filesystem::path(scene_path).filename().string();
  options.three_dir = SPECLINK_THREE_DIR;

  view::Server server(world, options);
  running.store(&server);
  std::printf("speclink view: %s on http://127.0.0.1:%d/ (Ctrl-C stops)\n",
              options.scene_name.c_str(), server.port());
  std::fflush(stdout);
  server.run();
  join.finish();
  std::printf("speclink view: stopped\n");
  return 0;
}

}  // namespace speclink::cli
