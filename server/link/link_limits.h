// The limits a WebSocket upgrade meets before anything is authenticated
// (server/link/link_registry.h enforces them; docs/SECURITY.md lists them
// with their flags).
#ifndef CANARY_SERVER_LINK_LINK_LIMITS_H_
#define CANARY_SERVER_LINK_LINK_LIMITS_H_

#include <chrono>
#include <cstddef>

namespace canary::server {

struct LinkLimits {
  using Duration = std::chrono::steady_clock::duration;

  // Robot links waiting for their hello, station-wide (each holds little:
  // small frames, two in flight). When all are taken a new link still gets
  // in: the oldest waiting link of the address that holds the most waiting
  // links is closed for it, so no address, however many links it opens,
  // keeps the robots of another address out.
  std::size_t max_waiting_robot_links = 64;
  // Robot links waiting for their hello from one address; the next upgrade
  // from it is refused (503). A gateway in front of many robots that all
  // connect at once gets them in this many at a time (a hello takes
  // milliseconds; the robots' reconnect backoff does the rest).
  std::size_t max_waiting_robot_links_per_address = 16;
  // Open robot links (waiting or welcomed) and dashboards from one address,
  // counted apart: fifty robots behind one radio gateway or NAT take
  // nothing from the operators' dashboards behind it, nor they from them.
  std::size_t max_robot_links_per_address = 96;
  std::size_t max_dashboards_per_address = 64;
  // A robot link with no accepted or refused hello by then is closed...
  Duration hello_timeout = std::chrono::seconds(10);
  // ...or by this, for a link opened while half the waiting places or more
  // are taken.
  Duration hello_timeout_under_pressure = std::chrono::seconds(2);
  // Refused hellos (unknown id, wrong token or kind) from one address: a
  // budget of this many, refilled by one every hello_failure_refill; while
  // it is spent, robot upgrades from that address are refused.
  std::size_t hello_failure_budget = 10;
  Duration hello_failure_refill = std::chrono::seconds(6);
};

}  // namespace canary::server

#endif  // CANARY_SERVER_LINK_LINK_LIMITS_H_
