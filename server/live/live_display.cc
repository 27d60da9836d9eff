#include "server/live/live_display.h"

#include "server/live/frames.h"

namespace canary::server {

void LiveDisplay::ShowAlarm(const storage::AlarmRecord& alarm,
                            AlarmBook::Shown how, bool stored,
                            bool must_deliver) {
  feed_->Broadcast(
      AlarmFrame(alarm,
                 how == AlarmBook::Shown::kRaised ? AlarmShown::kRaised
                                                  : AlarmShown::kUpdated,
                 stored),
      must_deliver, /*urgent=*/true);
}

void LiveDisplay::ShowAlarmMoved(const storage::AlarmRecord& alarm) {
  // The next move or the snapshot carries it too: droppable.
  // Urgent like every alarm frame: a later acknowledgement must not be
  // overtaken by an older state of the alarm.
  feed_->Broadcast(AlarmFrame(alarm, AlarmShown::kUpdated, true), false,
                   /*urgent=*/true);
}

void LiveDisplay::ShowAlarmAcknowledged(const storage::AlarmRecord& alarm) {
  feed_->Broadcast(AlarmFrame(alarm, AlarmShown::kAcknowledged, std::nullopt),
                   true, /*urgent=*/true);
}

void LiveDisplay::ShowGas(const GasShown& reading) {
  // A reading must not wait behind the robots' states and the map.
  feed_->Broadcast(GasFrame(reading), false, /*urgent=*/true);
}

void LiveDisplay::ShowCommand(const storage::CommandRecord& command) {
  feed_->Broadcast(CommandFrame(command), true, /*urgent=*/true);
}

void LiveDisplay::ShowMission(const Mission& mission) {
  feed_->Broadcast(MissionFrame(mission), true);
}

void LiveDisplay::ShowPlanningMap(const mapping::PlanningMap& map) {
  feed_->Broadcast(PlanningFrame(map), false);
}

void LiveDisplay::ShowAllAgain() {
  if (publisher_ == nullptr) return;
  publisher_->SendSnapshot(feed_->Sessions());
}

}  // namespace canary::server
