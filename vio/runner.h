// The loop that feeds a SensorSource into a System (what `dvio run`, the bench and the
// bindings call): events in time order, IMU samples to System::AddImu, images to
// System::AddImage, then System::Finish.
#pragma once

#include <cstddef>
#include <functional>

#include "dvio/vio/sensor_source.h"
#include "dvio/vio/system.h"

namespace dvio {

struct RunLoopOptions {
  // Called after every image with (images done, images the source announced; 0 if unknown).
  std::function<void(size_t, size_t)> progress;
  // Polled before every event; true ends the input early (the run still finishes cleanly,
  // summary.message says so).
  std::function<bool()> stop_requested;
  // Called for every input item the source dropped (SensorSource::TakeSkipped), in order;
  // `dvio run` logs it (log.txt, stderr) and counts it in summary.yaml's skipped:.
  std::function<void(const SkippedItem&)> on_skip;
  // Real-time playback (`dvio run --realtime`): images are offered at their timestamps'
  // rate on the wall clock (the first image at once); an image whose time came while the
  // system was still busy with an earlier one is not processed (System::DropImage: a real-
  // time system cannot wait). IMU samples are always delivered. false: every image, as
  // fast as possible (offline, deterministic).
  bool realtime = false;
  // Real time: until the frontend is initialized (and for the image after the one that
  // initialized it), the playback clock restarts at every image instead (none dropped: the monocular initializer needs consecutive frames; DSO's
  // real-time playback does the same). false: drops from the first image.
  bool realtime_hold_initialization = true;
};

// What a run takes from its source before the System starts (dvio run and the Python
// dvio.run share it): in mode "vio" the source must have an IMU stream (std::invalid_argument
// naming the source otherwise) and its IMU calibration's noise densities and rate become
// options->backend.imu's (a calibration without densities keeps the options'); every other
// ImuParams field (the inflation factors, the scheme, gravity) stays the options'.
void ApplySourceCalibration(const SensorSource& source, SystemOptions* options);

// The allocator policy of SystemOptions::retain_freed_memory for this process (the caller
// decides; `dvio run` calls it before the System starts). With glibc: blocks up to
// kRetainMmapThresholdBytes come from the heap instead of their own mmap, and the heap's free
// top goes back to the kernel only above kRetainTrimThresholdBytes, so the buffers that come
// and go with keyframes (pyramids, the window BA's system, the backend's matrices) are reused
// instead of being unmapped and faulted in again page by page (a fault costs microseconds in
// a virtual machine). Peak memory is about the same; memory freed after the peak stays with
// the process. Returns false where it cannot be applied: another C library (nothing
// changed), or mallopt refused a setting (the trim threshold is then not set).
inline constexpr int kRetainMmapThresholdBytes = 32 << 20;  // glibc's largest (64-bit)
inline constexpr int kRetainTrimThresholdBytes = 1 << 30;
bool RetainFreedMemory();

// Runs the whole source through the system and returns System::Finish()'s summary.
RunSummary RunSource(SensorSource& source, System& system, const RunLoopOptions& options = {});

}  // namespace dvio
