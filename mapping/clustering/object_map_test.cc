#include "mapping/clustering/object_map.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "mapping/testing/synthetic_world.h"

namespace canary::mapping {
namespace {

void AddLine(std::vector<Point2D>* out, double x0, double y0, double x1,
             double y1, double step = 0.05) {
  const double len = std::hypot(x1 - x0, y1 - y0);
  const int n = static_cast<int>(std::round(len / step));
  for (int i = 0; i <= n; ++i) {
    const double f = static_cast<double>(i) / n;
    out->push_back({x0 + f * (x1 - x0), y0 + f * (y1 - y0)});
  }
}

void AddBox(std::vector<Point2D>* out, double x0, double y0, double x1,
            double y1) {
  AddLine(out, x0, y0, x1, y0);
  AddLine(out, x1, y0, x1, y1);
  AddLine(out, x1, y1, x0, y1);
  AddLine(out, x0, y1, x0, y0);
}

// A rib 26 m long over three rectangles, a pillar inside one rectangle and
// one straddling a border: three objects.
TEST(ObjectMapTest, ObjectsAcrossRectangleBordersAreJoined) {
  std::vector<Point2D> points;
  AddLine(&points, 2, 5, 28, 5);    // The rib.
  AddBox(&points, 3, 13, 7, 17);    // A pillar in rectangle (0, 1).
  AddBox(&points, 18, 13, 22, 17);  // One across x = 20.
  auto objects = FindObjects(points);
  ASSERT_TRUE(objects) << objects.error().message;
  ASSERT_EQ(objects->size(), 3u);
  int walls = 0, pillars = 0;
  for (const auto& o : *objects) {
    const auto& s = o.shape;
    if (std::abs(s.centre_y_m - 5) < 0.1) {
      ++walls;
      EXPECT_EQ(s.kind, ObjectShape::Kind::kSegment);
      EXPECT_NEAR(s.half_length_m, 13, 0.05);
      EXPECT_NEAR(s.centre_x_m, 15, 0.05);
    } else {
      ++pillars;
      EXPECT_NEAR(s.centre_y_m, 15, 0.2);
      EXPECT_TRUE(std::abs(s.centre_x_m - 5) < 0.2 ||
                  std::abs(s.centre_x_m - 20) < 0.2)
          << s.centre_x_m;
      EXPECT_GT(s.half_width_m, 1.5);  // A 4 m pillar, not a sliver.
      // Its parts, as the clustering saw them: at least one, and the
      // pillar straddling the border has one from each rectangle.
      ASSERT_FALSE(o.parts.empty());
      if (std::abs(s.centre_x_m - 20) < 0.2) {
        EXPECT_GE(o.parts.size(), 2u);
        bool left = false, right = false;
        for (const auto& part : o.parts) {
          left = left || part.centre_x_m < 20;
          right = right || part.centre_x_m > 20;
        }
        EXPECT_TRUE(left && right);
      }
    }
  }
  EXPECT_EQ(walls, 1);
  EXPECT_EQ(pillars, 2);
}

// More objects in one rectangle than the clustering's max_k: still one
// object each, since objects are what hangs together.
TEST(ObjectMapTest, ManyObjectsInOneRectangleStaySeparate) {
  std::vector<Point2D> points;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 2; ++j) {
      AddBox(&points, 1 + 2.0 * i, 1 + 4.0 * j, 1.5 + 2.0 * i, 1.5 + 4.0 * j);
    }
  }
  auto objects = FindObjects(points);
  ASSERT_TRUE(objects);
  EXPECT_EQ(objects->size(), 8u);
  for (const auto& o : *objects) {
    EXPECT_LT(o.shape.half_length_m, 0.5) << o.shape.centre_x_m;
  }
}

TEST(ObjectMapTest, AMovedAndANewObjectAreDynamic) {
  std::vector<Point2D> before, after;
  AddBox(&before, 3, 3, 7, 7);      // A pillar: stays.
  AddBox(&before, 12, 3, 15, 3.5);  // A mantrip, 3 x 0.5 m.
  AddBox(&after, 3, 3, 7, 7);
  AddBox(&after, 12.4, 3, 15.4, 3.5);  // It drove 0.4 m.
  AddBox(&after, 3, 12, 4, 13);        // A rockfall that was not there.
  auto b = FindObjects(before);
  auto a = FindObjects(after);
  ASSERT_TRUE(a && b);
  ASSERT_EQ(b->size(), 2u);
  ASSERT_EQ(a->size(), 3u);
  const auto changes = CompareObjects(*b, *a);
  ASSERT_EQ(changes.size(), 3u);
  int stat = 0, moved = 0, fresh = 0;
  for (std::size_t i = 0; i < changes.size(); ++i) {
    const auto& s = (*a)[i].shape;
    switch (changes[i].kind) {
      case ObjectChange::Kind::kStatic:
        ++stat;
        EXPECT_NEAR(s.centre_x_m, 5, 0.2);
        break;
      case ObjectChange::Kind::kMoved:
        ++moved;
        EXPECT_NEAR(changes[i].shift_m, 0.4, 0.05);
        break;
      case ObjectChange::Kind::kNew:
        ++fresh;
        EXPECT_NEAR(s.centre_y_m, 12.5, 0.2);
        EXPECT_EQ(changes[i].before, -1);
        break;
    }
  }
  EXPECT_EQ(stat, 1);
  EXPECT_EQ(moved, 1);
  EXPECT_EQ(fresh, 1);
}

TEST(ObjectMapTest, TheGridsOccupiedCellsAreItsWalls) {
  const OccupancyGrid grid = testing::ScannedSmallRoom();
  const auto room = testing::SmallRoom();
  const auto points = OccupiedCellCentres(grid);
  ASSERT_GT(points.size(), 100u);
  for (const auto& p : points) {
    EXPECT_LT(testing::DistanceToWalls(room, p.x_m, p.y_m), 0.06)
        << p.x_m << ", " << p.y_m;
  }
  // The room's four walls are one closed object.
  auto objects = FindObjects(points);
  ASSERT_TRUE(objects);
  EXPECT_EQ(objects->size(), 1u);
}

TEST(ObjectMapTest, BadInputIsRefused) {
  std::vector<Point2D> bad = {{0, 0}, {std::nan(""), 1}};
  EXPECT_FALSE(FindObjects(bad));
  ObjectMapOptions o;
  o.rectangle_m = 0;
  EXPECT_FALSE(FindObjects(std::vector<Point2D>{{0, 0}}, o));
  auto none = FindObjects({});
  ASSERT_TRUE(none);
  EXPECT_TRUE(none->empty());
  int asked = 0;
  std::vector<Point2D> many;
  AddBox(&many, 0, 0, 4, 4);
  auto cancelled = FindObjects(many, {}, [&] { return ++asked > 2; });
  ASSERT_FALSE(cancelled);
  EXPECT_EQ(cancelled.error().code, "cancelled");
}

}  // namespace
}  // namespace canary::mapping
