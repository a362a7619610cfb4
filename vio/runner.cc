#include "dvio/vio/runner.h"

#include "dvio/io/imu_params_io.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <chrono>
#include <optional>
#include <thread>
#include <stdexcept>
#include <string>

namespace dvio {

bool RetainFreedMemory() {
#if defined(__GLIBC__)
  // Setting either turns glibc's dynamic mmap threshold off (it would otherwise rise only
  // after the first large free, up to the same 32 MiB).
  return mallopt(M_MMAP_THRESHOLD, kRetainMmapThresholdBytes) == 1 &&
         mallopt(M_TRIM_THRESHOLD, kRetainTrimThresholdBytes) == 1;
#else
  return false;
#endif
}

void ApplySourceCalibration(const SensorSource& source, SystemOptions* options) {
  if (options->mode != "vio") return;
  if (!source.has_imu()) {
    throw std::invalid_argument(source.Description() + ": mode vio needs an IMU stream (imu0), none found");
  }
  if (const std::optional<ImuCalibration> imu = source.imu_calibration()) {
    if (imu->noise.gyro_noise_density > 0) {
      // The densities and rate only: the options' inflation factors, scheme, gravity and
      // the rest stay (a --config's `backend.imu.gyro_noise_inflation` is not overridden).
      const ImuParams from_source = ImuParamsFromNoise(imu->noise);
      ImuParams& p = options->backend.imu;
      p.gyro_noise_density = from_source.gyro_noise_density;
      p.accel_noise_density = from_source.accel_noise_density;
      p.gyro_random_walk = from_source.gyro_random_walk;
      p.accel_random_walk = from_source.accel_random_walk;
      p.rate_hz = from_source.rate_hz;
      p.Validate();
    }
  }
}

RunSummary RunSource(SensorSource& source, System& system, const RunLoopOptions& options) {
  SourceEvent event;
  size_t images = 0;
  // Items dropped while the source was opened come first.
  if (options.on_skip) {
    for (const SkippedItem& item : source.TakeSkipped()) options.on_skip(item);
  }
  bool stopped = false;
  // Real time: wall-clock time of the first image and its timestamp.
  using Clock = std::chrono::steady_clock;
  Clock::time_point wall0;
  int64_t t0_ns = 0;
  bool started = false;
  bool held = true;  // the previous image was processed before the frontend was initialized
  while (true) {
    if (options.stop_requested && options.stop_requested()) {
      stopped = true;
      break;
    }
    const bool more = source.Next(&event);
    if (options.on_skip) {
      for (const SkippedItem& item : source.TakeSkipped()) options.on_skip(item);
    }
    if (!more) break;
    if (event.kind == SourceEvent::Kind::kImu) {
      system.AddImu(event.imu);
      continue;
    }
    if (options.realtime) {
      if (!started || (options.realtime_hold_initialization && held)) {
        started = true;  // the clock (re)starts at this image
        wall0 = Clock::now();
        t0_ns = event.t_ns;
      } else {
        const Clock::time_point arrival = wall0 + std::chrono::nanoseconds(event.t_ns - t0_ns);
        if (Clock::now() > arrival) {  // it arrived while the previous image was processed
          system.DropImage(event.t_ns, event.origin);
          ++images;
          if (options.progress) options.progress(images, source.num_images());
          continue;
        }
        std::this_thread::sleep_until(arrival);
      }
    }
    held = !system.frontend().initialized();
    try {
      system.AddImage(event.t_ns, event.image, event.origin, event.read_ms);
    } catch (const std::exception& e) {
      // Every message names its input item (file:line), like the readers' own: a frame of
      // the wrong size or type is found only here.
      const std::string what = e.what();
      if (event.origin.empty() || what.find(event.origin) != std::string::npos) throw;
      throw std::runtime_error(event.origin + ": " + what);
    }
    ++images;
    if (options.progress) options.progress(images, source.num_images());
  }
  return system.Finish(stopped ? "stop requested after " + std::to_string(images) + " images" : "");
}

}  // namespace dvio
