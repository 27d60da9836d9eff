// Test support: a suite with one station and one robot (ugv1) standing idle
// in the yard of the simulated mine, for mission control. Each suite that
// derives from IdleRobotSuite<Self> gets its own station.
#ifndef CANARY_TESTS_SUPPORT_IDLE_ROBOT_SUITE_H_
#define CANARY_TESTS_SUPPORT_IDLE_ROBOT_SUITE_H_

#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/station_process.h"

namespace canary::testing {

template <class Self>
class IdleRobotSuite : public ::testing::Test {
 protected:
  // Starts the station with 'station_args', the robot at 'speed' times real
  // time, and waits until the station's first planning map is built (from
  // the scans of the robot standing still).
  static void StartSuite(const std::vector<std::string>& station_args,
                         const std::string& speed, const std::string& seed) {
    station_ = new StationProcess(station_args);
    sim_ = station_
               ->StartSim({"--scenario", "mine", "--robots", "ugv1", "--speed",
                           speed, "--seed", seed, "--start", "idle"})
               .release();
    const auto end =
        std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (std::chrono::steady_clock::now() < end &&
           HttpGet(station_->port(), "/api/planning/map").status != 200) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  }
  static void TearDownTestSuite() {
    delete sim_;
    sim_ = nullptr;
    delete station_;
    station_ = nullptr;
  }
  static unsigned short port() { return station_->port(); }
  static inline StationProcess* station_ = nullptr;
  static inline ChildProcess* sim_ = nullptr;
};

}  // namespace canary::testing

#endif  // CANARY_TESTS_SUPPORT_IDLE_ROBOT_SUITE_H_
