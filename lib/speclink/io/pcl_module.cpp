#include "speclink/io/pcl_module.h"

#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <string>
#include <system_error>
#include <vector>

#include "speclink/core/error.h"

#ifndef SPECLINK_PCL_MODULE_NAME
#define SPECLINK_PCL_MODULE_NAME "libspeclink_pcl.so"
#endif

namespace speclink::pcl_module {
namespace {

using Entry = const Api* (*)();

struct Loaded {
  const Api* api = nullptr;
  std::string where;  // where it was loaded from
  std::string tried;  // where it was looked for, and why each failed
};

void add_reason(std::string& tried, const std::string& where, const std::string& why) {
  tried += (tried.empty() ? "" : "; ") + where + " (" + why + ")";
}

const Api* from_entry(void* symbol, const std::string& where, std::string& tried) {
  if (!symbol) return nullptr;
  const Api* a = reinterpret_cast<Entry>(symbol)();
  if (!a || a->version != kApiVersion || a->layout != kLayout) {
    add_reason(tried, where, "a module built from other sources (version or layout differs)");
    return nullptr;
  }
  return a;
}

const Api* open_module(const std::string& path, std::string& tried) {
  // RTLD_LOCAL: PCL's symbols stay out of the global scope; RTLD_NOW: a missing dependency
  // fails here, not at a later call.
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    const char* e = dlerror();
    add_reason(tried, path, e ? e : "dlopen failed");
    return nullptr;
  }
  dlerror();
  void* symbol = dlsym(handle, "speclink_pcl_module_v1");
  if (!symbol) {
    const char* e = dlerror();
    add_reason(tried, path, e ? e : "no speclink_pcl_module_v1 in it");
  }
  const Api* a = from_entry(symbol, path, tried);
  if (!a) dlclose(handle);
  return a;  // a loaded module stays open for the process's life
}

std::mutex& search_mutex() {
  static std::mutex m;
  return m;
}

std::vector<std::string>& search_paths() {
  static std::vector<std::string> paths;
  return paths;
}

Loaded load() {
  Loaded l;
  if (const Api* a =
          from_entry(dlsym(RTLD_DEFAULT, "speclink_pcl_module_v1"), "this process", l.tried))
    return {a, "linked into this program", {}};
  if (const char* env = std::getenv("SPECLINK_PCL_MODULE"); env && *env) {
    // The user's choice is the only place looked in.
    if ((l.api = open_module(env, l.tried)))
      l.where = env;
    else
      l.tried = "$SPECLINK_PCL_MODULE: " + l.tried;
    return l;
  }
  std::vector<std::string> candidates;
  {
    const std::lock_guard<std::mutex> lock(search_mutex());
    candidates = search_paths();
  }
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    // The install's BINDIR/../LIBDIR, and the build tree's bin/../lib (the same directory unless
    // LIBDIR is not "lib", e.g. lib/x86_64-linux-gnu under the prefix /usr).
    for (const char* relative : {SPECLINK_PCL_MODULE_RELATIVE, "../lib"}) {
      const std::string c =
          (exe.parent_path() / relative / SPECLINK_PCL_MODULE_NAME).lexically_normal().string();
      if (std::find(candidates.begin(), candidates.end(), c) == candidates.end())
        candidates.push_back(c);
    }
  }
  for (const std::string& c : candidates) {
    if (!std::filesystem::exists(c, ec)) {
      add_reason(l.tried, c, "no such file");
      continue;
    }
    if ((l.api = open_module(c, l.tried))) {
      l.where = c;
      return l;
    }
  }
  return l;
}

const Loaded& loaded_module() {
  static const Loaded loaded = load();
  return loaded;
}

}  // namespace

void add_search_path(std::string path) {
  const std::lock_guard<std::mutex> lock(search_mutex());
  search_paths().push_back(std::move(path));
}

std::string location() {
  const Loaded& loaded = loaded_module();
  return loaded.api ? loaded.where : "not found: looked in " + loaded.tried;
}

const Api& api(std::string_view purpose) {
  const Loaded& loaded = loaded_module();
  if (!loaded.api)
    throw Error(std::string(purpose) + " needs PCL, which speclink loads from its module " +
                SPECLINK_PCL_MODULE_NAME + ", and none could be loaded: looked in " + loaded.tried +
                "; set SPECLINK_PCL_MODULE to the module's path");
  return *loaded.api;
}

}  // namespace speclink::pcl_module
