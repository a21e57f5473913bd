// speclink view's HTTP server (cpp-httplib, kept to server.cpp): the page's own files (embedded in
// the binary at build time), three.js from Debian's libjs-three (read once at start), and the
// JSON API of view/api.h, on 127.0.0.1 only, answered by a thread pool.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "speclink/geometry/world.h"
#include "view/api.h"

namespace speclink::view {

struct ServerOptions {
  int port = 0;  // 0: a free port
  Limits limits;
  Defaults defaults;
  std::string scene_name;            // shown on the page
  std::filesystem::path three_dir;   // libjs-three's /usr/share/javascript/three
  int threads = 8;                   // requests answered at once
  int max_solves = 2;                // solves run at once; more are answered 429
  std::size_t max_body = 64 * 1024;  // bytes of a request body (413 beyond)
};

class Server {
 public:
  // Reads three.js (Error naming the file when it is missing) and binds 127.0.0.1:port (Error
  // when it cannot). The world must outlive the server.
  Server(const World& world, ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  int port() const;
  // Answers requests until stop() (from any thread).
  void run();
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace speclink::view
