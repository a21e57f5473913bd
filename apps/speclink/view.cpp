// speclink view --scene S.json [--port P]: the connection solver, live in a browser. Serves a page
// on 127.0.0.1 (view/server.h) that draws the scene and, as the start point or the target is
// dragged, the solutions of the same search as `speclink connect` with each iteration's path.
#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <thread>

#include "cli.h"
#include "load_scene.h"
#include "option_table.h"
#include "view/server.h"

namespace speclink::cli {
namespace {

// The command's settings beside the server's.
struct CommandOptions {
  std::string scene;
  std::optional<glm::dvec3> from, to;
  bool quiet = false;
};

// Every option, once: name, help, parser and the field it sets, whose value there is the
// default the help states.
OptionTable option_table(view::ServerOptions& o, CommandOptions& c) {
  OptionTable t;
  t.text("--scene", "S.json", &c.scene, "the scene file (docs/scene-format.md)", true);
  t.integer("--port", "P", &o.port, 0, 65535, "the port (default {default}: a free one)");
  t.add(
      "--from", "x,y,z", "the start point at first (default: the middle of the scene's floor)",
      [&c](const std::string& s) { c.from = parse_position("--from", s); },
      [] { return std::string(); });
  t.add(
      "--to", "x,y,z", "the target at first (default: the first light's centre)",
      [&c](const std::string& s) { c.to = parse_position("--to", s); },
      [] { return std::string(); });
  t.add(
      "--time-limit", "S",
      "seconds a solve may take, 0 < S <= 600 (default {default}); past it no further seed "
      "starts and the answer says so",
      [&o](const std::string& s) {
        // parse_positive first: its message names (0, ...), as the range is open at 0.
        o.limits.time_limit = parse_positive("--time-limit", s);
        if (!(o.limits.time_limit <= 600.0))
          throw UsageError("--time-limit: '" + s + "' is not a number in (0, 600]");
      },
      [&o] { return format_number(o.limits.time_limit); });
  t.flag("--quiet", &c.quiet, "leave out the scene summary");
  return t;
}

std::string usage() {
  view::ServerOptions o;
  CommandOptions c;
  return option_table(o, c).usage(
      "view", "",
      "Serves a page on http://127.0.0.1:P/ (never another address) that draws the scene and a "
      "start point and target; dragging either (or moving them by numbers) runs the search of "
      "`speclink connect` and draws its solutions: vertices, normals, events, each iteration's "
      "path (dimmed), residual and iterations per solution, the seeds that failed, the time. "
      "Prints the page's address; Ctrl-C (or SIGTERM) stops it.");
}

}  // namespace

int run_view(Args& args) {
  if (args.flag("--help") || args.flag("-h")) {
    std::fputs(usage().c_str(), stdout);
    return 0;
  }
  view::ServerOptions options;
  CommandOptions command;
  option_table(options, command).parse(args);
  if (!args.positionals("view").empty())
    throw UsageError("unexpected argument (see speclink view --help)");
  if (command.scene.empty()) throw UsageError("--scene S.json is required\n" + usage());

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

  const LoadedScene loaded = load_scene_reporting(command.scene, command.quiet);
  const World& world = loaded.world;
  if (default_casters(world, TraceOptions{}).empty())
    throw Error(command.scene + ": no specular object (mirror or dielectric) to connect through");
  options.defaults = view::scene_defaults(world, kConnectSeeds);
  if (command.from) options.defaults.from = *command.from;
  if (command.to) options.defaults.to = *command.to;
  options.scene_name = std::filesystem::path(command.scene).filename().string();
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
