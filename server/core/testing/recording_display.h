// For the tests of services that show what happens: a Display that keeps
// every call, in order.
#ifndef CANARY_SERVER_CORE_TESTING_RECORDING_DISPLAY_H_
#define CANARY_SERVER_CORE_TESTING_RECORDING_DISPLAY_H_

#include <string>
#include <vector>

#include "server/core/display.h"

namespace canary::server::testing {

class RecordingDisplay final : public Display {
 public:
  struct Alarm {
    storage::AlarmRecord alarm;
    std::string how;  // "raised", "updated", "moved", "acknowledged".
    bool stored = true;
    bool must_deliver = false;
  };
  void ShowAlarm(const storage::AlarmRecord& a, AlarmBook::Shown how,
                 bool stored, bool must_deliver) override {
    alarms.push_back({a,
                      how == AlarmBook::Shown::kRaised ? "raised" : "updated",
                      stored, must_deliver});
  }
  void ShowAlarmMoved(const storage::AlarmRecord& a) override {
    alarms.push_back({a, "moved", true, false});
  }
  void ShowAlarmAcknowledged(const storage::AlarmRecord& a) override {
    alarms.push_back({a, "acknowledged", true, true});
  }
  void ShowGas(const GasShown& g) override { gas.push_back(g); }
  void ShowCommand(const storage::CommandRecord& c) override {
    commands.push_back(c);
  }
  void ShowMission(const Mission& m) override { missions.push_back(m); }
  void ShowPlanningMap(const mapping::PlanningMap&) override {
    ++planning_maps;
  }
  void ShowAllAgain() override { ++all_again; }

  std::vector<Alarm> alarms;
  std::vector<GasShown> gas;
  std::vector<storage::CommandRecord> commands;
  std::vector<Mission> missions;
  int planning_maps = 0;
  int all_again = 0;
};

}  // namespace canary::server::testing

#endif  // CANARY_SERVER_CORE_TESTING_RECORDING_DISPLAY_H_
