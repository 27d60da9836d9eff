// What the operators are shown of the core's events: the one interface the
// services tell the dashboards through (live/live_display.h implements it
// over the /live feed; tests record the calls). Pipeline thread.
#ifndef CANARY_SERVER_CORE_DISPLAY_H_
#define CANARY_SERVER_CORE_DISPLAY_H_

#include "mapping/planning/path_planner.h"
#include "server/core/alarm_book.h"
#include "server/core/gas_pipeline.h"
#include "server/core/mission.h"
#include "storage/station_store.h"

namespace canary::server {

class Display {
 public:
  virtual ~Display() = default;
  // Raised or changed (AlarmBook::Hooks::show): 'stored' false when the
  // database refused it (shown anyway, flagged); 'must_deliver': a lagging
  // dashboard must get it rather than lose it.
  virtual void ShowAlarm(const storage::AlarmRecord& alarm,
                         AlarmBook::Shown how, bool stored,
                         bool must_deliver) = 0;
  // SLAM moved it (stored).
  virtual void ShowAlarmMoved(const storage::AlarmRecord& alarm) = 0;
  virtual void ShowAlarmAcknowledged(const storage::AlarmRecord& alarm) = 0;
  virtual void ShowGas(const GasShown& reading) = 0;
  // Issued, or its state changed.
  virtual void ShowCommand(const storage::CommandRecord& command) = 0;
  virtual void ShowMission(const Mission& mission) = 0;
  virtual void ShowPlanningMap(const mapping::PlanningMap& map) = 0;
  // Everything again (a new site-frame tie moved every alarm).
  virtual void ShowAllAgain() = 0;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_DISPLAY_H_
