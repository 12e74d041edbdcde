#include "spheres/executive/telemetry_writer.hpp"

namespace spheres::exec {

ThreadedSink::ThreadedSink(TelemetrySink& next) : next_(next), queue_(kQueue) { thread_ = std::thread([this] { run(); }); }

ThreadedSink::~ThreadedSink() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  has_work_.notify_one();
  thread_.join();  // the writer finishes what is queued first
}

void ThreadedSink::run() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    // It looks every kPoll, or at once when a producer finds the queue half full or waits for it to
    // drain: a producer that woke the writer for each record would pay a futex call per record,
    // more than the record's copy.
    has_work_.wait_for(lock, kPoll, [this] { return size_ > 0 || stop_; });
    if (size_ == 0 && !stop_) continue;
    if (size_ == 0) return;  // stopping, and everything is written
    const Item item = queue_[head_];
    head_ = (head_ + 1) % kQueue;
    --size_;
    busy_ = true;
    lock.unlock();
    has_room_.notify_one();
    std::exception_ptr failed;
    try {
      if (item.begin) next_.begin_test(item.sphere, item.test);
      else next_.write(item.record);
    } catch (...) {
      failed = std::current_exception();
    }
    lock.lock();
    busy_ = false;
    if (failed && !error_) error_ = failed;
    if (error_) size_ = 0;  // nothing more goes to a sink that failed
    has_room_.notify_all();
  }
}

void ThreadedSink::rethrow_once() {
  if (!error_ || error_reported_) return;
  error_reported_ = true;
  std::rethrow_exception(error_);
}

void ThreadedSink::push(const Item& item) {
  std::unique_lock<std::mutex> lock(mutex_);
  rethrow_once();
  if (error_) return;  // reported already: later records are lost with the file
  if (size_ == kQueue) {
    ++waits_;
    has_room_.wait(lock, [this] { return size_ < kQueue || error_; });
    rethrow_once();
    if (error_) return;
  }
  queue_[(head_ + size_) % kQueue] = item;
  const bool wake = ++size_ == kQueue / 2;
  lock.unlock();
  if (wake) has_work_.notify_one();
}

void ThreadedSink::begin_test(int sphere, int test) {
  Item item;
  item.begin = true;
  item.sphere = sphere;
  item.test = test;
  push(item);
}

void ThreadedSink::write(const TelemetryRecord& r) {
  Item item;
  item.record = r;
  push(item);
}

void ThreadedSink::drain() {
  has_work_.notify_one();
  std::unique_lock<std::mutex> lock(mutex_);
  has_room_.wait(lock, [this] { return (size_ == 0 && !busy_) || error_; });
  has_room_.wait(lock, [this] { return !busy_; });
  rethrow_once();
}

void ThreadedSink::flush() {
  drain();
  next_.flush();
}

void ThreadedSink::close() {
  drain();
  next_.close();
}

}  // namespace spheres::exec
