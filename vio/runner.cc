#include "dvio/vio/runner.h"

namespace dvio {

RunSummary RunSource(SensorSource& source, System& system, const RunLoopOptions& options) {
  SourceEvent event;
  size_t images = 0;
  bool stopped = false;
  while (true) {
    if (options.stop_requested && options.stop_requested()) {
      stopped = true;
      break;
    }
    if (!source.Next(&event)) break;
    if (event.kind == SourceEvent::Kind::kImu) {
      system.AddImu(event.imu);
      continue;
    }
    system.AddImage(event.t_ns, event.image, event.origin, event.read_ms);
    ++images;
    if (options.progress) options.progress(images, source.num_images());
  }
  return system.Finish(stopped ? "stop requested after " + std::to_string(images) + " images" : "");
}

}  // namespace dvio
