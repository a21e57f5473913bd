#include "view/server.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <string_view>
#include <utility>

#include <httplib.h>

#include "view/assets.h"

namespace speclink::view {
namespace {

constexpr const char* kJson = "application/json";

// libjs-three's files the page imports, by URL path, relative to ServerOptions::three_dir
// (OrbitControls imports ../../../build/three.module.js, so the URLs keep the package's layout).
constexpr std::pair<const char*, const char*> kThreeFiles[] = {
    {"/three/build/three.module.js", "build/three.module.js"},
    {"/three/examples/jsm/controls/OrbitControls.js", "examples/jsm/controls/OrbitControls.js"},
};

// httplib's route patterns are regular expressions: a path matched as itself.
std::string exact(std::string_view path) {
  std::string pattern;
  for (const char c : path) {
    if (c == '.') pattern += '\\';
    pattern += c;
  }
  return pattern;
}

std::string read_whole(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  if (!f)
    throw Error(p.string() +
                ": cannot read three.js (speclink view serves Debian's libjs-three: "
                "apt-get install libjs-three)");
  return {std::istreambuf_iterator<char>(f), {}};
}

// A solve slot of ServerOptions::max_solves, released when it goes out of scope.
class SolveSlot {
 public:
  SolveSlot(std::atomic<int>& active, int max) : active_(active) {
    held_ = active_.fetch_add(1) < max;
    if (!held_) active_.fetch_sub(1);
  }
  ~SolveSlot() {
    if (held_) active_.fetch_sub(1);
  }
  SolveSlot(const SolveSlot&) = delete;
  SolveSlot& operator=(const SolveSlot&) = delete;
  bool held() const { return held_; }

 private:
  std::atomic<int>& active_;
  bool held_ = false;
};

}  // namespace

struct Server::Impl {
  const World& world;
  ServerOptions options;
  httplib::Server http;
  std::map<std::string, std::string> three;  // URL path -> content
  std::string scene;                         // GET /api/scene, built once
  std::atomic<int> active_solves{0};
  int port = 0;

  Impl(const World& w, ServerOptions o) : world(w), options(std::move(o)) {}

  void error(httplib::Response& res, int status, std::string_view message) {
    res.status = status;
    res.set_content(error_json(message), kJson);
  }

  void routes() {
    for (const Asset& a : assets()) {
      const std::string path = a.path == "/index.html" ? "/" : std::string(a.path);
      const auto serve = [&a](const httplib::Request&, httplib::Response& res) {
        res.set_content(a.data.data(), a.data.size(), a.content_type.data());
      };
      http.Get(exact(path), serve);
      if (path == "/") http.Get(exact("/index.html"), serve);
    }
    for (const auto& [url, content] : three) {
      const std::string* body = &content;
      http.Get(exact(url), [body](const httplib::Request&, httplib::Response& res) {
        res.set_content(*body, "text/javascript");
      });
    }
    http.Get("/api/scene", [this](const httplib::Request&, httplib::Response& res) {
      res.set_content(scene, kJson);
    });
    http.Post("/api/solve", [this](const httplib::Request& req, httplib::Response& res) {
      // Other sites' pages cannot post JSON here without a CORS preflight, which is not
      // answered; a form or text/plain post is refused.
      // Media types are case-insensitive (RFC 9110 8.3.1): Application/JSON is JSON.
      std::string type = req.get_header_value("Content-Type");
      std::transform(type.begin(), type.end(), type.begin(),
                     [](unsigned char c) { return char(std::tolower(c)); });
      if (!type.starts_with("application/json"))
        return error(res, 415, "POST /api/solve takes Content-Type: application/json");
      SolveRequest request;
      try {
        request = parse_solve_request(req.body, options.defaults, options.limits);
      } catch (const ApiError& e) {
        return error(res, e.status(), e.what());
      }
      const SolveSlot slot(active_solves, options.max_solves);
      if (!slot.held())
        return error(res, 429,
                     "busy: " + std::to_string(options.max_solves) +
                         " solves are running; try again when one has finished");
      res.set_content(solve_json(world, request, options.limits), kJson);
    });
    // Requests for another host name are refused (a DNS-rebinding page that points its own
    // name at 127.0.0.1 cannot read the answers).
    http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      const std::string host = req.get_header_value("Host");
      // (append, not operator+: g++ 12's -Wrestrict misfires on "literal" + std::string)
      const std::string port_suffix = std::string(":").append(std::to_string(port));
      if (host == std::string("127.0.0.1").append(port_suffix) ||
          host == std::string("localhost").append(port_suffix))
        return httplib::Server::HandlerResponse::Unhandled;
      error(res, 403,
            std::string("unexpected Host '")
                .append(host)
                .append("': speclink view answers 127.0.0.1")
                .append(port_suffix)
                .append(" only"));
      return httplib::Server::HandlerResponse::Handled;
    });
    // Anything else (unknown paths, other methods, what httplib refuses itself: bodies over the
    // limit, malformed request lines) is answered with its status and a message.
    http.set_error_handler([this](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;
      const std::string what =
          res.status == 404 ? "no such page: " + req.path
          : res.status == 413
              ? "request body too large (at most " + std::to_string(options.max_body) + " bytes)"
              : "bad request";
      res.set_content(error_json(what), kJson);
    });
    http.set_exception_handler(
        [this](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
          std::string what = "internal error";
          try {
            std::rethrow_exception(ep);
          } catch (const std::exception& e) {
            what += std::string(": ") + e.what();
          } catch (...) {
          }
          error(res, 500, what);
        });
  }
};

Server::Server(const World& world, ServerOptions options)
    : impl_(std::make_unique<Impl>(world, std::move(options))) {
  Impl& m = *impl_;
  for (const auto& [url, file] : kThreeFiles) m.three[url] = read_whole(m.options.three_dir / file);
  m.scene = scene_json(world, m.options.scene_name, m.options.defaults, m.options.limits);
  const int threads = m.options.threads;
  m.http.new_task_queue = [threads] { return new httplib::ThreadPool(std::size_t(threads)); };
  m.http.set_payload_max_length(m.options.max_body);
  m.http.set_read_timeout(5, 0);
  m.http.set_write_timeout(5, 0);
  m.http.set_keep_alive_timeout(2);
  m.routes();
  // 127.0.0.1 only: the page runs solves for whoever can reach it.
  const char* host = "127.0.0.1";
  if (m.options.port == 0) {
    m.port = m.http.bind_to_any_port(host);
    if (m.port <= 0) throw Error(std::string("cannot bind ") + host + " to a free port");
  } else {
    if (!m.http.bind_to_port(host, m.options.port))
      throw Error(std::string("cannot bind ") + host + ":" + std::to_string(m.options.port) +
                  " (in use?)");
    m.port = m.options.port;
  }
}

Server::~Server() = default;

int Server::port() const { return impl_->port; }

void Server::run() { impl_->http.listen_after_bind(); }

void Server::stop() { impl_->http.stop(); }

}  // namespace speclink::view
