// A fast path for the images dvio reads most: 8-bit greyscale, non-interlaced PNG
// (PNG specification, ISO/IEC 15948:2003 / W3C PNG 2nd ed.: chunks sec. 5, zlib stream
// sec. 10, filters sec. 9). Decoding one 752x480 EuRoC-replay frame through cv::imread
// (libpng + zlib) costs ~2.3 ms of CPU: ~55 % inflate, ~25 % libpng's byte-serial
// "Sub" unfilter (the filter OpenCV's writer picks), the rest CRC/Adler and copies.
// Here the IDAT stream is inflated into a reused buffer, by libdeflate when the build found
// it (Debian libdeflate-dev; ~2.5x zlib's inflate speed, the same bytes) or else by zlib,
// and the filters are undone with 16-byte prefix sums (SSE2 on x86-64, scalar elsewhere).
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
#include <utility>
#include <vector>

namespace dvio {

class PngGreyDecoder {
 public:
  PngGreyDecoder();
  ~PngGreyDecoder();
  PngGreyDecoder(const PngGreyDecoder&) = delete;
  PngGreyDecoder& operator=(const PngGreyDecoder&) = delete;

  // Decodes `size` bytes of a PNG file into *out (CV_8UC1; reallocated only when its size
  // or type differs). False: not handled or not valid (see above), *out unspecified.
  bool Decode(const uint8_t* data, size_t size, cv::Mat* out);
  // Reads the file whole into a reused buffer, then Decode. False also when unreadable.
  bool DecodeFile(const std::string& path, cv::Mat* out);

 private:
  // The zlib stream of the IDAT payloads -> filtered_ (exactly `expected` bytes, Adler-32
  // checked, nothing after the stream).
  bool Inflate(const std::vector<std::pair<const uint8_t*, uint32_t>>& idat, size_t expected);

  std::vector<uint8_t> file_;      // the file's bytes
  std::vector<std::pair<const uint8_t*, uint32_t>> idat_chunks_;  // IDAT payloads in file_
  std::vector<uint8_t> idat_;      // the payloads joined (libdeflate, several chunks)
  std::vector<uint8_t> filtered_;  // inflated scanlines, a filter byte before each row
  void* deflate_ = nullptr;        // libdeflate_decompressor (when built with libdeflate)
};

// cv::imread(path, cv::IMREAD_UNCHANGED) with the fast path above first (empty Mat when
// undecodable, as imread; its exceptions pass through).
cv::Mat ReadImageUnchanged(const std::string& path);

}  // namespace dvio
