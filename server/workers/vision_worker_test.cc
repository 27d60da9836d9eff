#include "server/workers/vision_worker.h"

#include <gtest/gtest.h>

#include <chrono>
#include <future>
#include <sstream>
#include <thread>

#include "mapping/features/known_rigs.h"

namespace canary::server {
namespace {

bool WaitFor(const std::function<bool()>& done) {
  for (int i = 0; i < 500 && !done(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return done();
}

EncodedStereoFrame Frame(std::string encoding, int width, int height,
                         std::vector<uint8_t> bytes) {
  EncodedStereoFrame f;
  f.robot = "ugv1";
  f.encoding = std::move(encoding);
  f.width = width;
  f.height = height;
  f.left = bytes;
  f.right = std::move(bytes);
  f.rig = mapping::SimStereoRig();
  return f;
}

// A PNG signature and IHDR claiming 30000 x 30000 pixels, nothing else.
std::vector<uint8_t> PngHeader(uint32_t w, uint32_t h) {
  std::vector<uint8_t> b = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n',
                            0,    0,   0,   13,  'I',  'H',  'D',  'R'};
  for (uint32_t v : {w, h}) {
    for (int shift = 24; shift >= 0; shift -= 8)
      b.push_back((v >> shift) & 0xff);
  }
  b.resize(64, 0);
  return b;
}

TEST(VisionWorkerTest, BadFramesAreRefusedAndCounted) {
  VisionWorker worker;
  // The wrong size for the rig, a PNG that says it is huge, junk.
  worker.Submit(Frame("mono8", 320, 240, std::vector<uint8_t>(320 * 240, 9)));
  ASSERT_TRUE(WaitFor([&] { return worker.counters().frames_refused == 1; }));
  worker.Submit(Frame("png", 640, 480, PngHeader(30000, 30000)));
  ASSERT_TRUE(WaitFor([&] { return worker.counters().frames_refused == 2; }));
  worker.Submit(Frame("jpeg", 640, 480, std::vector<uint8_t>(100, 7)));
  ASSERT_TRUE(WaitFor([&] { return worker.counters().frames_refused == 3; }));
  EXPECT_EQ(worker.counters().frames_processed, 0u);
  EXPECT_EQ(worker.landmark_count(), 0u);
}

TEST(VisionWorkerTest, RelocalizeAnswersEvenWithoutFramesAndAtStop) {
  VisionWorker worker;
  std::promise<std::string> answer;
  ASSERT_TRUE(worker.Relocalize("ugv1", [&](Result<Relocalization> r) {
    answer.set_value(r ? "ok" : r.error().code);
  }));
  EXPECT_EQ(answer.get_future().get(), "no_stereo_frame");
  worker.Stop();
  EXPECT_FALSE(worker.Relocalize("ugv1", [](Result<Relocalization>) {}));
}

// The worker writes the map's text form itself, so the pipeline only
// takes it; the last save at shutdown serialises on the caller.
TEST(VisionWorkerTest, TheWorkerWritesSnapshotsForSaving) {
  VisionOptions options;
  options.snapshot_period_s = 0;
  VisionWorker worker(options);
  std::ostringstream empty;
  mapping::FeatureMap3D().Write(empty);
  ASSERT_TRUE(worker.LoadMap(empty.str()));
  EXPECT_FALSE(worker.TakeSnapshot());  // Loaded, not changed.
  EXPECT_FALSE(worker.TakeChangedMap());
  worker.MarkMapUnsaved();  // As after a failed save.
  std::optional<std::string> text;
  ASSERT_TRUE(WaitFor([&] {
    if (!text) text = worker.TakeSnapshot();
    return text.has_value();
  }));
  std::istringstream in(*text);
  EXPECT_TRUE(mapping::FeatureMap3D::Read(in));
  EXPECT_FALSE(worker.TakeSnapshot());  // Once.
  EXPECT_FALSE(worker.TakeChangedMap());
  worker.Stop();
  worker.MarkMapUnsaved();
  const auto last = worker.TakeChangedMap();  // Serialised here.
  ASSERT_TRUE(last);
  EXPECT_EQ(*last, *text);
}

}  // namespace
}  // namespace canary::server
