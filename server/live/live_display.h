// The core's Display over the /live feed: each event as its frame
// (live/frames.h) to every dashboard. Must-deliver (kept for a lagging
// dashboard): acknowledgements, commands, missions, and a raised or
// changed alarm when its caller says so; droppable (the next snapshot
// carries them): gas readings, alarms SLAM moved, planning maps. Pipeline
// thread.
#ifndef CANARY_SERVER_LIVE_LIVE_DISPLAY_H_
#define CANARY_SERVER_LIVE_LIVE_DISPLAY_H_

#include "server/core/display.h"
#include "server/live/live_feed.h"
#include "server/live/live_publisher.h"

namespace canary::server {

class LiveDisplay final : public Display {
 public:
  // 'feed' outlives this.
  explicit LiveDisplay(LiveFeed* feed) : feed_(feed) {}
  // The snapshots of ShowAllAgain; until set, ShowAllAgain does nothing.
  void set_publisher(LivePublisher* publisher) { publisher_ = publisher; }

  void ShowAlarm(const storage::AlarmRecord& alarm, AlarmBook::Shown how,
                 bool stored, bool must_deliver) override;
  void ShowAlarmMoved(const storage::AlarmRecord& alarm) override;
  void ShowAlarmAcknowledged(const storage::AlarmRecord& alarm) override;
  void ShowGas(const GasShown& reading) override;
  void ShowCommand(const storage::CommandRecord& command) override;
  void ShowMission(const Mission& mission) override;
  void ShowPlanningMap(const mapping::PlanningMap& map) override;
  void ShowAllAgain() override;

 private:
  LiveFeed* const feed_;
  LivePublisher* publisher_ = nullptr;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_LIVE_LIVE_DISPLAY_H_
