#include "server/app/io_thread.h"

#include <boost/asio/post.hpp>
#include <exception>

#include "common/logging.h"

namespace canary::server {

IoThread::IoThread(std::string name)
    : name_(std::move(name)), guard_(io_.get_executor()) {}

IoThread::~IoThread() { Stop(); }

void IoThread::Start() {
  thread_ = std::thread([this] {
    while (true) {
      try {
        io_.run();
        break;
      } catch (const std::exception& e) {
        ++failures_;
        CANARY_LOG(Error) << name_ << " failed: " << e.what();
      } catch (...) {
        ++failures_;
        CANARY_LOG(Error) << name_ << " failed: an unknown exception";
      }
    }
  });
}

void IoThread::Stop() {
  if (!thread_.joinable()) return;
  guard_.reset();
  thread_.join();
}

PeriodicTimer::PeriodicTimer(boost::asio::io_context& io,
                             std::chrono::milliseconds period,
                             std::function<void()> work)
    : io_(io), period_(period), work_(std::move(work)), timer_(io) {}

void PeriodicTimer::Start() { Arm(); }

void PeriodicTimer::Cancel() {
  cancelled_ = true;
  // steady_timer is not thread-safe: cancelled on its own thread.
  boost::asio::post(io_, [this] { timer_.cancel(); });
}

void PeriodicTimer::Arm() {
  timer_.expires_after(period_);
  timer_.async_wait([this](boost::system::error_code ec) {
    if (ec || cancelled_) return;
    Arm();
    work_();
  });
}

}  // namespace canary::server
