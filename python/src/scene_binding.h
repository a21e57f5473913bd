// A loaded scene as the module holds it (speclink.Scene), shared by connect and render.
#pragma once

#include <string>

#include "speclink/scene/scene_file.h"

namespace speclink::python {

struct SceneHandle {
  std::string name;  // the scene file, or the name given with its JSON text (for messages)
  LoadedScene loaded;
};

}  // namespace speclink::python
