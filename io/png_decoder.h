// A fast path for the images dvio reads most: 8-bit greyscale, non-interlaced PNG
// (PNG specification, ISO/IEC 15948:2003 / W3C PNG 2nd ed.: chunks sec. 5, zlib stream
// sec. 10, filters sec. 9). Decoding one 752x480 EuRoC-replay frame through cv::imread
// (libpng + zlib) costs ~2.3 ms of CPU: ~55 % inflate, ~25 % libpng's byte-serial
// "Sub" unfilter (the filter OpenCV's writer picks), the rest CRC/Adler and copies.
// Here the IDAT stream is inflated by zlib into a reused buffer and the filters are undone
// with 16-byte prefix sums (SSE2 on x86-64, scalar elsewhere).
//
// It is only a fast path: any other PNG kind (colour, palette, 16-bit, interlaced, a
// transparency or gamma chunk) or any defect (bad signature, CRC, zlib stream, Adler-32,
// length, filter type, trailing data) returns false without a message, and the caller
// decodes the file with cv::imread as before, so what is accepted and what is reported as
// undecodable stays imread's verdict. Every chunk's CRC and the zlib Adler-32 are
// checked, so a file decoded here is one libpng decodes to the same pixels (tested).
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace dvio {

class PngGreyDecoder {
 public:
  // Decodes `size` bytes of a PNG file into *out (CV_8UC1; reallocated only when its size
  // or type differs). False: not handled or not valid (see above), *out unspecified.
  bool Decode(const uint8_t* data, size_t size, cv::Mat* out);
  // Reads the file whole into a reused buffer, then Decode. False also when unreadable.
  bool DecodeFile(const std::string& path, cv::Mat* out);

 private:
  std::vector<uint8_t> file_;      // the file's bytes
  std::vector<uint8_t> idat_;      // the concatenated IDAT payloads
  std::vector<uint8_t> filtered_;  // inflated scanlines, a filter byte before each row
};

// cv::imread(path, cv::IMREAD_UNCHANGED) with the fast path above first (empty Mat when
// undecodable, as imread; its exceptions pass through).
cv::Mat ReadImageUnchanged(const std::string& path);

}  // namespace dvio
