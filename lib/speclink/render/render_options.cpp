#include "speclink/render/render_options.h"

#include <stdexcept>
#include <string>

namespace speclink {

void RenderOptions::validate() const {
  if (samples < 1) throw std::invalid_argument("render: samples must be >= 1");
  if (camera_split < kAutoSplit || camera_split > kMaxSplit)
    throw std::invalid_argument("render: camera_split must be auto (0) or in 1.." +
                                std::to_string(kMaxSplit));
  if (max_depth < 0 || diffuse_bounces < 0)
    throw std::invalid_argument("render: depths must be >= 0");
  if (max_events < 1) throw std::invalid_argument("render: max_events must be >= 1");
  if (max_trials < 1) throw std::invalid_argument("render: max_trials must be >= 1");
  if (mis_paths < 1 || mis_paths > 1024)
    throw std::invalid_argument("render: mis_paths must be in 1..1024");
  if (environment_paths < 1 || environment_paths > 1024)
    throw std::invalid_argument("render: environment_paths must be in 1..1024");
  if (connect_seeds < 0 || warm_random_seeds < 0 || fresnel_seeds < 0)
    throw std::invalid_argument(
        "render: connect_seeds, warm_random_seeds and fresnel_seeds must be >= 0");
  if (focus_seeds < 0 || photon_seeds < 0 || photon_seeds > 1024)
    throw std::invalid_argument("render: focus_seeds must be >= 0, photon_seeds in 0..1024");
  if (!(photon_skip >= 0.0))
    throw std::invalid_argument("render: photon_skip must be >= 0 (infinity: off)");
  if (!(light_paths == kAutoLightPaths || (light_paths >= 0.0 && light_paths <= 1e6)))
    throw std::invalid_argument("render: light_paths must be auto (-1) or in 0..1e6");
  if (light_image_samples < 0 || light_image_samples > 65536)
    throw std::invalid_argument("render: light_image_samples must be in 0..65536");
  if (guide_photons < 0 || guide_resolution < 1 || guide_resolution > 1'000'000)
    throw std::invalid_argument("render: guide_photons must be >= 0, guide_resolution 1..1e6");
}

void RenderStats::add(const RenderStats& o) {
  camera_samples += o.camera_samples;
  split_samples += o.split_samples;
  through_split_pixels += o.through_split_pixels;
  diffuse_vertices += o.diffuse_vertices;
  caustic_searches += o.caustic_searches;
  caustic_solves += o.caustic_solves;
  caustic_paths += o.caustic_paths;
  caustic_skipped += o.caustic_skipped;
  caustic_capped += o.caustic_capped;
  caustic_traced += o.caustic_traced;
  caustic_focus += o.caustic_focus;
  caustic_photon_seeds += o.caustic_photon_seeds;
  caustic_missed += o.caustic_missed;
  rays += o.rays;
  solver_rays += o.solver_rays;
  light_photons += o.light_photons;
  light_splats += o.light_splats;
  light_image_solves += o.light_image_solves;
  light_image_splats += o.light_image_splats;
}

}  // namespace speclink
