// io/png_decoder.h: the 8-bit greyscale fast path decodes to the same pixels as
// cv::imdecode (the oracle) for every filter type, and hands every other or damaged file
// back (false), so ReadImageUnchanged keeps imread's verdict.
#include "dvio/io/png_decoder.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>
#include <vector>

namespace dvio {
namespace {

void PutBigEndian32(uint32_t v, std::vector<uint8_t>* out) {
  for (int s = 24; s >= 0; s -= 8) out->push_back(static_cast<uint8_t>(v >> s));
}

void PutChunk(const char* type, const std::vector<uint8_t>& body, std::vector<uint8_t>* out) {
  PutBigEndian32(static_cast<uint32_t>(body.size()), out);
  std::vector<uint8_t> tb(type, type + 4);
  tb.insert(tb.end(), body.begin(), body.end());
  out->insert(out->end(), tb.begin(), tb.end());
  PutBigEndian32(static_cast<uint32_t>(crc32(0, tb.data(), static_cast<uInt>(tb.size()))), out);
}

int Paeth(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  return pa <= pb && pa <= pc ? a : (pb <= pc ? b : c);
}

// A PNG file written here (independent of the decoder): row y filtered with filter
// `filter_of_row(y)`, the stream cut into IDAT chunks of `idat_size` bytes.
std::vector<uint8_t> WritePng(const cv::Mat& img, const std::function<int(int)>& filter_of_row, size_t idat_size,
                              int colour_type = 0, const char* extra_chunk = nullptr) {
  std::vector<uint8_t> raw;
  for (int y = 0; y < img.rows; ++y) {
    const int f = filter_of_row(y);
    raw.push_back(static_cast<uint8_t>(f));
    for (int x = 0; x < img.cols; ++x) {
      const int v = img.at<uint8_t>(y, x), a = x > 0 ? img.at<uint8_t>(y, x - 1) : 0,
                b = y > 0 ? img.at<uint8_t>(y - 1, x) : 0, c = x > 0 && y > 0 ? img.at<uint8_t>(y - 1, x - 1) : 0;
      const int pred = f == 0 ? 0 : f == 1 ? a : f == 2 ? b : f == 3 ? (a + b) / 2 : Paeth(a, b, c);
      raw.push_back(static_cast<uint8_t>(v - pred));
    }
  }
  uLongf n = compressBound(raw.size());
  std::vector<uint8_t> z(n);
  EXPECT_EQ(compress2(z.data(), &n, raw.data(), raw.size(), 6), Z_OK);
  z.resize(n);
  std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::vector<uint8_t> ihdr;
  PutBigEndian32(img.cols, &ihdr);
  PutBigEndian32(img.rows, &ihdr);
  ihdr.insert(ihdr.end(), {8, static_cast<uint8_t>(colour_type), 0, 0, 0});
  PutChunk("IHDR", ihdr, &png);
  if (extra_chunk) PutChunk(extra_chunk, {0, 0, 0, 1, 0, 0, 0, 1, 0}, &png);
  for (size_t i = 0; i < z.size(); i += idat_size) {
    PutChunk("IDAT", std::vector<uint8_t>(z.begin() + i, z.begin() + std::min(z.size(), i + idat_size)), &png);
  }
  PutChunk("IEND", {}, &png);
  return png;
}

cv::Mat NoiseImage(int w, int h, unsigned seed) {
  cv::Mat img(h, w, CV_8UC1);
  std::mt19937 rng(seed);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) img.at<uint8_t>(y, x) = static_cast<uint8_t>((x * 3 + y * 5) / 2 + rng() % 40);
  }
  return img;
}

cv::Mat Oracle(const std::vector<uint8_t>& png) { return cv::imdecode(png, cv::IMREAD_UNCHANGED); }

TEST(PngGreyDecoderTest, EveryFilterTypeMatchesImdecode) {
  // Odd widths exercise the SSE2 Sub kernel's scalar tail; 1-pixel images the edges.
  for (const cv::Size size : {cv::Size(752, 48), cv::Size(37, 21), cv::Size(1, 1), cv::Size(16, 3)}) {
    const cv::Mat img = NoiseImage(size.width, size.height, 7);
    for (int filter = 0; filter <= 5; ++filter) {  // 5: each row a different filter
      const auto of_row = [filter](int y) { return filter < 5 ? filter : y % 5; };
      const std::vector<uint8_t> png = WritePng(img, of_row, 1000);
      ASSERT_EQ(cv::norm(Oracle(png), img, cv::NORM_INF), 0.0);
      PngGreyDecoder decoder;
      cv::Mat out;
      ASSERT_TRUE(decoder.Decode(png.data(), png.size(), &out)) << size << " filter " << filter;
      EXPECT_EQ(out.type(), CV_8UC1);
      EXPECT_EQ(cv::norm(out, img, cv::NORM_INF), 0.0) << size << " filter " << filter;
    }
  }
}

