#pragma once
// While `dub4 run` refuses its configuration (a pod.yml that does not parse or validate, a --set or
// flag value out of range) or the camera's calibration, it still says so on CAN before it exits
// (issue 14): DUB4_Status with State FAULT and DUB4_StatusExt with FaultConfigRefused (and
// FaultCalibrationError for a refused calib.yml), at the status rate, on the backend it could work
// out, for the linger time (at least one heartbeat). docs/CAN.md, docs/HARDENING.md.
#include <cstdint>
#include <string>

namespace dub4::pod {

// `dub4 run`'s exit status when it refused its configuration or calibration (after the status frames).
constexpr int kConfigRefusedExitStatus = 5;

struct RefusedStatus {
  std::string can = "none";   // socketcan:IFACE | candump:FILE | none (then nothing is sent)
  double status_rate_hz = 10;
  double linger_s = 0;        // keep sending this long; 0: one heartbeat
  std::uint8_t faults = 0;    // DUB4_Status fault bits, e.g. can::kFaultCalibrationError
  std::string reason;         // what was refused (set by parse_run_options when it refuses the configuration)
};

// Sends the FAULT heartbeat as above; returns the number of status frames (DUB4_Status) written.
// error: why none could be sent (the bus did not open), else empty.
int publish_refused_status(const RefusedStatus& r, std::string& error);

}  // namespace dub4::pod
