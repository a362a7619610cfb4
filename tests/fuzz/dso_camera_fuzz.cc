// libFuzzer target: DSO camera.txt and pcalib readers (io/rig_calibration.h) and the
// frontend's pcalib loader (frontend/photometric_calibration.h). Accepted output: finite
// positive intrinsics (input, and custom output), positive sizes, a finite non-decreasing response in [0, 255].
#include <sstream>

#include "dvio/frontend/photometric_calibration.h"
#include "dvio/io/rig_calibration.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text = dvio::fuzz::Text(data, size);
  dvio::fuzz::Try([&] {
    std::istringstream in(text);
    const dvio::DsoCameraFile f = dvio::LoadDsoCameraFile(in, "camera.txt");
    const auto& k = f.camera.intrinsics;
    dvio::fuzz::Require(k.allFinite() && k[0] > 0 && k[1] > 0, "intrinsics");
    dvio::fuzz::Require(f.camera.width >= 1 && f.camera.height >= 1, "input size");
    dvio::fuzz::Require(f.output_width >= 1 && f.output_height >= 1, "output size");
    const auto& o = f.output_intrinsics;
    dvio::fuzz::Require(f.output_mode != "custom" || (o.allFinite() && o[0] > 0 && o[1] > 0), "output intrinsics");
  });
  dvio::fuzz::Try([&] {
    std::istringstream in(text);
    const std::vector<double> g = dvio::LoadDsoPhotometricResponse(in, "pcalib.txt");
    for (size_t i = 0; i < g.size(); ++i) {
      dvio::fuzz::Require(std::isfinite(g[i]) && (i == 0 || g[i] >= g[i - 1]), "finite non-decreasing response");
    }
  });
  dvio::fuzz::Try([&] {
    std::istringstream in(text);
    const dvio::PhotometricCalibration c = dvio::PhotometricCalibration::LoadResponse(in, "pcalib.txt");
    const auto& g = c.inverse_response();
    for (size_t i = 0; i < g.size(); ++i) {
      dvio::fuzz::Require(std::isfinite(g[i]) && g[i] >= 0.0f && g[i] <= 255.0f && (i == 0 || g[i] >= g[i - 1]),
                          "rescaled response in [0, 255], non-decreasing");
    }
  });
  return 0;
}
