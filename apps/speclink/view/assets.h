// The page's own files (view/www/), embedded in the binary at build time (view/embed.cmake
// writes assets.cpp): the only files speclink view serves besides three.js.
#pragma once

#include <span>
#include <string_view>

namespace speclink::view {

struct Asset {
  std::string_view path;  // URL path, "/index.html"
  std::string_view content_type;
  std::string_view data;
};

std::span<const Asset> assets();

}  // namespace speclink::view
