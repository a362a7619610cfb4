// 8-bit greyscale PNG fast path (see png_decoder.h; PNG spec sec. 5 chunks, 9 filters, 10
// zlib).
#include "dvio/io/png_decoder.h"

#include <zlib.h>

#include <cstdio>
#include <cstring>
#include <memory>
#include <utility>
#include <opencv2/imgcodecs.hpp>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(DVIO_HAVE_LIBDEFLATE)
#include <libdeflate.h>
#endif

namespace dvio {
namespace {

constexpr uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
constexpr uint32_t kMaxSide = 1u << 16;  // larger images go to imread

uint32_t ReadBigEndian32(const uint8_t* p) {
  return (static_cast<uint32_t>(p[0]) << 24) | (static_cast<uint32_t>(p[1]) << 16) |
         (static_cast<uint32_t>(p[2]) << 8) | static_cast<uint32_t>(p[3]);
}

bool TypeIs(const uint8_t* type, const char* name) { return std::memcmp(type, name, 4) == 0; }

// Ancillary chunks that do not change the decoded pixels of IMREAD_UNCHANGED (text, time,
// physical pixel size); any other chunk (tRNS, gAMA, sBIT, iCCP, ...) goes to imread.
bool HarmlessAncillary(const uint8_t* type) {
  return TypeIs(type, "tEXt") || TypeIs(type, "zTXt") || TypeIs(type, "iTXt") || TypeIs(type, "tIME") ||
         TypeIs(type, "pHYs");
}

// Filter type 1 (Sub, bytes per pixel 1): out[x] = in[x] + out[x - 1], a running byte sum.
void UnfilterSub(const uint8_t* in, uint8_t* out, int w) {
  int x = 0;
#if defined(__SSE2__)
  __m128i carry = _mm_setzero_si128();  // the previous output byte in every lane
  for (; x + 16 <= w; x += 16) {
    __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(in + x));
    // Prefix sum within the 16 bytes (mod 256), then the carry from the block before.
    v = _mm_add_epi8(v, _mm_slli_si128(v, 1));
    v = _mm_add_epi8(v, _mm_slli_si128(v, 2));
    v = _mm_add_epi8(v, _mm_slli_si128(v, 4));
    v = _mm_add_epi8(v, _mm_slli_si128(v, 8));
    v = _mm_add_epi8(v, carry);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + x), v);
    __m128i last = _mm_srli_si128(v, 15);
    last = _mm_unpacklo_epi8(last, last);
    last = _mm_unpacklo_epi16(last, last);
    carry = _mm_shuffle_epi32(last, 0);
  }
#endif
  uint8_t left = x > 0 ? out[x - 1] : 0;
  for (; x < w; ++x) left = out[x] = static_cast<uint8_t>(in[x] + left);
}

int PaethPredictor(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

// Undoes one scanline's filter (bytes per pixel 1); `prev` is the previous output row
// (nullptr for the first row: zeros). False for an unknown filter type.
bool Unfilter(uint8_t type, const uint8_t* in, const uint8_t* prev, uint8_t* out, int w) {
  switch (type) {
    case 0: std::memcpy(out, in, w); return true;
    case 1: UnfilterSub(in, out, w); return true;
    case 2:
      if (!prev) {
        std::memcpy(out, in, w);
      } else {
        for (int x = 0; x < w; ++x) out[x] = static_cast<uint8_t>(in[x] + prev[x]);
      }
      return true;
    case 3:
      for (int x = 0; x < w; ++x) {
        const int a = x > 0 ? out[x - 1] : 0, b = prev ? prev[x] : 0;
        out[x] = static_cast<uint8_t>(in[x] + ((a + b) >> 1));
      }
      return true;
    case 4:
      for (int x = 0; x < w; ++x) {
        const int a = x > 0 ? out[x - 1] : 0, b = prev ? prev[x] : 0, c = prev && x > 0 ? prev[x - 1] : 0;
        out[x] = static_cast<uint8_t>(in[x] + PaethPredictor(a, b, c));
      }
      return true;
    default: return false;
  }
}

#if !defined(DVIO_HAVE_LIBDEFLATE)
struct InflateEnd {
  void operator()(z_stream* z) const {
    inflateEnd(z);
    delete z;
  }
};
#endif

// CRC-32 of a chunk's type and data (PNG's, the same polynomial as zlib's crc32):
// libdeflate's folding implementation when the build has it (zlib's crc32_z took ~0.4 % of
// a vio run), zlib's otherwise.
uint32_t ChunkCrc(const uint8_t* p, size_t n) {
#if defined(DVIO_HAVE_LIBDEFLATE)
  return libdeflate_crc32(0, p, n);
#else
  return static_cast<uint32_t>(crc32(crc32(0L, Z_NULL, 0), p, static_cast<uInt>(n)));
#endif
}

}  // namespace

PngGreyDecoder::PngGreyDecoder() = default;
PngGreyDecoder::~PngGreyDecoder() {
#if defined(DVIO_HAVE_LIBDEFLATE)
  if (deflate_) libdeflate_free_decompressor(static_cast<libdeflate_decompressor*>(deflate_));
#endif
}

