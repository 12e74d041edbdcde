#include "spheres/executive/ground_station.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace spheres::exec {

GroundStation::GroundStation(std::vector<sci::GroundCommand> schedule, GroundLink& link, std::uint8_t sphere_mask)
    : schedule_(std::move(schedule)), link_(link), mask_(sphere_mask) {
  std::stable_sort(schedule_.begin(), schedule_.end(),
                   [](const sci::GroundCommand& a, const sci::GroundCommand& b) { return a.at < b.at; });
}

double GroundStation::next_due() const {
  return next_ < schedule_.size() ? schedule_[next_].at : std::numeric_limits<double>::infinity();
}

void GroundStation::tick(double t) {
  while (next_ < schedule_.size() && schedule_[next_].at <= t + 1e-9) {
    const sci::GroundCommand& c = schedule_[next_++];
    if (c.cmd == sci::GroundCommandType::PowerOn) powered_ = true;
    if (c.cmd == sci::GroundCommandType::PowerOff) powered_ = false;
    const Message m = ground_message(c.cmd, c.test, static_cast<std::int32_t>(std::lround(t * 1000.0)));
    hal::RadioPacket p;
    p.channel = hal::Channel::STL;
    p.to_mask = mask_;
    encode(m, p);
    link_.send(p);
  }
}

void GroundStation::on_radio(const hal::RadioPacket& packet) {
  const auto m = decode(packet);
  if (!m) {
    ++malformed_;
    return;
  }
  if (m->type == MsgType::TestDone && packet.from >= 1 && packet.from <= 3) {
    done_mask_ = static_cast<std::uint8_t>(done_mask_ | (1U << packet.from));
    ++tests_done_[packet.from];
  }
}

}  // namespace spheres::exec
