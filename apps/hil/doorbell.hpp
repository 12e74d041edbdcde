// A counting wake-up between a Fast DDS listener thread and the process's main loop: ring() never
// blocks (sem_post is async-signal-safe), wait_for() sleeps until rung or the timeout. The
// lockstep's processes sleep here instead of polling, so a round trip costs two wake-ups and no
// spinning core (2 cores, four processes: MACHINE.md).
#pragma once

#include <semaphore.h>
#include <time.h>

#include <cerrno>
#include <chrono>

namespace spheres::hilnode {

class Doorbell {
 public:
  Doorbell() { sem_init(&sem_, 0, 0); }
  ~Doorbell() { sem_destroy(&sem_); }
  Doorbell(const Doorbell&) = delete;
  Doorbell& operator=(const Doorbell&) = delete;

  void ring() { sem_post(&sem_); }
  /// True when rung (consumes every ring so far), false after `timeout`.
  bool wait_for(std::chrono::microseconds timeout) {
    timespec ts{};
    clock_gettime(CLOCK_REALTIME, &ts);  // sem_timedwait's clock
    const long long ns = ts.tv_nsec + static_cast<long long>(timeout.count()) * 1000LL;
    ts.tv_sec += static_cast<time_t>(ns / 1000000000LL);
    ts.tv_nsec = static_cast<long>(ns % 1000000000LL);
    int r = 0;
    while ((r = sem_timedwait(&sem_, &ts)) != 0 && errno == EINTR) {
    }
    if (r != 0) return false;
    while (sem_trywait(&sem_) == 0) {
    }
    return true;
  }

 private:
  sem_t sem_{};
};

}  // namespace spheres::hilnode
