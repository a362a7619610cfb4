// EuRoC ASL reader: the two real excerpts, time-ordered iteration, and bad folders.
#include "dvio/io/euroc_dataset.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace dvio {
namespace {

TEST(EurocDataset, ReadsV101HeadLazily) {
  DVIO_REQUIRE_DATA(path, "euroc/V1_01_easy_head");
  const EurocDataset ds(path);
  ASSERT_EQ(ds.CameraNames(), std::vector<std::string>{"cam0"});
  ASSERT_EQ(ds.Images().size(), 95u);
  EXPECT_EQ(ds.Images()[0].t_ns, 1403715273262142976LL);
  EXPECT_GT(ds.imu().size(), 29000u);
  EXPECT_FALSE(ds.ground_truth().has_value());  // no GT folder in this excerpt
  ASSERT_TRUE(ds.rig().has_value());
  EXPECT_EQ(ds.rig()->Camera("cam0").width, 752);
  EXPECT_TRUE(ds.rig()->imu.has_value());
  const cv::Mat image = ds.LoadImage(94);
  EXPECT_EQ(image.cols, 752);
  EXPECT_EQ(image.rows, 480);
  EXPECT_EQ(image.type(), CV_8UC1);
  // Time-ordered stream over the 4.7 s of images and the whole IMU.
  EurocEventStream stream(ds, "cam0", /*decode_images=*/false);
  SensorEvent e;
  int64_t last = -1;
  size_t n_imu = 0, n_img = 0;
  int imu_before_first_image = -1;
  while (stream.Next(&e)) {
    ASSERT_GE(e.t_ns, last);
    last = e.t_ns;
    if (e.kind == SensorEvent::Kind::kImu) {
      ++n_imu;
    } else {
      if (n_img == 0) imu_before_first_image = static_cast<int>(n_imu);
      ++n_img;
    }
  }
  EXPECT_EQ(n_img, 95u);
  EXPECT_EQ(n_imu, ds.imu().size());
  EXPECT_EQ(imu_before_first_image, 1);  // the IMU sample at the first frame's time comes first
}

TEST(EurocDataset, ReadsV102ExcerptWithGt0) {
  DVIO_REQUIRE_DATA(path, "euroc/V1_02_medium_imu_excerpt");
  const EurocDataset ds(path + "/mav0");
  EXPECT_TRUE(ds.CameraNames().empty());
  EXPECT_FALSE(ds.rig().has_value());
  ASSERT_TRUE(ds.ground_truth().has_value());
  EXPECT_TRUE(ds.ground_truth()->HasVelocityAndBiases());
  EXPECT_GT(ds.imu().size(), 7900u);
  EurocOptions need_images;
  need_images.require_images = true;
  EXPECT_THROW(EurocDataset(path, need_images), ParseError);
}

// A tiny synthetic ASL folder: 3 frames, 10 IMU samples.
class FakeSequence : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string imu = "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n";
    for (int i = 0; i < 10; ++i) imu += std::to_string(1000 + 10 * i) + ",0,0,0,0,0,9.81\n";
    dir_.Write("seq/mav0/imu0/data.csv", imu);
    std::filesystem::create_directories(dir_.Path("seq/mav0/cam0/data"));
    for (int t : {1005, 1035, 1065}) {
      cv::imwrite(dir_.Path("seq/mav0/cam0/data/" + std::to_string(t) + ".png"), cv::Mat(4, 6, CV_8UC1, cv::Scalar(t % 256)));
    }
  }
  std::string WriteCsv(const std::string& rows) { return dir_.Write("seq/mav0/cam0/data.csv", "#timestamp [ns],filename\n" + rows); }
  testing::TempDir dir_;
};

TEST_F(FakeSequence, StreamsImuAndImagesInOrder) {
  WriteCsv("1005,1005.png\n1035,1035.png\n1065,1065.png\n");
  const EurocDataset ds(dir_.Path("seq"));
  EurocEventStream stream(ds);
  SensorEvent e;
  std::string order;
  while (stream.Next(&e)) {
    order += e.kind == SensorEvent::Kind::kImu ? "i" : "C";
    if (e.kind == SensorEvent::Kind::kImage) {
      EXPECT_EQ(e.pixels.at<uint8_t>(0, 0), e.t_ns % 256);
    }
  }
  EXPECT_EQ(order, "iCiiiCiiiCiii");
}

