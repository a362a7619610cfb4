// EuRoC ROS1 bags; see rosbag.h. Messages are serialized by the ROS1 wire format
// (little-endian fixed-size fields, uint32 length before strings and variable arrays) into
// RawRosMessage, which carries its own datatype/md5/definition the way rosbag's
// MessageInstance does, so no generated message headers are needed.
#include "dvio/io/rosbag.h"

#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "dvio/io/text_parsing.h"

namespace dvio {
namespace {

// One message as bytes plus its type description (what rosbag stores per connection).
struct RawRosMessage {
  std::string datatype, md5, definition;
  std::vector<uint8_t> bytes;
};

}  // namespace
}  // namespace dvio

namespace ros {
namespace message_traits {
template <>
struct MD5Sum<dvio::RawRosMessage> {
  static const char* value(const dvio::RawRosMessage& m) { return m.md5.c_str(); }
  static const char* value() { return "*"; }
};
template <>
struct DataType<dvio::RawRosMessage> {
  static const char* value(const dvio::RawRosMessage& m) { return m.datatype.c_str(); }
  static const char* value() { return "*"; }
};
template <>
struct Definition<dvio::RawRosMessage> {
  static const char* value(const dvio::RawRosMessage& m) { return m.definition.c_str(); }
};
}  // namespace message_traits
namespace serialization {
template <>
struct Serializer<dvio::RawRosMessage> {
  template <typename Stream>
  static void write(Stream& stream, const dvio::RawRosMessage& m) {
    std::memcpy(stream.advance(static_cast<uint32_t>(m.bytes.size())), m.bytes.data(), m.bytes.size());
  }
  static uint32_t serializedLength(const dvio::RawRosMessage& m) { return static_cast<uint32_t>(m.bytes.size()); }
};
}  // namespace serialization
}  // namespace ros

