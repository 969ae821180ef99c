#include "firmware/pod/refused_status.h"

#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

#include "firmware/can/dub4_messages.h"
#include "firmware/pod/can_publisher.h"
#include "hal/can/can_bus_factory.h"

namespace dub4::pod {

int publish_refused_status(const RefusedStatus& r, std::string& error) {
  error.clear();
  if (r.can == "none") return 0;
  std::unique_ptr<hal::CanBus> bus;
  if (auto st = hal::open_can_bus(r.can, bus); !st) {
    error = st.message;
    return 0;
  }
  CanPublisher publisher(bus.get());
  can::StatusMessage s;
  s.state = can::PodState::fault;
  s.faults = r.faults;
  s.config_refused = true;
  // Rates are validated only when the configuration was; a refused one may hold any value.
  const double rate = std::isfinite(r.status_rate_hz) && r.status_rate_hz >= 0.01 && r.status_rate_hz <= 1000
                          ? r.status_rate_hz
                          : 10.0;
  const double linger = std::isfinite(r.linger_s) ? std::min(std::max(r.linger_s, 0.0), 86400.0) : 0.0;
  using Clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate));
  const auto start = Clock::now(), end = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(linger));
  int sent = 0;
  for (auto next = start;; next += period) {
    std::this_thread::sleep_until(next);
    if (sent > 0 && next > end) break;
    s.pose_age_s = NAN;
    publisher.publish_status(s);
    ++sent;
  }
  if (!publisher.healthy()) error = "CAN write errors while sending the FAULT status";
  return sent;
}

}  // namespace dub4::pod
