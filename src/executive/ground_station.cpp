#include "spheres/executive/ground_station.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace spheres::exec {

GroundStation::GroundStation(std::vector<GroundCommand> schedule, GroundLink& link, std::uint8_t sphere_mask)
    : schedule_(std::move(schedule)), link_(link), mask_(sphere_mask) {
  std::stable_sort(schedule_.begin(), schedule_.end(),
                   [](const GroundCommand& a, const GroundCommand& b) { return a.at < b.at; });
}

namespace {
MsgType to_msg(sci::GroundCommandType c) {
  switch (c) {
    case sci::GroundCommandType::PowerOn: return MsgType::PowerOn;
    case sci::GroundCommandType::Enable: return MsgType::Enable;
    case sci::GroundCommandType::BeginTest: return MsgType::BeginTest;
    case sci::GroundCommandType::Abort: return MsgType::Abort;
    case sci::GroundCommandType::PowerOff: return MsgType::PowerOff;
  }
  return MsgType::Abort;
}
}  // namespace

std::vector<GroundCommand> ground_schedule(const sci::Plan& plan) {
  std::vector<GroundCommand> out;
  for (const sci::GroundCommand& g : plan.ground()) out.push_back({g.at, to_msg(g.cmd), g.test});
  return out;
}

double GroundStation::next_due() const {
  return next_ < schedule_.size() ? schedule_[next_].at : std::numeric_limits<double>::infinity();
}

void GroundStation::tick(double t) {
  while (next_ < schedule_.size() && schedule_[next_].at <= t + 1e-9) {
    const GroundCommand& c = schedule_[next_++];
    if (c.command == MsgType::PowerOn) powered_ = true;
    if (c.command == MsgType::PowerOff) powered_ = false;
    Message m;
    m.type = c.command;
    m.stamp_ms = static_cast<std::int32_t>(std::lround(t * 1000.0));
    m.test = static_cast<std::uint8_t>(c.test);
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
