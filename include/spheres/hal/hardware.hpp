// The flight computer's view of its hardware, one object per vehicle (docs/DESIGN.md §2–3). The same
// executive flies against the in-process plant, the plant over DDS and real hardware through
// this interface. Sensors arrive as events on a listener (data-triggered, like the DSP
// interrupts of Section 4.1); commands go out through the Hardware methods.
//
// Real-time contract: every method and callback is allocation-free and non-blocking, so tasks may
// call them after start. Callbacks run on the hardware's thread (lockstep: the scheduler's
// thread); a listener hands data to its tasks through lock-free buffers.
#pragma once

#include "spheres/hal/types.hpp"

namespace spheres::hal {

class HardwareListener {
 public:
  virtual ~HardwareListener() = default;
  virtual void on_imu(const ImuSample& sample) = 0;
  virtual void on_ir(const IrEvent& event) = 0;
  virtual void on_tof(const TofFrame& frame) = 0;
  virtual void on_radio(const RadioPacket& packet) = 0;
};

class Hardware {
 public:
  virtual ~Hardware() = default;

  /// Onboard clock since power-on.
  virtual Micros now_us() const = 0;
  Millis now_ms() const { return now_us() / 1000; }

  /// Events (IMU, IR, times of flight, radio) go to `listener` from now on; nullptr detaches.
  virtual void set_listener(HardwareListener* listener) = 0;

  /// Valve states take effect at the propulsion tick `cmd.at_ms` (or the next tick if that has
  /// passed). The hardware records the time each valve actually switched.
  virtual void set_valves(const ValveCommand& cmd) = 0;

  /// PADS master only: flash the IR synchronisation signal now (Section 3.2.2).
  virtual void request_ir_flash() = 0;

  /// Queues a packet on its channel; false when the transmit queue is full (counted by the radio).
  virtual bool radio_send(const RadioPacket& packet) = 0;
};

}  // namespace spheres::hal