TEST(PngGreyDecoderTest, OpenCvWrittenFilesMatchImread) {
  // What dvio synth writes (cv::imwrite defaults), and the strongest compression.
  const cv::Mat img = NoiseImage(752, 480, 3);
  for (int level : {1, 9}) {
    std::vector<uint8_t> png;
    ASSERT_TRUE(cv::imencode(".png", img, png, {cv::IMWRITE_PNG_COMPRESSION, level}));
    PngGreyDecoder decoder;
    cv::Mat out;
    ASSERT_TRUE(decoder.Decode(png.data(), png.size(), &out)) << "level " << level;
    EXPECT_EQ(cv::norm(out, Oracle(png), cv::NORM_INF), 0.0);
    // The output buffer is reused when the size matches, and the result stays right.
    const uint8_t* before = out.data;
    ASSERT_TRUE(decoder.Decode(png.data(), png.size(), &out));
    EXPECT_EQ(out.data, before);
    EXPECT_EQ(cv::norm(out, img, cv::NORM_INF), 0.0);
  }
}

TEST(PngGreyDecoderTest, OtherKindsAndDamageAreHandedBack) {
  const cv::Mat img = NoiseImage(64, 32, 5);
  const auto sub = [](int) { return 1; };
  const std::vector<uint8_t> good = WritePng(img, sub, 300);
  PngGreyDecoder decoder;
  cv::Mat out;
  ASSERT_TRUE(decoder.Decode(good.data(), good.size(), &out));
  // Every single-byte change (the signature, a chunk's CRC covers the rest) and every
  // truncation is handed back.
  for (size_t i = 0; i < good.size(); ++i) {
    std::vector<uint8_t> bad = good;
    bad[i] ^= 0x5a;
    EXPECT_FALSE(decoder.Decode(bad.data(), bad.size(), &out)) << "byte " << i;
  }
  for (size_t n = 0; n < good.size(); n += 7) EXPECT_FALSE(decoder.Decode(good.data(), n, &out)) << n;
  std::vector<uint8_t> trailing = good;
  trailing.push_back(0);
  EXPECT_FALSE(decoder.Decode(trailing.data(), trailing.size(), &out));
  // A transparency chunk (imread would add alpha) and an unknown filter type go to imread.
  const std::vector<uint8_t> trns = WritePng(img, sub, 300, 0, "tRNS");
  EXPECT_FALSE(decoder.Decode(trns.data(), trns.size(), &out));
  const std::vector<uint8_t> bad_filter = WritePng(img, [](int y) { return y == 3 ? 7 : 1; }, 300);
  EXPECT_FALSE(decoder.Decode(bad_filter.data(), bad_filter.size(), &out));
  // Colour, 16-bit: not this path.
  for (const int type : {CV_8UC3, CV_16UC1}) {
    cv::Mat other(8, 8, type, cv::Scalar::all(100));
    std::vector<uint8_t> png;
    ASSERT_TRUE(cv::imencode(".png", other, png));
    EXPECT_FALSE(decoder.Decode(png.data(), png.size(), &out));
  }
}

TEST(PngGreyDecoderTest, ReadImageUnchangedKeepsImreadsVerdict) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "dvio_png_decoder_test";
  std::filesystem::create_directories(dir);
  const cv::Mat grey = NoiseImage(40, 30, 9);
  cv::Mat colour;
  cv::merge(std::vector<cv::Mat>{grey, grey, grey}, colour);
  const std::string grey_path = (dir / "grey.png").string(), colour_path = (dir / "colour.png").string(),
                    bad_path = (dir / "bad.png").string();
  ASSERT_TRUE(cv::imwrite(grey_path, grey));
  ASSERT_TRUE(cv::imwrite(colour_path, colour));
  {
    std::ofstream(bad_path, std::ios::binary) << "\x89PNG\r\n\x1a\n not a png";
  }
  for (const std::string& p : {grey_path, colour_path, bad_path, (dir / "missing.png").string()}) {
    const cv::Mat a = ReadImageUnchanged(p), b = cv::imread(p, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(a.empty(), b.empty()) << p;
    if (b.empty()) continue;
    EXPECT_EQ(a.type(), b.type()) << p;
    EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0) << p;
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace dvio
