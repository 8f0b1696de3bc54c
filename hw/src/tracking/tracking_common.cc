#include "atc/hw/tracking/tracking_common.h"

#include <time.h>

namespace atc::hw {
namespace {
double ReadClock(clockid_t id) noexcept {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
}  // namespace

double RealtimeSeconds() noexcept { return ReadClock(CLOCK_REALTIME); }

std::string_view TrackedBodyName(pipeline::TrackedBody body) noexcept {
  switch (body) {
    case pipeline::TrackedBody::kDevice:
      return "device";
    case pipeline::TrackedBody::kBone:
      return "bone";
    case pipeline::TrackedBody::kPointer:
      return "pointer";
  }
  return "invalid";
}

}  // namespace atc::hw