namespace dvio {
namespace {

namespace fs = std::filesystem;

// The md5 sums are those of the standard ROS message definitions (computed from the
// definitions below with ROS's rule: md5 of the field lines, nested types replaced by
// their md5; Header = 2176decaecbce78abc3b96ef049fabed).
constexpr const char* kHeaderDef =
    "================================================================================\nMSG: std_msgs/Header\n"
    "uint32 seq\ntime stamp\nstring frame_id\n";
const std::string kImageDef = std::string(
                                  "Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\n"
                                  "uint32 step\nuint8[] data\n") +
                              kHeaderDef;
const std::string kImuDef =
    std::string(
        "Header header\ngeometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\n"
        "geometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\n"
        "geometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance\n") +
    kHeaderDef +
    "================================================================================\nMSG: geometry_msgs/Quaternion\n"
    "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"
    "================================================================================\nMSG: geometry_msgs/Vector3\n"
    "float64 x\nfloat64 y\nfloat64 z\n";
const std::string kTransformStampedDef =
    std::string("Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n") + kHeaderDef +
    "================================================================================\nMSG: geometry_msgs/Transform\n"
    "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"
    "================================================================================\nMSG: geometry_msgs/Vector3\n"
    "float64 x\nfloat64 y\nfloat64 z\n"
    "================================================================================\nMSG: geometry_msgs/Quaternion\n"
    "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n";

class ByteWriter {
 public:
  template <typename T>
  void Put(T v) {
    const auto* p = reinterpret_cast<const uint8_t*>(&v);  // x86/ARM little-endian = ROS wire order
    bytes.insert(bytes.end(), p, p + sizeof(T));
  }
  void PutString(const std::string& s) {
    Put<uint32_t>(static_cast<uint32_t>(s.size()));
    bytes.insert(bytes.end(), s.begin(), s.end());
  }
  void PutHeader(uint32_t seq, int64_t t_ns, const std::string& frame) {
    Put<uint32_t>(seq);
    Put<uint32_t>(static_cast<uint32_t>(t_ns / 1'000'000'000));
    Put<uint32_t>(static_cast<uint32_t>(t_ns % 1'000'000'000));
    PutString(frame);
  }
  std::vector<uint8_t> bytes;
};

class ByteReader {
 public:
  ByteReader(const std::vector<uint8_t>& bytes, std::string where) : bytes_(bytes), where_(std::move(where)) {}
  template <typename T>
  T Get() {
    Need(sizeof(T));
    T v;
    std::memcpy(&v, bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string GetString() {
    const uint32_t n = Get<uint32_t>();
    Need(n);
    std::string s(reinterpret_cast<const char*>(bytes_.data() + pos_), n);
    pos_ += n;
    return s;
  }
  int64_t GetHeaderStamp() {
    Get<uint32_t>();  // seq
    const uint32_t sec = Get<uint32_t>(), nsec = Get<uint32_t>();
    if (nsec >= 1'000'000'000u) throw ParseError(where_, 0, "header stamp nsec " + std::to_string(nsec) + " >= 1e9");
    GetString();  // frame_id
    return static_cast<int64_t>(sec) * 1'000'000'000 + nsec;
  }
  const uint8_t* Take(size_t n) {
    Need(n);
    const uint8_t* p = bytes_.data() + pos_;
    pos_ += n;
    return p;
  }

 private:
  void Need(size_t n) const {
    if (pos_ + n > bytes_.size()) {
      throw ParseError(where_, 0, "message truncated (" + std::to_string(bytes_.size()) + " bytes, needs " +
                                      std::to_string(pos_ + n) + ")");
    }
  }
  const std::vector<uint8_t>& bytes_;
  std::string where_;
  size_t pos_ = 0;
};

cv::Mat DecodeImage(ByteReader& r, const std::string& where) {
  const uint32_t height = r.Get<uint32_t>(), width = r.Get<uint32_t>();
  const std::string encoding = r.GetString();
  r.Get<uint8_t>();  // is_bigendian (irrelevant for 8-bit data)
  const uint32_t step = r.Get<uint32_t>();
  const uint32_t size = r.Get<uint32_t>();
  int channels = 0;
  if (encoding == "mono8" || encoding == "8UC1") channels = 1;
  if (encoding == "bgr8" || encoding == "rgb8" || encoding == "8UC3") channels = 3;
  if (channels == 0) throw ParseError(where, 0, "image encoding '" + encoding + "' is not supported (mono8, bgr8, rgb8)");
  if (width == 0 || height == 0 || step < width * channels || static_cast<uint64_t>(step) * height > size) {
    throw ParseError(where, 0, "image " + std::to_string(width) + "x" + std::to_string(height) + " step " +
                                   std::to_string(step) + " does not fit its " + std::to_string(size) + " data bytes");
  }
  const uint8_t* data = r.Take(size);
  const cv::Mat view(static_cast<int>(height), static_cast<int>(width), channels == 1 ? CV_8UC1 : CV_8UC3,
                     const_cast<uint8_t*>(data), step);
  cv::Mat gray;
  if (channels == 1) {
    gray = view.clone();
  } else {
    cv::cvtColor(view, gray, encoding == "rgb8" ? cv::COLOR_RGB2GRAY : cv::COLOR_BGR2GRAY);
  }
  return gray;
}

}  // namespace

struct RosbagReader::Impl {
  rosbag::Bag bag;
  std::unique_ptr<rosbag::View> view;
  rosbag::View::iterator it;
  RosbagTopics topics;
};

RosbagReader::RosbagReader(const std::string& bag_path, const RosbagTopics& topics, bool decode_images)
    : impl_(std::make_unique<Impl>()), path_(bag_path), decode_images_(decode_images) {
  impl_->topics = topics;
  try {
    impl_->bag.open(bag_path, rosbag::bagmode::Read);
  } catch (const std::exception& e) {
    throw ParseError(bag_path, 0, std::string("cannot open as a ROS1 bag: ") + e.what());
  }
  {
    rosbag::View all(impl_->bag);
    std::vector<std::string> present;
    for (const rosbag::ConnectionInfo* c : all.getConnections()) present.push_back(c->topic);
    auto has = [&](const std::string& t) { return std::find(present.begin(), present.end(), t) != present.end(); };
    for (const std::string& t : topics.ground_truth) {
      if (has(t)) {
        ground_truth_topic_ = t;
        break;
      }
    }
    if (!has(topics.image)) {
      std::string list;
      for (const std::string& t : present) list += (list.empty() ? "" : ", ") + t;
      throw ParseError(bag_path, 0, "no image topic '" + topics.image + "' (topics: " + list + ")");
    }
  }
  std::vector<std::string> wanted = {topics.image, topics.imu};
  if (!ground_truth_topic_.empty()) wanted.push_back(ground_truth_topic_);
  impl_->view = std::make_unique<rosbag::View>(impl_->bag, rosbag::TopicQuery(wanted));
  {
    rosbag::View images(impl_->bag, rosbag::TopicQuery(topics.image));
    num_images_ = images.size();
    for (const rosbag::MessageInstance& m : images) image_times_.push_back(static_cast<int64_t>(m.getTime().toNSec()));
  }
  num_imu_ = rosbag::View(impl_->bag, rosbag::TopicQuery(topics.imu)).size();
  if (!ground_truth_topic_.empty()) {
    num_ground_truth_ = rosbag::View(impl_->bag, rosbag::TopicQuery(ground_truth_topic_)).size();
  }
  impl_->it = impl_->view->begin();
}

RosbagReader::~RosbagReader() = default;

bool RosbagReader::Next(RosbagMessage* message) {
  if (impl_->it == impl_->view->end()) return false;
  const rosbag::MessageInstance& m = *impl_->it;
  const std::string where = path_ + ":" + m.getTopic() + "#" + std::to_string(index_);
  std::vector<uint8_t> bytes(m.size());
  ros::serialization::OStream out(bytes.data(), static_cast<uint32_t>(bytes.size()));
  m.write(out);
  ByteReader r(bytes, where);
  const std::string& type = m.getDataType();
  message->origin = where;
  if (m.getTopic() == impl_->topics.image) {
    if (type != "sensor_msgs/Image") throw ParseError(where, 0, "type " + type + ", expected sensor_msgs/Image");
    message->kind = RosbagMessage::Kind::kImage;
    message->t_ns = r.GetHeaderStamp();
    message->image = decode_images_ ? DecodeImage(r, where) : cv::Mat();
  } else if (m.getTopic() == impl_->topics.imu) {
    if (type != "sensor_msgs/Imu") throw ParseError(where, 0, "type " + type + ", expected sensor_msgs/Imu");
    message->kind = RosbagMessage::Kind::kImu;
    message->t_ns = r.GetHeaderStamp();
    for (int i = 0; i < 4 + 9; ++i) r.Get<double>();  // orientation, covariance
    Eigen::Vector3d w, a;
    for (int i = 0; i < 3; ++i) w[i] = r.Get<double>();
    for (int i = 0; i < 9; ++i) r.Get<double>();
    for (int i = 0; i < 3; ++i) a[i] = r.Get<double>();
    if (!w.allFinite() || !a.allFinite()) throw ParseError(where, 0, "non-finite IMU sample");
    message->imu = ImuSample{message->t_ns, w, a};
  } else {
    message->kind = RosbagMessage::Kind::kGroundTruth;
    message->t_ns = r.GetHeaderStamp();
    if (type == "geometry_msgs/TransformStamped") {
      r.GetString();  // child_frame_id
    } else if (type != "geometry_msgs/PoseStamped") {
      throw ParseError(where, 0, "ground truth type " + type + " (TransformStamped or PoseStamped)");
    }
    Eigen::Vector3d p;
    for (int i = 0; i < 3; ++i) p[i] = r.Get<double>();
    double q[4];
    for (double& v : q) v = r.Get<double>();  // x y z w
    const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
    if (!p.allFinite() || std::abs(quat.norm() - 1.0) > 1e-2) throw ParseError(where, 0, "invalid pose");
    message->T_w_b = SE3(SO3(quat.normalized()), p);
  }
  ++impl_->it;
  ++index_;
  return true;
}

RosbagConversion ConvertRosbagToAsl(const std::string& bag_path, const std::string& out_dir, const RosbagTopics& topics) {
  const fs::path root(out_dir), final_dir = root / "mav0", partial = root / "mav0.partial";
  if (fs::exists(final_dir)) throw std::runtime_error(final_dir.string() + " exists; choose another --out");
  RosbagReader reader(bag_path, topics);
  fs::remove_all(partial);
  fs::create_directories(partial / "cam0" / "data");
  fs::create_directories(partial / "imu0");
  struct Cleanup {
    fs::path p;
    bool keep = false;
    ~Cleanup() {
      std::error_code ec;
      if (!keep) fs::remove_all(p, ec);
    }
  } cleanup{partial};
  std::ofstream cam(partial / "cam0" / "data.csv");
  cam << "#timestamp [ns],filename\n";
  std::vector<ImuSample> imu;
  std::vector<TrajectoryState> gt;
  RosbagConversion result;
  RosbagMessage m;
  int64_t last_image = -1;
  while (reader.Next(&m)) {
    if (m.kind == RosbagMessage::Kind::kImage) {
      if (m.t_ns <= last_image) throw ParseError(m.origin, 0, "image stamps not increasing");
      last_image = m.t_ns;
      const std::string name = std::to_string(m.t_ns) + ".png";
      if (!cv::imwrite((partial / "cam0" / "data" / name).string(), m.image)) {
        throw std::runtime_error("cannot write " + (partial / "cam0" / "data" / name).string());
      }
      cam << m.t_ns << ',' << name << '\n';
      ++result.images;
    } else if (m.kind == RosbagMessage::Kind::kImu) {
      imu.push_back(m.imu);
    } else {
      TrajectoryState s;
      s.t_ns = m.t_ns;
      s.T_w_b = m.T_w_b;
      gt.push_back(s);
    }
  }
  cam.close();
  if (!cam) throw std::runtime_error("cannot write " + (partial / "cam0" / "data.csv").string());
  // Receive order can differ from stamp order; the ASL files are in stamp order.
  auto by_time = [](const auto& a, const auto& b) { return a.t_ns < b.t_ns; };
  std::stable_sort(imu.begin(), imu.end(), by_time);
  std::stable_sort(gt.begin(), gt.end(), by_time);
  if (!imu.empty()) WriteImuCsv((partial / "imu0" / "data.csv").string(), imu);
  if (!gt.empty()) {
    fs::create_directories(partial / "gt0");
    WriteAslPoseCsv((partial / "gt0" / "data.csv").string(), gt);
  }
  result.imu = imu.size();
  result.ground_truth = gt.size();
  fs::rename(partial, final_dir);
  cleanup.keep = true;
  result.mav0 = final_dir.string();
  return result;
}

void WriteEurocRosbag(const std::string& bag_path, const RosbagWriteInput& input, const RosbagTopics& topics,
                      const std::string& compression) {
  rosbag::Bag bag;
  try {
    bag.open(bag_path, rosbag::bagmode::Write);
  } catch (const std::exception& e) {
    throw std::runtime_error(bag_path + ": cannot create: " + e.what());
  }
  if (compression == "lz4") {
    bag.setCompression(rosbag::compression::LZ4);
  } else if (compression == "bz2") {
    bag.setCompression(rosbag::compression::BZ2);
  } else if (compression != "none") {
    throw std::invalid_argument("compression '" + compression + "': none, lz4 or bz2");
  }
  auto stamp = [](int64_t t_ns) {
    return ros::Time(static_cast<uint32_t>(t_ns / 1'000'000'000), static_cast<uint32_t>(t_ns % 1'000'000'000));
  };
  // Merge the three streams in time order (a bag is written in receive order).
  size_t i = 0, j = 0, k = 0;
  uint32_t seq_image = 0, seq_imu = 0, seq_gt = 0;
  const int64_t kEnd = INT64_MAX;
  while (i < input.images.size() || j < input.imu.size() || k < input.ground_truth.size()) {
    const int64_t ti = i < input.images.size() ? input.images[i].first : kEnd;
    const int64_t tj = j < input.imu.size() ? input.imu[j].t_ns : kEnd;
    const int64_t tk = k < input.ground_truth.size() ? input.ground_truth[k].t_ns : kEnd;
    RawRosMessage msg;
    ByteWriter w;
    if (tj <= ti && tj <= tk) {
      const ImuSample& s = input.imu[j++];
      msg.datatype = "sensor_msgs/Imu";
      msg.md5 = "6a62c6daae103f4ff57a132d6f95cec2";
      msg.definition = kImuDef;
      w.PutHeader(seq_imu++, s.t_ns, "imu4");
      for (double v : {0.0, 0.0, 0.0, 1.0}) w.Put<double>(v);
      w.Put<double>(-1.0);  // orientation_covariance[0] = -1: no orientation estimate (ROS convention)
      for (int n = 0; n < 8; ++n) w.Put<double>(0.0);
      for (int n = 0; n < 3; ++n) w.Put<double>(s.gyro_rad_s[n]);
      for (int n = 0; n < 9; ++n) w.Put<double>(0.0);
      for (int n = 0; n < 3; ++n) w.Put<double>(s.accel_m_s2[n]);
      for (int n = 0; n < 9; ++n) w.Put<double>(0.0);
      msg.bytes = std::move(w.bytes);
      bag.write(topics.imu, stamp(s.t_ns), msg);
    } else if (ti <= tk) {
      const auto& [t, path] = input.images[i++];
      const cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
      if (img.empty()) throw std::runtime_error(path + ": cannot decode image");
      msg.datatype = "sensor_msgs/Image";
      msg.md5 = "060021388200f6f0f447d0fcd9c64743";
      msg.definition = kImageDef;
      w.PutHeader(seq_image++, t, "cam0");
      w.Put<uint32_t>(static_cast<uint32_t>(img.rows));
      w.Put<uint32_t>(static_cast<uint32_t>(img.cols));
      w.PutString("mono8");
      w.Put<uint8_t>(0);
      w.Put<uint32_t>(static_cast<uint32_t>(img.cols));
      w.Put<uint32_t>(static_cast<uint32_t>(img.rows * img.cols));
      for (int r = 0; r < img.rows; ++r) w.bytes.insert(w.bytes.end(), img.ptr<uint8_t>(r), img.ptr<uint8_t>(r) + img.cols);
      msg.bytes = std::move(w.bytes);
      bag.write(topics.image, stamp(t), msg);
    } else {
      const TrajectoryState& s = input.ground_truth[k++];
      if (topics.ground_truth.empty()) continue;
      msg.datatype = "geometry_msgs/TransformStamped";
      msg.md5 = "b5764a33bfeb3588febc2682852579b0";
      msg.definition = kTransformStampedDef;
      w.PutHeader(seq_gt++, s.t_ns, "world");
      w.PutString("body");
      for (int n = 0; n < 3; ++n) w.Put<double>(s.T_w_b.translation()[n]);
      const Eigen::Quaterniond& q = s.T_w_b.rotation().quaternion();
      for (double v : {q.x(), q.y(), q.z(), q.w()}) w.Put<double>(v);
      msg.bytes = std::move(w.bytes);
      bag.write(topics.ground_truth.front(), stamp(s.t_ns), msg);
    }
  }
  bag.close();
}

}  // namespace dvio
