#include "server/workers/vision_worker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "common/logging.h"
#include "mapping/features/opencv_gray_image.h"

namespace canary::server {
namespace {

constexpr size_t kCheckWindow = 50;
constexpr size_t kMaxQueuedJobs = 4;

Result<mapping::GrayImage> Decode(const std::string& encoding, int width,
                                  int height,
                                  const std::vector<uint8_t>& bytes) {
  mapping::GrayImage image;
  if (encoding == "mono8") {
    if (width <= 0 || height <= 0 ||
        bytes.size() != static_cast<size_t>(width) * height) {
      return MakeError("bad_image", "mono8 image of the wrong size");
    }
    image.width = width;
    image.height = height;
    image.pixels = bytes;
    return image;
  }
  // A PNG says its size in its header: check it before decoding, so a small
  // file cannot unpack into gigabytes (JPEGs are capped by OpenCV's pixel
  // limit, set in the constructor).
  if (encoding == "png") {
    static constexpr uint8_t kSignature[8] = {0x89, 'P',  'N',  'G',
                                              '\r', '\n', 0x1a, '\n'};
    if (bytes.size() < 24 ||
        !std::equal(kSignature, kSignature + 8, bytes.begin())) {
      return MakeError("bad_image", "not a PNG");
    }
    auto be32 = [&](size_t at) {
      return (uint32_t{bytes[at]} << 24) | (uint32_t{bytes[at + 1]} << 16) |
             (uint32_t{bytes[at + 2]} << 8) | uint32_t{bytes[at + 3]};
    };
    if (be32(16) != static_cast<uint32_t>(width) ||
        be32(20) != static_cast<uint32_t>(height)) {
      return MakeError("bad_image", "the PNG's header size is not the frame's");
    }
  }
  cv::Mat mat;
  try {
    mat = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1,
                               const_cast<uint8_t*>(bytes.data())),
                       cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    return MakeError("bad_image", std::string("cannot decode: ") + e.what());
  }
  if (mat.empty() || mat.cols != width || mat.rows != height) {
    return MakeError("bad_image",
                     "the " + encoding + " image does not decode to its size");
  }
  return mapping::GrayImageFromMat(mat);
}

double AngleBetween(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

double Median(std::deque<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

mapping::SurfOptions Surf(const VisionOptions& o) {
  mapping::SurfOptions s = o.surf;
  s.upright = o.upright;
  return s;
}

}  // namespace

VisionWorker::VisionWorker(VisionOptions options)
    : options_(std::move(options)),
      extractor_(Surf(options_)),
      map_(options_.map),
      // Wakes every second with nothing to do: a quiet map is written too.
      worker_(WorkerThreadOptions{.name = "vision worker",
                                  .period = std::chrono::seconds(1)}) {
  // OpenCV reads its decoder's pixel limit once, at the first decode: the
  // robot link's largest image (4096 x 4096), not OpenCV's 2^30.
  setenv("OPENCV_IO_MAX_IMAGE_PIXELS", "16777216", /*overwrite=*/0);
  worker_.Start(
      [this]() CANARY_REQUIRES(worker_.mutex()) {
        return !jobs_.empty() || !frames_.empty();
      },
      [this]() CANARY_REQUIRES(worker_.mutex()) { return TakeNext(); },
      [this] { MaybeSnapshot(); });
}

VisionWorker::~VisionWorker() { Stop(); }

void VisionWorker::Stop() {
  std::deque<Job> unanswered;
  worker_.Stop([&]() CANARY_REQUIRES(worker_.mutex()) {
    frames_.clear();
    unanswered.swap(jobs_);
  });
  for (Job& job : unanswered) {
    if (job.cancel) job.cancel();  // Every request gets an answer.
  }
}

void VisionWorker::Submit(EncodedStereoFrame frame) {
  counters_.frames_received++;
  {
    MutexLock lock(worker_.mutex());
    if (worker_.stopping()) return;
    while (frames_.size() >= std::max<size_t>(1, options_.max_queued_frames)) {
      frames_.pop_front();
      counters_.frames_dropped++;
    }
    frames_.push_back(std::move(frame));
  }
  worker_.Notify();
}

bool VisionWorker::Relocalize(
    const std::string& robot,
    std::function<void(Result<Relocalization>)> done) {
  {
    MutexLock lock(worker_.mutex());
    if (worker_.stopping() || jobs_.size() >= kMaxQueuedJobs) return false;
    auto shared = std::make_shared<std::function<void(Result<Relocalization>)>>(
        std::move(done));
    jobs_.push_back(
        {[this, robot, shared] { (*shared)(LocaliseLatest(robot)); },
         [shared] {
           (*shared)(MakeError("stopping", "the visual map stopped first"));
         }});
  }
  worker_.Notify();
  return true;
}

std::function<void()> VisionWorker::TakeNext() {
  // An operator's request goes before the stream of frames.
  auto job = std::make_shared<Job>();
  std::shared_ptr<EncodedStereoFrame> frame;
  if (!jobs_.empty()) {
    *job = std::move(jobs_.front());
    jobs_.pop_front();
  } else {
    frame = std::make_shared<EncodedStereoFrame>(std::move(frames_.front()));
    frames_.pop_front();
  }
  return [this, job, frame] {
    // Nothing a frame holds may stop the worker (or, escaping, the
    // station): a failure costs that frame.
    try {
      if (*job) {
        job->run();
      } else {
        Process(std::move(*frame));
      }
    } catch (const std::exception& e) {
      counters_.frames_refused++;
      CANARY_LOG(Error) << "vision worker: " << e.what();
      if (*job && job->cancel) job->cancel();
    }
  };
}

void VisionWorker::MaybeSnapshot() {
  const auto now = std::chrono::steady_clock::now();
  if (!map_changed_ || now - last_snapshot_ < std::chrono::duration<double>(
                                                  options_.snapshot_period_s)) {
    return;
  }
  last_snapshot_ = now;
  map_changed_ = false;  // Only this thread adds: no change is lost.
  std::string text = SerializeMap();
  MutexLock lock(snapshot_mutex_);
  snapshot_ = std::move(text);
}

std::string VisionWorker::SerializeMap() const {
  ReaderLock lock(map_mutex_);
  std::ostringstream out;
  map_.Write(out);
  return std::move(out).str();
}

void VisionWorker::Process(EncodedStereoFrame frame) {
  const auto start = std::chrono::steady_clock::now();
  // The calibration is of one image size.
  if (frame.width != frame.rig.left.width_px ||
      frame.height != frame.rig.left.height_px) {
    counters_.frames_refused++;
    return;
  }
  auto left = Decode(frame.encoding, frame.width, frame.height, frame.left);
  auto right = Decode(frame.encoding, frame.width, frame.height, frame.right);
  auto rect = mapping::RectifyStereo(frame.rig);
  if (!left || !right || !rect) {
    counters_.frames_refused++;
    return;
  }
  auto processed = mapping::ProcessStereoFrame(
      extractor_, *left, *right, frame.rig, *rect, options_.stereo);
  if (!processed) {
    counters_.frames_refused++;
    return;
  }
  auto shared =
      std::make_shared<const mapping::StereoFrame>(std::move(*processed));
  counters_.last_stereo_points = shared->features.size();
  RobotFrames& r = robots_[frame.robot];
  r.latest = shared;
  r.latest_site_T_base = frame.site_T_base;
  r.latest_t_s = frame.t_s;
  r.rig = frame.rig;
  const Eigen::Isometry3d site_T_camera =
      frame.site_T_base * frame.rig.body_T_left;
  const bool keyframe =
      !r.last_keyframe ||
      (r.last_keyframe->translation() - frame.site_T_base.translation())
              .norm() >= options_.keyframe_distance_m ||
      AngleBetween(*r.last_keyframe, frame.site_T_base) >=
          options_.keyframe_angle_rad;
  // Every few frames, before the frame adds to the map: does the map,
  // searched near where the robot's pose says it is, agree with that pose?
  if (++r.since_check >= options_.check_every_frames &&
      landmark_count() >= options_.min_landmarks_to_check) {
    r.since_check = 0;
    counters_.checks++;
    mapping::LocalizationOptions near = options_.localization;
    near.near_m = site_T_camera.translation();
    const auto located = [&] {
      ReaderLock map_lock(map_mutex_);
      return map_.Localize(shared->left, shared->features, near);
    }();
    if (located) {
      MutexLock stats_lock(stats_mutex_);
      check_errors_m_.push_back(
          (located->map_T_camera.translation() - site_T_camera.translation())
              .norm());
      check_errors_deg_.push_back(
          AngleBetween(located->map_T_camera, site_T_camera) * 180 / M_PI);
      while (check_errors_m_.size() > kCheckWindow) {
        check_errors_m_.pop_front();
        check_errors_deg_.pop_front();
      }
    } else {
      counters_.checks_failed++;
    }
  }
  r.latest_frame_id = -1;
  if (keyframe) {
    r.last_keyframe = frame.site_T_base;
    const mapping::AddFrameResult added = [&] {
      WriterLock map_lock(map_mutex_);
      r.latest_frame_id = next_frame_id_++;
      return map_.AddFrame(shared->left, shared->features, site_T_camera,
                           r.latest_frame_id);
    }();
    if (added.added > 0 || added.merged > 0) map_changed_ = true;
    counters_.keyframes++;
    counters_.landmarks_added += added.added;
    counters_.landmarks_merged += added.merged;
  }
  counters_.frames_processed++;
  counters_.last_frame_ms = std::chrono::duration<double, std::milli>(
                                std::chrono::steady_clock::now() - start)
                                .count();
}

Result<Relocalization> VisionWorker::LocaliseLatest(const std::string& robot) {
  const auto it = robots_.find(robot);
  if (it == robots_.end() || !it->second.latest) {
    return MakeError("no_stereo_frame",
                     "no stereo frame from robot " + robot + " yet");
  }
  const RobotFrames& r = it->second;
  counters_.relocalizations++;
  ReaderLock lock(map_mutex_);
  if (map_.size() == 0) {
    return MakeError("empty_feature_map",
                     "the visual map has no landmarks yet");
  }
  // Against what other frames saw: not the landmarks this one added. First
  // near where the station believes the robot is, then (a robot that is
  // lost) anywhere in the map.
  mapping::LocalizationOptions search = options_.localization;
  search.exclude_first_frame = r.latest_frame_id;
  search.near_m = (r.latest_site_T_base * r.rig.body_T_left).translation();
  auto located = map_.Localize(r.latest->left, r.latest->features, search);
  bool global = false;
  if (!located) {
    search.near_m.reset();
    located = map_.Localize(r.latest->left, r.latest->features, search);
    global = true;
  }
  if (!located) return MakeError(located.error().code, located.error().message);
  Relocalization out;
  out.robot = robot;
  out.localization = *located;
  out.site_T_base = located->map_T_camera * r.rig.body_T_left.inverse();
  out.believed_site_T_base = r.latest_site_T_base;
  out.frame_t_s = r.latest_t_s;
  out.landmarks = map_.size();
  out.global_search = global;
  return out;
}

Landmarks3d VisionWorker::Landmarks(size_t max) const {
  ReaderLock lock(map_mutex_);
  const auto& all = map_.landmarks();
  std::vector<size_t> order(all.size());
  std::iota(order.begin(), order.end(), 0);
  if (order.size() > max) {
    std::nth_element(order.begin(), order.begin() + max, order.end(),
                     [&](size_t a, size_t b) {
                       return all[a].observations > all[b].observations;
                     });
    order.resize(max);
  }
  Landmarks3d out;
  out.count = all.size();
  out.points.reserve(order.size());
  for (size_t i : order) out.points.push_back(all[i].position_in_map);
  return out;
}

void VisionWorker::WritePly(std::ostream& out) const {
  ReaderLock lock(map_mutex_);
  map_.WritePly(out);
}

void VisionWorker::WritePcd(std::ostream& out) const {
  ReaderLock lock(map_mutex_);
  map_.WritePcd(out);
}

size_t VisionWorker::landmark_count() const {
  ReaderLock lock(map_mutex_);
  return map_.size();
}

std::optional<std::string> VisionWorker::TakeSnapshot() {
  MutexLock lock(snapshot_mutex_);
  std::optional<std::string> out = std::move(snapshot_);
  snapshot_.reset();
  return out;
}

std::optional<std::string> VisionWorker::TakeChangedMap() {
  std::optional<std::string> waiting = TakeSnapshot();
  if (!map_changed_.exchange(false)) return waiting;
  return SerializeMap();
}

void VisionWorker::MarkMapUnsaved() { map_changed_ = true; }

Status VisionWorker::LoadMap(const std::string& text) {
  std::istringstream in(text);
  auto read = mapping::FeatureMap3D::Read(in, options_.map);
  if (!read) return Unexpected{read.error()};
  WriterLock lock(map_mutex_);
  map_ = std::move(*read);
  int64_t last = 0;
  for (const auto& l : map_.landmarks()) last = std::max(last, l.last_frame);
  next_frame_id_ = last + 1;
  map_changed_ = false;
  return OkStatus();
}

VisionHealth VisionWorker::Health() const {
  VisionHealth h;
  {
    MutexLock lock(stats_mutex_);
    h.visual_vs_pose_median_m = Median(check_errors_m_);
    h.visual_vs_pose_median_deg = Median(check_errors_deg_);
    h.visual_vs_pose_checks = check_errors_m_.size();
  }
  h.landmarks = landmark_count();
  h.frames_received = counters_.frames_received.load();
  h.frames_processed = counters_.frames_processed.load();
  h.frames_dropped = counters_.frames_dropped.load();
  h.frames_refused = counters_.frames_refused.load();
  h.keyframes = counters_.keyframes.load();
  h.landmarks_merged = counters_.landmarks_merged.load();
  h.last_frame_ms = counters_.last_frame_ms.load();
  h.last_stereo_points = counters_.last_stereo_points.load();
  h.checks = counters_.checks.load();
  h.checks_failed = counters_.checks_failed.load();
  h.relocalizations = counters_.relocalizations.load();
  return h;
}

}  // namespace canary::server