TEST_F(FakeSequence, MissingListedImageErrorOrLoggedSkip) {
  WriteCsv("1005,1005.png\n1035,gone.png\n1065,1065.png\n");
  DVIO_EXPECT_THROW_WITH(EurocDataset(dir_.Path("seq")), "cam0/data.csv:3:", "gone.png", "does not exist");
  EurocOptions skip;
  skip.missing_image = RowPolicy::kSkip;
  std::vector<std::string> logged;
  skip.warn = [&](const std::string& m) { logged.push_back(m); };
  const EurocDataset ds(dir_.Path("seq"), skip);
  EXPECT_EQ(ds.Images().size(), 2u);
  EXPECT_EQ(ds.report().rows_skipped, 1);
  ASSERT_EQ(logged.size(), 1u);
  EXPECT_NE(logged[0].find("data.csv:3:"), std::string::npos);
}

TEST_F(FakeSequence, UnreadableImageErrorOrLoggedSkip) {
  dir_.Write("seq/mav0/cam0/data/bad.png", "this is not a png");
  WriteCsv("1005,1005.png\n1035,bad.png\n1065,1065.png\n");
  const EurocDataset ds(dir_.Path("seq"));
  DVIO_EXPECT_THROW_WITH(ds.LoadImage(1), "cam0/data.csv:3:", "bad.png", "cannot be decoded");
  {
    EurocEventStream stream(ds);
    SensorEvent e;
    bool thrown = false;
    try {
      while (stream.Next(&e)) {
      }
    } catch (const ParseError&) {
      thrown = true;
    }
    EXPECT_TRUE(thrown);
  }
  EurocOptions skip;
  skip.unreadable_image = RowPolicy::kSkip;
  skip.warn = [](const std::string&) {};
  const EurocDataset lenient(dir_.Path("seq"), skip);
  EurocEventStream stream(lenient);
  SensorEvent e;
  int images = 0;
  while (stream.Next(&e)) images += e.kind == SensorEvent::Kind::kImage;
  EXPECT_EQ(images, 2);
  EXPECT_EQ(stream.skipped_images(), 1);
}

TEST_F(FakeSequence, MalformedAndOutOfOrderImageRows) {
  WriteCsv("1005,1005.png\n1035\n");
  DVIO_EXPECT_THROW_WITH(EurocDataset(dir_.Path("seq")), "data.csv:3:", "expected 2 columns");
  WriteCsv("1005,1005.png\n1005,1035.png\n");
  DVIO_EXPECT_THROW_WITH(EurocDataset(dir_.Path("seq")), "data.csv:3:", "duplicate image timestamp");
  WriteCsv("1035,1035.png\n1005,1005.png\n");
  DVIO_EXPECT_THROW_WITH(EurocDataset(dir_.Path("seq")), "data.csv:3:", "decreasing image timestamp");
  WriteCsv("1.005E+003,1005.png\n");
  DVIO_EXPECT_THROW_WITH(EurocDataset(dir_.Path("seq")), "data.csv:2:", "floating-point notation");
}

TEST_F(FakeSequence, MissingFoldersAndFiles) {
  WriteCsv("1005,1005.png\n");
  DVIO_EXPECT_THROW_WITH(EurocDataset(dir_.Path("nope")), "nope", "no such folder");
  std::filesystem::remove(dir_.Path("seq/mav0/cam0/data.csv"));
  DVIO_EXPECT_THROW_WITH(EurocDataset(dir_.Path("seq")), "cam0/data.csv", "missing");
  std::filesystem::remove_all(dir_.Path("seq/mav0/cam0"));
  EurocOptions need_images;
  need_images.require_images = true;
  DVIO_EXPECT_THROW_WITH(EurocDataset(dir_.Path("seq"), need_images), "needs images");
  std::filesystem::remove(dir_.Path("seq/mav0/imu0/data.csv"));
  DVIO_EXPECT_THROW_WITH(EurocDataset(dir_.Path("seq")), "neither imu0/data.csv nor cam0/data.csv");
  std::filesystem::create_directories(dir_.Path("empty"));
  DVIO_EXPECT_THROW_WITH(EurocDataset(dir_.Path("empty")), "not an EuRoC ASL folder");
}

}  // namespace
}  // namespace dvio