bool PngGreyDecoder::Inflate(const std::vector<std::pair<const uint8_t*, uint32_t>>& idat, size_t expected) {
  if (filtered_.size() < expected) filtered_.resize(expected);
#if defined(DVIO_HAVE_LIBDEFLATE)
  // Whole-buffer inflate (libdeflate: ~2.5x zlib's speed here), the IDAT payloads joined.
  const uint8_t* in = idat.front().first;
  size_t in_size = idat.front().second;
  if (idat.size() > 1) {
    idat_.clear();
    for (const auto& [p, n] : idat) idat_.insert(idat_.end(), p, p + n);
    in = idat_.data();
    in_size = idat_.size();
  }
  if (!deflate_) deflate_ = libdeflate_alloc_decompressor();
  if (!deflate_) return false;
  size_t used = 0, produced = 0;
  const libdeflate_result rc = libdeflate_zlib_decompress_ex(static_cast<libdeflate_decompressor*>(deflate_), in,
                                                             in_size, filtered_.data(), expected, &used, &produced);
  // Success checks the Adler-32; the stream must fill the image exactly and end the data.
  return rc == LIBDEFLATE_SUCCESS && used == in_size && produced == expected;
#else
  std::unique_ptr<z_stream, InflateEnd> z(new z_stream{});
  if (inflateInit(z.get()) != Z_OK) {
    delete z.release();
    return false;
  }
  z->next_out = filtered_.data();
  z->avail_out = static_cast<uInt>(expected);
  bool stream_end = false;
  for (const auto& [p, n] : idat) {
    if (stream_end) {
      if (n > 0) return false;  // data after the zlib stream's end
      continue;
    }
    z->next_in = const_cast<Bytef*>(p);
    z->avail_in = n;
    const int rc = inflate(z.get(), Z_NO_FLUSH);
    if (rc == Z_STREAM_END) {
      stream_end = true;
      if (z->avail_in != 0) return false;
    } else if (rc != Z_OK && !(rc == Z_BUF_ERROR && n == 0)) {
      return false;  // corrupt stream, bad Adler-32, or more pixels than the header says
    }
  }
  return stream_end && z->total_out == expected;
#endif
}

bool PngGreyDecoder::Decode(const uint8_t* data, size_t size, cv::Mat* out) {
  if (size < 8 + 25 || std::memcmp(data, kSignature, 8) != 0) return false;
  size_t pos = 8;
  uint32_t width = 0, height = 0;
  bool have_header = false, ended = false, idat_done = false;
  std::vector<std::pair<const uint8_t*, uint32_t>>& idat = idat_chunks_;
  idat.clear();
  while (pos < size) {
    if (ended) return false;  // bytes after IEND
    if (size - pos < 12) return false;
    const uint32_t length = ReadBigEndian32(data + pos);
    const uint8_t* type = data + pos + 4;
    if (length > 0x7fffffffu || size - pos - 12 < length) return false;
    const uint8_t* body = data + pos + 8;
    const uint32_t crc = ReadBigEndian32(body + length);
    if (ChunkCrc(type, length + 4) != crc) return false;
    pos += 12 + static_cast<size_t>(length);
    if (!have_header) {
      // IHDR first: width, height, bit depth 8, colour type 0 (grey), compression 0,
      // filter method 0, no interlace.
      if (!TypeIs(type, "IHDR") || length != 13) return false;
      width = ReadBigEndian32(body);
      height = ReadBigEndian32(body + 4);
      if (width == 0 || height == 0 || width > kMaxSide || height > kMaxSide) return false;
      if (body[8] != 8 || body[9] != 0 || body[10] != 0 || body[11] != 0 || body[12] != 0) return false;
      have_header = true;
      continue;
    }
    if (TypeIs(type, "IDAT")) {
      if (idat_done) return false;  // IDAT chunks must be consecutive
      idat.emplace_back(body, length);
      continue;
    }
    if (!idat.empty()) idat_done = true;
    if (TypeIs(type, "IEND")) {
      if (length != 0) return false;
      ended = true;
      continue;
    }
    if (!HarmlessAncillary(type)) return false;
  }
  if (!ended || idat.empty()) return false;
  const size_t expected = static_cast<size_t>(height) * (width + 1);
  if (!Inflate(idat, expected)) return false;
  if (out->rows != static_cast<int>(height) || out->cols != static_cast<int>(width) || out->type() != CV_8UC1 ||
      !out->isContinuous()) {
    out->create(static_cast<int>(height), static_cast<int>(width), CV_8UC1);
  }
  const int w = static_cast<int>(width);
  for (int y = 0; y < static_cast<int>(height); ++y) {
    const uint8_t* row = filtered_.data() + static_cast<size_t>(y) * (width + 1);
    if (!Unfilter(row[0], row + 1, y > 0 ? out->ptr<uint8_t>(y - 1) : nullptr, out->ptr<uint8_t>(y), w)) {
      return false;
    }
  }
  return true;
}

bool PngGreyDecoder::DecodeFile(const std::string& path, cv::Mat* out) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f || std::fseek(f.get(), 0, SEEK_END) != 0) return false;
  const long size = std::ftell(f.get());
  if (size <= 0 || std::fseek(f.get(), 0, SEEK_SET) != 0) return false;
  file_.resize(static_cast<size_t>(size));
  if (std::fread(file_.data(), 1, file_.size(), f.get()) != file_.size()) return false;
  return Decode(file_.data(), file_.size(), out);
}

cv::Mat ReadImageUnchanged(const std::string& path) {
  thread_local PngGreyDecoder decoder;  // its buffers are reused frame to frame
  cv::Mat image;
  if (decoder.DecodeFile(path, &image)) return image;
  return cv::imread(path, cv::IMREAD_UNCHANGED);
}

}  // namespace dvio
